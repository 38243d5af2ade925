//! Von Kármán turbulence: phase screens (FFT with sub-harmonics) and frozen-flow layers
//! (paper Table 1: r0 = 15 cm, L0 = 30 m, 3 layers, median wind 10 m/s).

pub mod layers;
pub mod screen;

pub use layers::{AtmosphereSpec, FrozenFlow, LayerSpec};
pub use screen::{PhaseScreen, von_karman_structure_function, von_karman_variance};
