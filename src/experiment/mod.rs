//! Experiments: TOML spec → validated plan (sweeps × seeds → jobs) → run (rayon, cache).
//! This is the only module of the library that uses rayon.

pub mod build;
pub mod calibrate;
pub mod describe;
pub mod diagnostics;
pub mod limits;
pub mod plan;
pub mod resolve;
pub mod run;
pub mod shard;
pub mod spec;

pub use plan::{ConfigError, Plan, Point};
pub use run::{JobRecord, Missing, RunOptions, missing_jobs, run_plan};
pub use shard::{Assignment, Shard, assign};
