//! Fourier-domain wave-front reconstruction (Bond et al. 2017 §2–3): the grid, forward models and
//! filters, slope extensions (Hudgin, edge, Gerchberg), the periodic condition, mode removal, the
//! Fourier reconstructor, noise propagation and a dense MVM baseline. No I/O happens here.
//!
//! The loop sees any of them through [`Reconstructor`]: slopes in, a phase estimate out.

pub mod extension;
pub mod filters;
pub mod fourier;
pub mod gerchberg;
pub mod grid;
pub mod interpolate;
pub mod limits;
pub mod model;
pub mod modes;
#[cfg(feature = "mvm")]
pub mod mvm;
pub mod noise;
pub mod spectral;

pub use extension::Extension;
pub use filters::{FilterKind, Mmse};
pub use fourier::{FourierConfig, FourierReconstructor, FourierScratch};
pub use gerchberg::GerchbergIterate;
pub use grid::ReconGrid;
pub use model::{ForwardModel, PyramidModel, PyramidResponse, ShackHartmannModel};
pub use modes::ModeRemoval;

use ndarray::Array2;
use num_complex::Complex64;
use std::sync::Arc;

/// Invalid reconstructor configuration or input (bad input, never a bug).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ReconError {
    #[error("need at least 2 lenslets, got {0}")]
    /// Fewer than 2 lenslets per side.
    TooFewLenslets(usize),
    #[error(
        "grid N = nL + 2·window = {n_lenslets} + 2·{window} = {n} is odd; the waffle frequency needs an even N"
    )]
    /// `N = nL + 2·window` odd.
    OddGrid {
        /// Lenslets per side.
        n_lenslets: usize,
        /// Extension window.
        window: usize,
        /// The grid side.
        n: usize,
    },
    #[error("lenslet pitch must be > 0 m, got {0}")]
    /// A lenslet pitch ≤ 0.
    BadPitch(f64),
    #[error("valid-lenslet mask is {rows}×{cols}, expected {n_lenslets}×{n_lenslets}")]
    /// A mask of the wrong shape.
    MaskShape {
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// Lenslets per side expected.
        n_lenslets: usize,
    },
    #[error("valid-lenslet mask has no valid lenslet")]
    /// No valid lenslet.
    EmptyMask,
    #[error("the Gerchberg re-insertion mask must be a non-empty subset of the valid lenslets")]
    /// A Gerchberg mask that is empty or not within the valid lenslets.
    GerchbergMask,
    #[error("edge correction needs an extension window ≥ 1")]
    /// Edge correction with window 0.
    EdgeNeedsWindow,
    #[error("MMSE needs γ ≥ 0, noise variance ≥ 0, r0 > 0 and L0 > 0, got {0:?}")]
    /// Negative or non-finite MMSE statistics.
    BadMmse(Mmse),
    #[error("the anti-alias filter needs r0 and L0 (give the MMSE statistics)")]
    /// The anti-alias filter without r0 and L0.
    AntialiasNeedsStatistics,
    #[error(
        "the anti-alias filter needs a forward model with an aliasing spectrum (the Shack–Hartmann's)"
    )]
    /// The anti-alias filter on a model without an aliasing spectrum.
    AntialiasUnsupported,
    #[error("the aliasing gain must be finite, got {0}")]
    /// A non-finite aliasing gain.
    BadAliasingGain(f64),
    #[error("samples per lenslet must be ≥ {min}, got {got}")]
    /// Too few samples per lenslet for the model.
    BadSampling {
        /// Samples given.
        got: usize,
        /// The fewest allowed.
        min: usize,
    },
    #[error("pupil samples per lenslet must be ≥ 1, got {0}")]
    /// Zero pupil samples per lenslet.
    BadPupilSampling(usize),
    #[error("SVD failed: {0}")]
    /// The SVD of a dense reconstructor failed.
    Svd(String),
}

