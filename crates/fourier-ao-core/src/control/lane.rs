//! The science path the lanes share, and one lane: reconstructor → controller → corrector.

use super::*;

/// The science path shared by the lanes of a run: the camera (none when only the residual
/// variance is wanted), the PSD estimator and the mask the residual variance is taken over.
pub struct SciencePath {
    /// The science camera (none when only the residual variance is wanted).
    pub camera: Option<ScienceCamera>,
    /// The residual and turbulence PSD accumulator.
    pub psd: PsdEstimator,
    /// Where the residual variance (and rms) is evaluated (> 0): the pupil.
    pub mask: Array2<f64>,
    /// The petal metric, for pupils split by spiders.
    pub petals: Option<PetalMetric>,
    /// WFS wavelength (the PSDs and the residual variance are reported in radians there).
    pub wfs_wavelength_m: f64,
}

/// One corrected path through the loop: its reconstructor, controller, corrector, and what the
/// science path accumulates from its residual.
pub struct Lane {
    /// Slopes → phase estimate.
    pub reconstructor: Box<dyn Reconstructor>,
    /// Phase estimate → correction on the pupil grid.
    pub corrector: Box<dyn Corrector>,
    /// Increments → commands (gain, delay).
    pub controller: Controller,
    pub(super) commands: Vec<f64>,
    pub(super) residual_m: Array2<f64>,
    pub(super) estimate_m: Array2<f64>,
    pub(super) psf_sum: Option<Array2<f64>>,
    pub(super) psd_sum: Vec<f64>,
    pub(super) strehl_sum: f64,
    pub(super) var_sum: f64,
    /// Petal pistons of this frame and their sums over the exposure, m.
    pub(super) petal_now: Vec<f64>,
    pub(super) petal_sum: Vec<f64>,
    pub(super) out: RunOutput,
}

impl Lane {
    /// A lane on an `n_px × n_px` pupil grid, commands at rest.
    pub fn new(
        reconstructor: Box<dyn Reconstructor>,
        corrector: Box<dyn Corrector>,
        controller: Controller,
        n_px: usize,
    ) -> Self {
        Self {
            commands: vec![0.0; corrector.n_commands()],
            reconstructor,
            corrector,
            controller,
            residual_m: Array2::zeros((n_px, n_px)),
            estimate_m: Array2::zeros((n_px, n_px)),
            psf_sum: None,
            psd_sum: Vec::new(),
            strehl_sum: 0.0,
            var_sum: 0.0,
            petal_now: Vec::new(),
            petal_sum: Vec::new(),
            out: RunOutput::default(),
        }
    }
}
