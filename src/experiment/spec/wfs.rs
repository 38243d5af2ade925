//! `[wfs]`: the wave-front sensor of an experiment and the pyramid's options.

use crate::reconstruct::{ForwardModel, PyramidModel, PyramidResponse, ShackHartmannModel};
use crate::wfs::pyramid::{OpticalGainTracking, realised_modulation};
use crate::wfs::{PyramidNormalisation, PyramidPrecision, PyramidSettings};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The wave-front sensors an experiment can use: one variant and one build arm per sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SensorKind {
    /// Diffractive Shack–Hartmann with photon and read noise (paper Table 1).
    Diffractive,
    /// Noise-free geometric Shack–Hartmann (the `d − d_px` difference).
    Geometric,
    /// The geometric SH plus white Gaussian slope noise of the diffractive SH's analytic variance
    /// (this source, detector and threshold; none when `noise = false`): the diffractive sensor's
    /// noise without its spots' non-linearity and optical gain (error-budget switch).
    #[serde(rename = "geometric-noisy")]
    GeometricNoisy,
    /// The modulated pyramid (OOPAO's), options in `[wfs.pyramid]`; photon and read noise as the
    /// diffractive SH's.
    Pyramid,
}

impl SensorKind {
    /// The forward model of the sensor's slopes (what the "rigaut" filter assumes), without
    /// building the sensor.
    pub fn forward_model(self, w: &WfsSpec) -> Arc<dyn ForwardModel> {
        match self {
            SensorKind::Diffractive | SensorKind::Geometric | SensorKind::GeometricNoisy => {
                Arc::new(ShackHartmannModel {
                    samples_per_lenslet: w.pixels_per_lenslet,
                })
            }
            // η = 1 without building the sensor; the built sensor's model carries its own.
            SensorKind::Pyramid => Arc::new(PyramidModel {
                response: w.pyramid.model,
                n_sub: w.n_lenslets,
                modulation_lambda_over_d: realised_modulation(
                    w.pyramid.modulation_lambda_over_d,
                    w.n_lenslets * w.pixels_per_lenslet,
                ),
                eta: 1.0,
            }),
        }
    }
}

/// The wave-front sensor (paper Table 1: 40 lenslets, 6 pixels per lenslet, V band, 2 e⁻).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WfsSpec {
    pub kind: SensorKind,
    pub n_lenslets: usize,
    /// Pupil samples per lenslet `P` (the pupil grid is `nL·P` pixels across).
    pub pixels_per_lenslet: usize,
    /// Minimum light of a valid lenslet, as a share of the brightest lenslet's (OOMAO
    /// `minLightRatio`; the lit fraction for pupils whose full lenslets transmit 1).
    pub min_illumination: f64,
    /// Photometric band of the WFS (its centre wavelength is the WFS wavelength).
    pub band: String,
    /// Detector pixels across one lenslet (pixel λ/2d).
    pub detector_pixels: usize,
    pub read_noise_e: f64,
    /// Photon and read noise on the diffractive WFS.
    pub noise: bool,
    /// Centre-of-gravity threshold in electrons (0 = none).
    pub threshold_e: f64,
    /// Centre-of-gravity threshold as a fraction of the frame's brightest pixel (OOPAO
    /// `threshold_cog`; 0 = none).
    #[serde(skip_serializing_if = "is_zero")]
    pub threshold_relative: f64,
    /// Detector pixel in λ/d: 0.5 (Nyquist, the paper's) or a multiple of it (1.0 = OOPAO's
    /// default non-Shannon SH: Nyquist spots binned 2 × 2).
    #[serde(skip_serializing_if = "is_nyquist")]
    pub pixel_scale_lambda_over_d: f64,
    /// Throughput × quantum efficiency to the WFS detector.
    pub throughput: f64,
    /// The pyramid's options (`kind = "pyramid"`); `min_illumination` is its light ratio.
    #[serde(skip_serializing_if = "PyramidSpec::is_default")]
    pub pyramid: PyramidSpec,
}

/// `[wfs.pyramid]`: the modulated pyramid as OOPAO's `Pyramid` takes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PyramidSpec {
    /// Modulation radius, λ/D (0: unmodulated).
    pub modulation_lambda_over_d: f64,
    /// Modulation points (default `4⌈2πR/4⌉`, OOPAO's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modulation_points: Option<usize>,
    /// Pixels between the pupil images (even).
    pub separation_px: usize,
    /// Pixels between the pupil images and the detector's edge (default `separation_px / 2`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_px: Option<usize>,
    /// Modulation of the valid-pixel selection, λ/D (OOPAO's `calibModulation`).
    pub calibration_modulation_lambda_over_d: f64,
    /// Apex between four focal pixels (OOPAO `psfCentering`).
    pub psf_centering: bool,
    /// `"global"` (the valid pixels' mean, OOPAO's `slopesMaps`) or `"incidence-flux"`.
    pub normalisation: PyramidNormalisation,
    /// The response the reconstructor assumes: `"closed-form"` (the 2-D closed form), or for
    /// comparison `"oomao-1d"` (OOMAO's separable filter) and `"gradient"` (the slope limit).
    #[serde(skip_serializing_if = "is_closed_form")]
    pub model: PyramidResponse,
    /// The focal path's precision: `"f64"` (the reference) or `"f32"` (faster).
    #[serde(skip_serializing_if = "is_f64")]
    pub precision: PyramidPrecision,
    /// Optical-gain compensation: `"none"`, or `"modulation-camera"` (the final filter divided
    /// by the gains the modulation camera's images predict, updated during the run).
    #[serde(skip_serializing_if = "is_no_compensation")]
    pub optical_gains: OpticalGainCompensation,
    /// Frames between two modulation-camera images.
    #[serde(skip_serializing_if = "is_default_camera_every")]
    pub og_camera_every_frames: usize,
    /// Frames between two updates of the final filter.
    #[serde(skip_serializing_if = "is_default_update_every")]
    pub og_update_every_frames: usize,
}

