//! The modulated pyramid wave-front sensor (reference `pyramid.md` §1; OOPAO `Pyramid`): the pupil
//! field, tilted around a circle of `R` λ/D (the modulation), is focused on a four-faceted glass
//! pyramid whose apex sits at the corner of four focal pixels; each facet re-images the pupil on
//! the detector, and the four pupil images `I1…I4` give the slopes-maps
//! `Sx = (I1 − I2 + I4 − I3)/n`, `Sy = (I1 + I2 − I3 − I4)/n` on the valid pixels, minus those of
//! a flat wavefront (OOPAO's signs; [`Pyramid::measure`] returns the harness's, `+∂φ/∂x`).
//!
//! Sampling exactly as OOPAO's: `N = p·nL` pupil pixels, `s` pixels between the pupil images and
//! `e` at the detector's edge, detector side `nD = 2 nL + s + 2e`, FFT side `M = p·nD` (focal
//! sampling `nD/nL` px per λ/D), the modulation tilt `R·(cos θᵢ Tx + sin θᵢ Ty)` with
//! `Tx = linspace(−π, π, N)` (so the radius is `R·N/(N − 1)` λ/D), `4⌈2πR/4⌉` points.

mod focal;
mod gains;
mod measured;
mod optics;
mod tracking;
mod transfer;

pub use gains::{FocalCumulative, convolutive_w};
pub use measured::{MEASURED_INTERIOR, MEASURED_POKE_RAD, MeasuredPyramidModel};
pub use optics::Pyramid;
pub use tracking::{OPTICAL_GAIN_RANGE, OpticalGainTracking, optical_gain};
pub use transfer::measure_transfer;

use super::lenslets::LensletGeometry;
use super::{Slopes, WaveFrontSensor};
use crate::param::{ParamError, require};
use crate::random::SimRng;
use crate::reconstruct::ReconGrid;
use crate::reconstruct::model::{ForwardModel, PyramidModel, PyramidResponse};
use ndarray::Array2;
use std::f64::consts::PI;
use std::sync::Arc;

/// How the four pupil images are normalised (OOPAO `postProcessing`); `"global"` or
/// `"incidence-flux"` in an experiment file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum PyramidNormalisation {
    /// `n` = the frame's mean of `I1 + I2 + I3 + I4` over the valid pixels (`'slopesMaps'`).
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "global"))]
    GlobalMean,
    /// `n` = the photons incident on a fully lit subaperture (`'slopesMaps_incidence_flux'`).
    IncidenceFlux,
}

/// The precision of the pyramid's focal path (its transforms and fields); the detector, the
/// intensities and the slopes are `f64` in both. `"f64"` or `"f32"` in an experiment file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum PyramidPrecision {
    /// Double precision (the reference; parity with OOPAO to 1e-6 of the signal rms).
    #[default]
    F64,
    /// Single precision: rustfft's AVX kernels run twice the lanes (OOPAO's own precision).
    F32,
}

/// What the pyramid is built with.
#[derive(Debug, Clone, PartialEq)]
pub struct PyramidSettings {
    /// Modulation radius `R`, λ/D (0: unmodulated).
    pub modulation_lambda_over_d: f64,
    /// Modulation points (default `4⌈2πR/4⌉`, 1 without modulation).
    pub modulation_points: Option<usize>,
    /// Pixels between the pupil images, `s` (even).
    pub separation_px: usize,
    /// Pixels between the pupil images and the detector's edge, `e` (default `s/2`).
    pub edge_px: Option<usize>,
    /// Valid pixels: `I1 + … + I4` at least this share of its maximum, at the calibration modulation.
    pub light_ratio: f64,
    /// Modulation of the valid-pixel selection, λ/D (OOPAO's 50; capped at `N/2 − 1`).
    pub calibration_modulation: f64,
    /// Apex at the corner of four focal pixels (OOPAO `psfCentering = True`), else on a pixel.
    pub psf_centering: bool,
    /// How the four pupil images are normalised into slopes-maps.
    pub normalisation: PyramidNormalisation,
    /// Photons incident on a fully lit subaperture per frame.
    pub photons_per_subaperture: f64,
    /// Photon noise, then read noise rounded to whole electrons (OOPAO's order).
    pub noise: bool,
    /// Read noise, electrons rms per pixel.
    pub read_noise_e: f64,
    /// The response the loop sensor reports as its forward model.
    pub response: PyramidResponse,
    /// The focal path's precision.
    pub precision: PyramidPrecision,
}

impl Default for PyramidSettings {
    fn default() -> Self {
        Self {
            modulation_lambda_over_d: 3.0,
            modulation_points: None,
            separation_px: 2,
            edge_px: None,
            light_ratio: 0.5,
            calibration_modulation: 50.0,
            psf_centering: true,
            normalisation: PyramidNormalisation::GlobalMean,
            photons_per_subaperture: 1.0,
            noise: false,
            read_noise_e: 0.0,
            response: PyramidResponse::ClosedForm,
            precision: PyramidPrecision::F64,
        }
    }
}