impl ReconError {
    /// The configuration parameter at fault, as named in experiment files' `[reconstructor]` and
    /// `[wfs]` tables.
    pub fn parameter(&self) -> &'static str {
        match self {
            ReconError::TooFewLenslets(_) => "n_lenslets",
            ReconError::OddGrid { .. } | ReconError::EdgeNeedsWindow => "window",
            ReconError::BadPitch(_) => "pitch_m",
            ReconError::MaskShape { .. } | ReconError::EmptyMask => "valid",
            ReconError::BadMmse(_) => "gamma",
            ReconError::AntialiasNeedsStatistics | ReconError::AntialiasUnsupported => "filter",
            ReconError::BadAliasingGain(_) => "aliasing_gain",
            ReconError::BadSampling { .. } | ReconError::BadPupilSampling(_) => {
                "pixels_per_lenslet"
            }
            ReconError::Svd(_) => "kind",
            ReconError::GerchbergMask => "gerchberg_min_illumination",
        }
    }
}

/// A reconstructor as the loop uses it: one frame of `nL × nL` slopes (radians of phase difference
/// across `d`, zero outside valid lenslets) in, a phase estimate out. Implementations own their
/// per-frame buffers; [`Reconstructor::fresh`] gives another with the same plan.
pub trait Reconstructor: Send {
    /// The reconstruction grid.
    fn grid(&self) -> &ReconGrid;
    /// The `nL × nL` valid-lenslet mask.
    fn valid(&self) -> &Array2<bool>;
    /// Reconstructs one frame.
    fn reconstruct(&mut self, sx: &[f64], sy: &[f64]);
    /// The last frame's phase on the pupil pixel grid (radians at the WFS wavelength), piston
    /// removed over the pixels of valid lenslets.
    fn phase_pupil(&mut self, out: &mut [f64]);
    /// The last frame's phase spectrum on the `N × N` grid (transposed layout, scaled so the grid
    /// phase is `Re(IDFT)`), for correctors that project in the Fourier domain.
    fn spectrum(&self) -> &[Complex64];
    /// The last frame's spectrum, writable (a Fourier controller replaces it by its command before
    /// the phase is formed); `None` where the reconstructor has no spectrum.
    fn spectrum_mut(&mut self) -> Option<&mut [Complex64]> {
        None
    }
    /// The slopes the last frame's filter saw (`N × N`, extended where the method extends).
    fn extended_slopes(&self) -> (&[f64], &[f64]);
    /// A reconstructor of the same plan with its own buffers.
    fn fresh(&self) -> Box<dyn Reconstructor>;
    /// Multiplies the final filter by `factor` (`N × N`, natural layout, real and even), relative
    /// to the filter as built — a sensor's optical-gain compensation. `false` where the
    /// reconstructor has no per-frequency filter (it is left as it is).
    fn set_final_filter_factor(&mut self, _factor: &[f64]) -> bool {
        false
    }
}

/// The Fourier reconstructor with its buffers.
pub struct FourierStage {
    plan: Arc<FourierReconstructor>,
    scratch: FourierScratch,
}

impl FourierStage {
    /// A stage of the plan with its own buffers.
    pub fn new(plan: Arc<FourierReconstructor>) -> Self {
        let scratch = plan.make_scratch();
        Self { plan, scratch }
    }
}

impl Reconstructor for FourierStage {
    fn grid(&self) -> &ReconGrid {
        self.plan.grid()
    }

    fn valid(&self) -> &Array2<bool> {
        self.plan.valid()
    }

    fn reconstruct(&mut self, sx: &[f64], sy: &[f64]) {
        self.plan.reconstruct(sx, sy, &mut self.scratch);
    }

    fn phase_pupil(&mut self, out: &mut [f64]) {
        self.plan.phase_pupil(&mut self.scratch, out);
    }

    fn spectrum(&self) -> &[Complex64] {
        &self.scratch.spectrum
    }

    fn spectrum_mut(&mut self) -> Option<&mut [Complex64]> {
        Some(&mut self.scratch.spectrum)
    }

    fn extended_slopes(&self) -> (&[f64], &[f64]) {
        (&self.scratch.sx, &self.scratch.sy)
    }

    fn fresh(&self) -> Box<dyn Reconstructor> {
        Box::new(FourierStage::new(self.plan.clone()))
    }

    fn set_final_filter_factor(&mut self, factor: &[f64]) -> bool {
        self.plan = Arc::new(self.plan.with_final_filter_factor(factor));
        true
    }
}