/// `wfs.pyramid.optical_gains`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OpticalGainCompensation {
    /// The filter of the calibration (flat wavefront) throughout.
    #[default]
    None,
    /// The modulation camera's convolutive prediction, `R/OG(f)` (pyramid.md §4).
    ModulationCamera,
}

/// Default frames between two modulation-camera images.
pub const OG_CAMERA_EVERY_FRAMES: usize = 5;
/// Default frames between two optical-gain updates of the final filter.
pub const OG_UPDATE_EVERY_FRAMES: usize = 50;

fn is_no_compensation(c: &OpticalGainCompensation) -> bool {
    *c == OpticalGainCompensation::None
}

fn is_default_camera_every(v: &usize) -> bool {
    *v == OG_CAMERA_EVERY_FRAMES
}

fn is_default_update_every(v: &usize) -> bool {
    *v == OG_UPDATE_EVERY_FRAMES
}

fn is_f64(p: &PyramidPrecision) -> bool {
    *p == PyramidPrecision::F64
}

fn is_closed_form(m: &PyramidResponse) -> bool {
    *m == PyramidResponse::ClosedForm
}

impl Default for PyramidSpec {
    /// The core's defaults ([`PyramidSettings::default`], OOPAO's).
    fn default() -> Self {
        let d = PyramidSettings::default();
        Self {
            modulation_lambda_over_d: d.modulation_lambda_over_d,
            modulation_points: d.modulation_points,
            separation_px: d.separation_px,
            edge_px: d.edge_px,
            calibration_modulation_lambda_over_d: d.calibration_modulation,
            psf_centering: d.psf_centering,
            normalisation: d.normalisation,
            model: d.response,
            precision: d.precision,
            optical_gains: OpticalGainCompensation::None,
            og_camera_every_frames: OG_CAMERA_EVERY_FRAMES,
            og_update_every_frames: OG_UPDATE_EVERY_FRAMES,
        }
    }
}

impl PyramidSpec {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The optical-gain tracking the file asks for.
    pub fn tracking(&self) -> Option<OpticalGainTracking> {
        (self.optical_gains == OpticalGainCompensation::ModulationCamera).then_some(
            OpticalGainTracking {
                camera_every_frames: self.og_camera_every_frames,
                update_every_frames: self.og_update_every_frames,
            },
        )
    }

    /// The sensor's settings for `photons` incident per subaperture and the detector of `w`.
    pub fn settings(&self, w: &WfsSpec, photons: f64, noise: bool) -> PyramidSettings {
        PyramidSettings {
            modulation_lambda_over_d: self.modulation_lambda_over_d,
            modulation_points: self.modulation_points,
            separation_px: self.separation_px,
            edge_px: self.edge_px,
            light_ratio: w.min_illumination,
            calibration_modulation: self.calibration_modulation_lambda_over_d,
            psf_centering: self.psf_centering,
            normalisation: self.normalisation,
            photons_per_subaperture: photons,
            noise,
            read_noise_e: w.read_noise_e,
            response: self.model,
            precision: self.precision,
        }
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_nyquist(v: &f64) -> bool {
    *v == 0.5
}

impl WfsSpec {
    /// Nyquist samples per detector pixel, `2 × pixel_scale_lambda_over_d` (a positive integer).
    pub fn binning(&self) -> Option<usize> {
        let b = 2.0 * self.pixel_scale_lambda_over_d;
        ((1.0..=16.0).contains(&b) && b.fract() == 0.0).then_some(b as usize)
    }
}

impl Default for WfsSpec {
    fn default() -> Self {
        Self {
            kind: SensorKind::Diffractive,
            n_lenslets: 40,
            pixels_per_lenslet: 6,
            min_illumination: 0.5,
            band: "V".into(),
            detector_pixels: 6,
            read_noise_e: 2.0,
            noise: true,
            threshold_e: 0.0,
            threshold_relative: 0.0,
            pixel_scale_lambda_over_d: 0.5,
            throughput: 1.0,
            pyramid: PyramidSpec::default(),
        }
    }
}
