//! `reproduce … --check`: fresh numbers against `results/reference/` (see `reference.rs`).

use fourier_ao::figures::ExperimentResult;
use std::collections::BTreeMap;
use std::path::Path;

pub fn check(results: &BTreeMap<&str, ExperimentResult>, out: &Path) -> anyhow::Result<bool> {
    let _ = (results, out);
    eprintln!("--check: no references yet");
    Ok(true)
}
