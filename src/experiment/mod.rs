//! Experiments: the TOML file → validated points → jobs → records, a pipeline read top to bottom
//! in the order of the modules below; no module imports one that comes after it (checked by a
//! test). This is the only module of the library that uses rayon.
//!
//! - `spec`: the experiment file as written (fields, defaults);
//! - `diagnostics`, `limits`: where in the file an error is; the sizes a run may take;
//! - `resolve`: one point's defaults, validation and derived numbers (the pupil's raster among them);
//! - `plan`: sweeps and cases → points, × seeds → jobs;
//! - `groups`: jobs that share one simulation (the unit of work), a selection of them;
//! - `cache`: model version, keys and paths of everything cached on disk;
//! - `calibrate`: the calibrated MVM's matrices, through the cache folder the caller passes;
//! - `build`: a point → the loop's parts (pupil, sensor, reconstructor, corrector, atmosphere);
//! - `describe`: a point's parameters as a table;
//! - `run`: jobs → records (rayon, cache, recordings);
//! - `shard`: a partition of the groups over processes (`--shard`);
//! - `schema`: the field reference of the file, generated from `spec` and checked against the
//!   validators (`fourier-ao schema`).

pub mod spec;

pub mod diagnostics;
pub mod limits;

pub mod resolve;

pub mod plan;

pub mod groups;

pub mod cache;

pub mod calibrate;

pub mod build;

pub mod describe;

pub mod run;

/// A closed-loop job's residual phases at chosen frames, for probes.
pub mod residuals;

pub mod shard;

pub mod schema;

pub use cache::{Missing, missing_jobs};
pub use groups::Assignment;
pub use plan::{ConfigError, Plan, Point};
pub use run::{JobRecord, RunOptions, run_plan};
pub use shard::{Shard, assign};
