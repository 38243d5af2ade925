//! The parameters of a point as the paper's Table 1 lists them, resolved from the configuration
//! (derived numbers included: valid lenslets, photons, slope noise).

use super::build::{build_sensor, pupil_and_lenslets};
use super::plan::Point;
use crate::results::ParameterRows;

/// `(parameter, ours, paper)` rows of Table 1 for `p`.
pub fn table1(p: &Point) -> anyhow::Result<ParameterRows> {
    let c = &p.config;
    let r = &p.resolved;
    let (pupil, lenslets) = pupil_and_lenslets(p)?;
    let noise_var = build_sensor(p, &pupil, &lenslets)?.slope_noise_var_rad2();
    let a = &c.atmosphere;
    let layers = a
        .layers
        .iter()
        .map(|l| {
            format!(
                "{:.2} @ {:.0} m, {:.0} m/s, {:.0}°",
                l.fraction, l.altitude_m, l.wind_speed_m_per_s, l.wind_direction_deg
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let w = &c.wfs;
    let rows: Vec<(&str, String, &str)> = vec![
        (
            "r0",
            format!("{:.3} m at {:.0} nm", a.r0_m, a.r0_wavelength_m * 1e9),
            "15 cm",
        ),
        ("L0", format!("{} m", a.outer_scale_m), "30 m"),
        (
            "No. atmosphere layers",
            format!("{} ({layers})", a.layers.len()),
            "3",
        ),
        (
            "Telescope diameter",
            format!("{} m ({})", c.telescope.diameter_m, c.telescope.pupil),
            "8 m",
        ),
        (
            "No. lenslets",
            format!(
                "{} × {} (pitch {:.3} m, {} valid)",
                w.n_lenslets,
                w.n_lenslets,
                r.pitch_m,
                lenslets.n_valid()
            ),
            "40",
        ),
        (
            "No. pixels per lenslet",
            format!(
                "{} (pupil sampling) / {} detector pixels of λ/2d",
                w.pixels_per_lenslet, w.detector_pixels
            ),
            "6",
        ),
        (
            "λ_WFS",
            format!("{} band, {:.3} µm", w.band, r.wfs_wavelength_m() * 1e6),
            "V band",
        ),
        (
            "λ_sci",
            format!(
                "{} band, {:.3} µm",
                c.science.band,
                r.science_wavelength_m() * 1e6
            ),
            "K band",
        ),
        ("Read-out noise", format!("{} e⁻", w.read_noise_e), "2 e⁻"),
        (
            "Guide star magnitude",
            format!(
                "{} ({:.1} photons per lenslet per frame)",
                c.source.magnitude, r.photons_per_lenslet
            ),
            "8",
        ),
        (
            "Median wind speed",
            format!("{:.1} m/s (weighted by fraction)", weighted_median_wind(p)),
            "10 m/s",
        ),
        (
            "Sampling frequency",
            format!("{} Hz", c.loop_.frame_rate_hz),
            "1 kHz",
        ),
        (
            "Loop (not in Table 1)",
            format!(
                "integrator g = {}, {} frame delay, {} warm-up + {} exposure frames",
                c.loop_.gain, c.loop_.delay_frames, c.loop_.warmup_frames, c.loop_.exposure_frames
            ),
            "200-frame exposure",
        ),
        (
            "Slope noise (derived)",
            format!(
                "{noise_var:.3} rad² per slope (analytic CoG, {0}×{0} pixels)",
                w.detector_pixels
            ),
            "—",
        ),
    ];
    Ok(rows
        .into_iter()
        .map(|(k, v, p)| (k.to_string(), v, p.to_string()))
        .collect())
}

/// Wind speed of the layer at which the cumulative turbulence fraction reaches one half.
fn weighted_median_wind(p: &Point) -> f64 {
    let mut l: Vec<(f64, f64)> = p
        .config
        .atmosphere
        .layers
        .iter()
        .map(|l| (l.wind_speed_m_per_s, l.fraction))
        .collect();
    l.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = l.iter().map(|x| x.1).sum();
    let mut acc = 0.0;
    for (v, f) in &l {
        acc += f;
        if acc >= total / 2.0 {
            return *v;
        }
    }
    l.last().map_or(0.0, |x| x.0)
}
