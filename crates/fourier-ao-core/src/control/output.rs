//! What a run gives: the per-frame view an observer (recorder) sees, and the run's outputs.

use super::*;

/// What a frame exposes to an observer (recorder); borrowed, nothing is copied unless asked.
pub struct FrameView<'a> {
    /// Frame index from the start of the run (warm-up included).
    pub step: usize,
    /// Turbulent OPD on the pupil grid, m.
    pub turbulence_m: &'a Array2<f64>,
    /// Residual OPD after correction, m.
    pub residual_m: &'a Array2<f64>,
    /// This frame's reconstruction, m.
    pub reconstruction_m: &'a Array2<f64>,
    /// Measured x slopes, `nL × nL`, rad across `d`.
    pub slopes_x_rad: &'a Array2<f64>,
    /// Measured y slopes, `nL × nL`, rad across `d`.
    pub slopes_y_rad: &'a Array2<f64>,
    /// `N × N` extended slopes (row-major).
    pub extended_x_rad: &'a [f64],
    /// `N × N` extended y slopes (row-major).
    pub extended_y_rad: &'a [f64],
    /// Instantaneous on-axis Strehl at the science wavelength.
    pub strehl: f64,
}

/// Receives frames; `wants(step)` decides whether `frame` is called with images.
pub trait FrameObserver {
    /// Whether frame `step` is to be observed.
    fn wants(&self, step: usize) -> bool;
    /// Observes one frame.
    fn frame(&mut self, view: &FrameView<'_>);
}

/// An observer that takes nothing.
pub struct NoObserver;
impl FrameObserver for NoObserver {
    fn wants(&self, _: usize) -> bool {
        false
    }
    fn frame(&mut self, _: &FrameView<'_>) {}
}

/// Wall time spent per stage, seconds.
#[derive(Debug, Clone, Copy, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StageTimes {
    /// Turbulence: moving and summing the layers.
    pub atmosphere_s: f64,
    /// Wave-front sensor: optics, detector, slopes.
    pub wfs_s: f64,
    /// Reconstruction, control and correction.
    pub reconstruction_s: f64,
    /// Science camera and metrics.
    pub science_s: f64,
}

/// Results of one run.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RunOutput {
    /// Instantaneous on-axis K Strehl, every frame (warm-up included).
    pub strehl: Vec<f64>,
    /// Residual rms over the pupil, nm, piston removed, every frame.
    pub residual_rms_nm: Vec<f64>,
    /// The turbulence's rms over the pupil, nm, piston removed, every frame of a closed loop
    /// (empty in open loop): what the residual is judged against when the turbulence drifts.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub turbulence_rms_nm: Vec<f64>,
    /// `rms_k P_k` of the residual's petal pistons, nm, every frame (pupils with spiders).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub petal_rms_nm: Vec<f64>,
    /// Each petal's residual piston `P_k` averaged over the exposure, nm (pupils with spiders).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub petal_piston_nm: Vec<f64>,
    /// Long-exposure Strehl over the exposure, OTF (on-axis) definition: the mean of the
    /// instantaneous on-axis values, since every frame carries the same energy.
    pub long_strehl: f64,
    /// Long-exposure Strehl from the accumulated PSF's peak (when the PSF is accumulated).
    pub long_strehl_peak: Option<f64>,
    /// Long-exposure Strehl by OOMAO's `imager` estimator, `Σ|OTF| / Σ|OTF_DL|` of the accumulated
    /// PSF (when the PSF is accumulated).
    #[cfg_attr(feature = "serde", serde(default))]
    pub long_strehl_otf: Option<f64>,
    /// Maréchal `exp(−σ²)` of the mean residual variance at the science wavelength.
    pub marechal: f64,
    /// Mean residual variance over the exposure, rad² at the WFS wavelength.
    pub residual_var_wfs_rad2: f64,
    /// Long-exposure image (diffraction-limited peak = 1), when asked: the PSF, or the raw
    /// contrast behind the camera's coronagraph.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub psf: Option<Array2<f64>>,
    /// Radially averaged residual and turbulent PSDs, `(f cycles/m, rad² m² at the WFS wavelength)`.
    pub psd_residual: Vec<(f64, f64)>,
    /// The turbulence's radial PSD, same units as `psd_residual`.
    pub psd_turbulence: Vec<(f64, f64)>,
    /// The residual's 2-D PSD (FFT order, rad² m² at the WFS wavelength, step
    /// [`crate::metrics::PsdEstimator::df`]), when the PSDs are accumulated.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub psd_residual_2d: Option<Array2<f64>>,
    /// The first exposure frame's slopes, when asked.
    pub snapshot: Option<Snapshot>,
    /// The sensor's last optical-gain estimate along `ν_x` (`ν_y = 0`), `(ν cycles per pupil,
    /// OG)`, when it tracks them (the pyramid's modulation camera).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub optical_gains: Vec<(f64, f64)>,
    /// A Fourier controller's state at the end of the run (gains, layers, cost).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub control: Option<ControlSummary>,
    /// Wall time per stage.
    pub times: StageTimes,
}

/// Per-run switches for the expensive products.
#[derive(Debug, Clone, Copy, Default)]
pub struct Products {
    /// Accumulate the long-exposure PSF.
    pub psf: bool,
    /// Accumulate the residual and turbulent PSDs.
    pub psd: bool,
    /// Keep the measured and extended x slopes of the first exposure frame.
    pub snapshot: bool,
}

/// Slopes of one frame: measured `nL × nL` and extended `N × N` x slopes (radians).
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Snapshot {
    /// Lenslets per side.
    pub n_lenslets: usize,
    /// Reconstruction grid side `N`.
    pub grid_n: usize,
    /// Measured x slopes, `nL × nL` row-major, rad.
    pub measured_x_rad: Vec<f64>,
    /// Extended x slopes, `N × N` row-major, rad.
    pub extended_x_rad: Vec<f64>,
}

/// A layer as a run reports it: `(v_x, v_y m/s, likelihood)`.
pub type LayerTriple = (f64, f64, f64);

/// A Fourier controller's state at the end of a run.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ControlSummary {
    /// Integrator gain per bin (`N × N`, natural layout: row `k_y`, column `k_x`, FFT order).
    pub gain_map: Vec<f64>,
    /// Grid side `N`.
    pub grid_n: usize,
    /// Identified layers, `(v_x, v_y m/s, likelihood)` (PFC).
    pub layers: Vec<LayerTriple>,
    /// Every estimate's layers, `(frame, layers)` as in `layers` (PFC).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub layer_history: Vec<(usize, Vec<LayerTriple>)>,
    /// Canonical modes run by a predictor (PFC) and with a non-zero gain or a predictor.
    pub predicted_modes: usize,
    /// Canonical modes controlled.
    pub controlled_modes: usize,
    /// Predicted modes the supervisor returned to their integrator, over the run (PFC).
    #[cfg_attr(feature = "serde", serde(default))]
    pub reverted_modes: usize,
    /// Estimates made, and their wall time per loop frame, s.
    pub estimates: usize,
    /// Wall time of the estimates divided by the frames run, s.
    pub estimate_s_per_frame: f64,
}
