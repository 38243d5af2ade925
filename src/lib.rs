//! fourier-ao: a reproduction harness for Bond et al. 2017, *Iterative wave-front reconstruction in
//! the Fourier domain* (Opt. Express 25, 11452).
//!
//! Numerics — `optics`, `atmosphere`, `wfs`, `reconstruct`, `correct`, `control`, `science`,
//! `metrics` (with `fft`, `fastmath`, `simd`, `random`, `param`) — live in the `fourier-ao-core`
//! crate (re-exported here) and do no I/O. The harness reads and writes: `experiment` (TOML → plan → run), `pipeline`, `results`, `health`, `tables`, `figures`,
//! `report`, `record` (Rerun), `reference`, `bench`, `io`.

// The numerics, from the core crate (the same module paths as before the split).
pub use fourier_ao_core::{
    atmosphere, control, correct, fastmath, fft, metrics, optics, param, random, reconstruct,
    science, simd, wfs,
};

pub mod bench;
pub mod experiment;
pub mod figures;
pub mod fuzzing;
pub mod health;
pub mod io;
pub mod pipeline;
pub mod probe;
#[cfg(feature = "viz")]
pub mod record;
pub mod reference;
pub mod report;
pub mod results;
pub mod tables;
