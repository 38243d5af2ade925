//! Shack–Hartmann wave-front sensors: the geometric model (fast, noise-free) and the diffractive
//! model with photon and read noise (paper §4, Table 1). Both return slopes as phase differences
//! across one lenslet pitch, radians at the WFS wavelength, on the `nL × nL` lenslet grid.

pub mod diffractive;
pub mod geometric;

pub use diffractive::{DiffractiveSh, MAX_SPOT_SIDE, ShScratch, ShSettings};
pub use geometric::geometric_slopes;
