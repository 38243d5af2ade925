//! Telescope pupil and photometry (paper Table 1).

pub mod elt;
pub mod photometry;
pub mod pupil;
pub mod vlt;

pub use pupil::{Aperture, PupilSectors, PupilShape, circular_pupil, rasterise};
