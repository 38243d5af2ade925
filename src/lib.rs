//! fourier-ao: a reproduction harness for Bond et al. 2017, *Iterative wave-front reconstruction in
//! the Fourier domain* (Opt. Express 25, 11452).
//!
//! Numerics (`fft`, `optics`, `reconstruct`) do no I/O; the harness modules (`io`, CLI) do.

pub mod atmosphere;
pub mod bench;
pub mod control;
pub mod experiment;
pub mod fastmath;
pub mod fft;
pub mod figures;
pub mod io;
pub mod metrics;
pub mod optics;
pub mod reconstruct;
#[cfg(feature = "viz")]
pub mod record;
pub mod reference;
pub mod science;
pub mod simd;
pub mod tables;
pub mod wfs;
