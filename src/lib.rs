//! fourier-ao: a reproduction harness for Bond et al. 2017, *Iterative wave-front reconstruction in
//! the Fourier domain* (Opt. Express 25, 11452).
//!
//! Numerics — `optics`, `atmosphere`, `wfs`, `reconstruct`, `correct`, `control`, `science`,
//! `metrics` (with `fft`, `fastmath`, `simd`, `random`, `param`) — do no I/O. The harness reads
//! and writes: `experiment` (TOML → plan → run), `pipeline`, `results`, `tables`, `figures`,
//! `report`, `record` (Rerun), `reference`, `bench`, `io`.

pub mod atmosphere;
pub mod bench;
pub mod control;
pub mod correct;
pub mod experiment;
pub mod fastmath;
pub mod fft;
pub mod figures;
pub mod io;
pub mod metrics;
pub mod optics;
pub mod param;
pub mod pipeline;
pub mod random;
pub mod reconstruct;
#[cfg(feature = "viz")]
pub mod record;
pub mod reference;
pub mod report;
pub mod results;
pub mod science;
pub mod simd;
pub mod tables;
pub mod wfs;
