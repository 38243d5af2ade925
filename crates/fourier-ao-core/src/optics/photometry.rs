//! Photometric bands and photon counts (OOMAO `photometry`: zero points per band, divided by 368
//! so that `n = zp/368 · 10^{−0.4 m}` photons s⁻¹ m⁻²).

use crate::param::{ParamError, require};

/// A photometric band: centre wavelength, width and zero point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// The band's letter (V, R, I, J, H, K …).
    pub name: &'static str,
    /// Central wavelength, m.
    pub wavelength_m: f64,
    /// Bandwidth, m.
    pub bandwidth_m: f64,
    /// Photons s⁻¹ m⁻² for a magnitude-0 star.
    pub zero_point_ph_per_s_m2: f64,
}

const fn band(name: &'static str, wavelength_um: f64, bandwidth_um: f64, zp: f64) -> Band {
    Band {
        name,
        wavelength_m: wavelength_um * 1e-6,
        bandwidth_m: bandwidth_um * 1e-6,
        zero_point_ph_per_s_m2: zp / 368.0,
    }
}

/// OOMAO's table (λ µm, Δλ µm, zero point ×368).
pub const BANDS: [Band; 10] = [
    band("U", 0.360, 0.070, 2.0e12),
    band("B", 0.440, 0.100, 5.4e12),
    band("V0", 0.500, 0.090, 3.3e12),
    band("V", 0.550, 0.090, 3.3e12),
    band("R", 0.640, 0.150, 4.0e12),
    band("I", 0.790, 0.150, 2.7e12),
    band("J", 1.215, 0.260, 1.9e12),
    band("H", 1.654, 0.290, 1.1e12),
    band("K", 2.179, 0.410, 7.0e11),
    band("Ks", 2.157, 0.320, 5.5e11),
];

/// Looks a band up by name (`"V"`, `"K"`, …).
pub fn band_by_name(name: &str) -> Option<Band> {
    BANDS.iter().copied().find(|b| b.name == name)
}

/// [`band_by_name`] with an error naming `field` and the known bands.
pub fn band_named(name: &str, field: &'static str) -> Result<Band, ParamError> {
    band_by_name(name).ok_or_else(|| ParamError {
        field,
        message: format!(
            "unknown band '{name}' ({})",
            BANDS.iter().map(|b| b.name).collect::<Vec<_>>().join(" ")
        ),
    })
}

/// The brightest magnitude a source may have (Sirius is −1.46).
pub const MIN_MAGNITUDE: f64 = -2.0;

/// Photons collected per frame by an area, as [`photons_per_frame`], after checking the source
/// and the throughput (`magnitude` finite and ≥ [`MIN_MAGNITUDE`], throughput in (0, 1]).
pub fn checked_photons_per_frame(
    band: &Band,
    magnitude: f64,
    area_m2: f64,
    frame_s: f64,
    throughput: f64,
) -> Result<f64, ParamError> {
    require(
        magnitude.is_finite() && magnitude >= MIN_MAGNITUDE,
        "magnitude",
        || format!("must be ≥ {MIN_MAGNITUDE} (no star is brighter), got {magnitude}"),
    )?;
    require(throughput > 0.0 && throughput <= 1.0, "throughput", || {
        format!("must be in (0, 1], got {throughput}")
    })?;
    Ok(photons_per_frame(
        band, magnitude, area_m2, frame_s, throughput,
    ))
}

/// Photons s⁻¹ m⁻² of a star of `magnitude` in `band`.
pub fn photon_flux(band: &Band, magnitude: f64) -> f64 {
    band.zero_point_ph_per_s_m2 * 10f64.powf(-0.4 * magnitude)
}

/// Photons collected per frame by an area `area_m2` with `throughput` in `frame_s` seconds.
pub fn photons_per_frame(
    band: &Band,
    magnitude: f64,
    area_m2: f64,
    frame_s: f64,
    throughput: f64,
) -> f64 {
    photon_flux(band, magnitude) * area_m2 * frame_s * throughput
}
