//! Shared helpers for the integration tests.

use fourier_ao::io::npy;
use ndarray::Array2;
use std::path::{Path, PathBuf};

/// An empty folder `<temp>/fourier-ao-<prefix>-<name>-<pid>` (removed first if a run left it).
pub fn fresh_tmpdir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fourier-ao-{prefix}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `fourier-ao run` on the experiment file `name` written with `text` in `dir` (tables and cache
/// there too, no recordings): the exit code and standard error.
pub fn run_experiment_text(dir: &Path, name: &str, text: &str) -> (Option<i32>, String) {
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    run_experiment_file(dir, &file, &["--no-rerun"])
}

/// `fourier-ao run FILE --out DIR` with the options `extra`: the exit code and standard error.
pub fn run_experiment_file(dir: &Path, file: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(dir)
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

/// The job records of the experiment text `toml` (read as file `name`), run in a fresh folder on
/// `threads` threads without recordings.
pub fn run_plan_text(
    name: &str,
    toml: &str,
    threads: usize,
) -> Vec<fourier_ao::experiment::JobRecord> {
    let plan = fourier_ao::experiment::Plan::from_toml(toml, name, false, None).unwrap();
    let out = fresh_tmpdir("plan", name.trim_end_matches(".toml"));
    fourier_ao::experiment::run_plan(
        &plan,
        &fourier_ao::experiment::RunOptions::new(&out, false, Some(threads)),
    )
    .unwrap()
}

/// The long-exposure K Strehl of the first job in `out/tables/<table>.csv`, as written.
pub fn first_strehl(out: &Path, table: &str) -> String {
    let t = std::fs::read_to_string(out.join("tables").join(format!("{table}.csv"))).unwrap();
    let header: Vec<&str> = t.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "strehl_k").unwrap();
    t.lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(col)
        .unwrap()
        .to_owned()
}

pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// A test data file, by its path under `tests/data`.
pub fn load_npy(rel: &str) -> Array2<f64> {
    read_npy(&data_dir().join(rel))
}

/// An NPY file anywhere (e.g. one a command just wrote); panics naming the path.
pub fn read_npy(path: &Path) -> Array2<f64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    npy::parse(&bytes)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .data
}

/// Variance over `mask` of `a − b` after removing its mean over `mask`.
pub fn masked_residual_var(a: &Array2<f64>, b: &Array2<f64>, mask: &Array2<f64>) -> f64 {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .zip(mask)
        .filter(|(_, m)| **m > 0.0)
        .map(|((x, y), _)| x - y)
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64
}