impl PyramidSettings {
    /// The settings' own ranges on a pupil of `n_px` pixels and `n_sub` subapertures: `p = N/nL`
    /// 1 or even, an even separation, a modulation radius in `[0, N/2)`, at least one point, a
    /// light ratio in (0, 1], a calibration modulation > 0.
    pub fn check(&self, n_px: usize, n_sub: usize) -> Result<(), ParamError> {
        require(
            n_sub >= 2 && n_px.is_multiple_of(n_sub),
            "n_lenslets",
            || format!("the pupil's {n_px} pixels are not a multiple of {n_sub} subapertures"),
        )?;
        let p = n_px / n_sub;
        require(p == 1 || p.is_multiple_of(2), "pixels_per_lenslet", || {
            format!("must be 1 or even for the pyramid, got {p}")
        })?;
        let s = self.separation_px;
        require(s.is_multiple_of(2), "separation_px", || {
            format!("must be even, got {s}")
        })?;
        let r = self.modulation_lambda_over_d;
        require(
            r >= 0.0 && r < n_px as f64 / 2.0,
            "modulation_lambda_over_d",
            || {
                format!(
                    "must be in [0, {}) for {n_px} pupil pixels, got {r}",
                    n_px / 2
                )
            },
        )?;
        require(
            self.modulation_points != Some(0),
            "modulation_points",
            || "must be at least 1".into(),
        )?;
        require(
            self.light_ratio > 0.0 && self.light_ratio <= 1.0,
            "light_ratio",
            || format!("must be in (0, 1], got {}", self.light_ratio),
        )?;
        let c = self.calibration_modulation;
        require(
            c > 0.0 && c.is_finite(),
            "calibration_modulation_lambda_over_d",
            || format!("must be > 0, got {c}"),
        )
    }
}

/// The modulation radius OOPAO's tilts realise on `n_px` pupil pixels for a nominal `r` λ/D:
/// `r·N/(N − 1)` (the ramp `linspace(−π, π, N)` spans `N − 1` pixels).
pub fn realised_modulation(r_lambda_over_d: f64, n_px: usize) -> f64 {
    let n = n_px as f64;
    r_lambda_over_d * n / (n - 1.0)
}

/// OOPAO's number of modulation points for a radius of `r` λ/D: `4⌈2πr/4⌉`, 1 for `r = 0`.
pub fn modulation_points(r_lambda_over_d: f64) -> usize {
    if r_lambda_over_d <= 0.0 {
        1
    } else {
        4 * ((2.0 * PI * r_lambda_over_d / 4.0).ceil() as usize)
    }
}

/// The pyramid as a loop sensor: OPD → phase at the WFS wavelength → slopes-maps in the harness's
/// sign, with the closed-form forward model of its η and realised modulation radius.
pub struct PyramidWfs {
    pyramid: Pyramid,
    wavelength_m: f64,
    phase_rad: Array2<f64>,
    model: Arc<PyramidModel>,
    tracker: Option<tracking::OgTracker>,
}

impl PyramidWfs {
    /// The loop sensor of `pyramid` at `wavelength_m`.
    pub fn new(pyramid: Pyramid, wavelength_m: f64) -> Self {
        let n = pyramid.pupil_px();
        let model = Arc::new(PyramidModel {
            response: pyramid.settings().response,
            n_sub: pyramid.geometry().n_lenslets,
            modulation_lambda_over_d: pyramid.realised_modulation(),
            eta: pyramid.eta(),
        });
        Self {
            pyramid,
            wavelength_m,
            phase_rad: Array2::zeros((n, n)),
            model,
            tracker: None,
        }
    }

    /// The sensor with optical-gain tracking from its modulation camera at `cadence`: the loop
    /// divides the reconstructor's final filter by the estimated optical gains.
    pub fn with_optical_gain_tracking(mut self, cadence: OpticalGainTracking) -> Self {
        self.tracker = Some(tracking::OgTracker::new(&mut self.pyramid, cadence));
        self
    }

    /// The planned sensor.
    pub fn pyramid(&self) -> &Pyramid {
        &self.pyramid
    }
}

impl WaveFrontSensor for PyramidWfs {
    fn geometry(&self) -> &LensletGeometry {
        self.pyramid.geometry()
    }

    fn forward_model(&self) -> Arc<dyn ForwardModel> {
        self.model.clone()
    }

    fn forward_model_on(&self, grid: &ReconGrid) -> Arc<dyn ForwardModel> {
        match self.model.response {
            PyramidResponse::Measured => Arc::new(MeasuredPyramidModel::measure(
                &mut self.pyramid.clone(),
                grid,
            )),
            _ => self.model.clone(),
        }
    }

    /// The noise law of the global normalisation, per valid pixel and axis (reference
    /// `pyramid.md` §2.4): `1/(η n) + 4 σ_e²/(η n)²`, `σ_e² = σ_RON² + 1/12` for the rounded read
    /// noise, `n` the photons incident per subaperture — in signal units, not radians.
    fn slope_noise_var_rad2(&self) -> f64 {
        let s = self.pyramid.settings();
        if !s.noise {
            return 0.0;
        }
        let eta_n = self.pyramid.eta() * s.photons_per_subaperture;
        let sigma_e2 = if s.read_noise_e > 0.0 {
            s.read_noise_e.powi(2) + 1.0 / 12.0
        } else {
            0.0
        };
        1.0 / eta_n + 4.0 * sigma_e2 / (eta_n * eta_n)
    }

    fn measure(&mut self, opd_m: &Array2<f64>, rng: &mut SimRng, slopes: &mut Slopes) {
        let k = 2.0 * PI / self.wavelength_m;
        self.phase_rad.zip_mut_with(opd_m, |p, &o| *p = k * o);
        let phase = std::mem::take(&mut self.phase_rad);
        self.pyramid.measure(&phase, rng, slopes);
        if let Some(t) = &mut self.tracker {
            t.after_measure(&mut self.pyramid, &phase);
        }
        self.phase_rad = phase;
    }

    fn final_filter_factor(&mut self, grid: &ReconGrid) -> Option<Vec<f64>> {
        self.tracker.as_mut()?.factor(grid)
    }

    fn optical_gains(&self) -> Option<&[f64]> {
        self.tracker.as_ref().and_then(|t| t.last())
    }
}
