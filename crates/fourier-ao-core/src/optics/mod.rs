//! Telescope pupil and photometry (paper Table 1). Read in this order: `aperture` (the
//! primitives: aperture, spider, rotation, rasterisation; no telescope), one file per telescope
//! built on them (`vlt`, `elt`), then `pupil` (the choice of pupil, [`PupilShape`]); `photometry`
//! stands apart. No file imports one that comes after it (checked by a test).

// The primitives.
pub mod aperture;

// The telescopes, each built on them.
pub mod elt;
pub mod vlt;

// The choice of pupil.
pub mod pupil;

// Apart: the source's photons.
pub mod photometry;

pub use aperture::{Aperture, Rotation, Spider, circular_pupil, rasterise};
pub use pupil::{PupilSectors, PupilShape};
