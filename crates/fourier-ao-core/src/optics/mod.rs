//! Telescope pupil and photometry (paper Table 1).

pub mod photometry;
pub mod pupil;

pub use pupil::{PupilShape, circular_pupil};
