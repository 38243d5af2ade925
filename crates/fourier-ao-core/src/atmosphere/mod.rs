//! Von Kármán turbulence: the spectrum and its statistics, phase screens (FFT with sub-harmonics)
//! and frozen-flow layers (paper Table 1: r0 = 15 cm, L0 = 30 m, 3 layers, median wind 10 m/s).

pub mod boiling;
pub mod layers;
pub mod psd;
pub mod screen;

pub use layers::{AtmosphereSpec, FrozenFlow, LayerSpec, TurbulenceBand, WindChange};
pub use psd::{von_karman_psd, von_karman_structure_function, von_karman_variance};
pub use screen::{PhaseScreen, SpatialBand};

use ndarray::Array2;

/// The first part of the optical path: turbulent OPD (metres) on the pupil grid, frame by frame.
pub trait Turbulence {
    /// Writes the OPD of frame `frame` into `out` (overwriting it).
    fn opd_m(&mut self, frame: usize, out: &mut Array2<f64>);
}

impl Turbulence for FrozenFlow {
    fn opd_m(&mut self, frame: usize, out: &mut Array2<f64>) {
        FrozenFlow::opd_m(self, frame, out)
    }
}

/// A turbulence plus a static OPD map (an injected petal piston, a fixed aberration).
pub struct WithStaticOpd<T> {
    /// The moving turbulence.
    pub turbulence: T,
    /// The static OPD added to every frame, m on the pupil grid.
    pub static_opd_m: Array2<f64>,
}

impl<T: Turbulence> Turbulence for WithStaticOpd<T> {
    fn opd_m(&mut self, frame: usize, out: &mut Array2<f64>) {
        self.turbulence.opd_m(frame, out);
        *out += &self.static_opd_m;
    }
}

/// No turbulence (zero OPD): the loop driven by its own noise only.
pub struct NoTurbulence;

impl Turbulence for NoTurbulence {
    fn opd_m(&mut self, _frame: usize, out: &mut Array2<f64>) {
        out.fill(0.0);
    }
}
