//! fourier-ao: a reproduction harness for Bond et al. 2017, *Iterative wave-front reconstruction in
//! the Fourier domain* (Opt. Express 25, 11452).
//!
//! Numerics (`fft`, `optics`, `reconstruct`) do no I/O; the harness modules (`io`, CLI) do.

pub mod fft;
pub mod io;
pub mod optics;
pub mod reconstruct;
pub mod atmosphere;
pub mod wfs;
pub mod science;
pub mod metrics;
pub mod control;
pub mod experiment;
#[cfg(feature = "viz")]
pub mod record;
pub mod tables;
pub mod bench;
pub mod figures;
pub mod reference;
