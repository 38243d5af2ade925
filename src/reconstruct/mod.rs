//! Fourier-domain wave-front reconstruction (Bond et al. 2017 §2–3): grid, Shack–Hartmann
//! forward models and filters, slope extensions (Hudgin, edge, Gerchberg), the periodic
//! condition, mode removal, the reconstructor itself, noise propagation and a dense MVM baseline.
//! No I/O happens here.

pub mod extension;
pub mod filters;
pub mod fourier;
pub mod grid;
pub mod modes;
pub mod mvm;
pub mod noise;

pub use extension::Extension;
pub use filters::{FilterKind, Mmse};
pub use fourier::{FourierConfig, FourierReconstructor, FourierScratch};
pub use grid::ReconGrid;
pub use modes::ModeRemoval;

/// Invalid reconstructor configuration or input (bad input, never a bug).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ReconError {
    #[error("{0}")]
    Invalid(String),
}
