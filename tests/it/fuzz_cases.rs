//! The fuzz targets' regression cases (`fuzz/seeds/<target>/`, where every crash the fuzzer
//! finds is kept) replayed through the targets' own code: CI runs these, not the fuzzer.

use std::path::PathBuf;

fn cases(target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/seeds")
        .join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no cases in {}", dir.display());
    v
}

/// A fuzz target: its name and its body.
type Target = (&'static str, fn(&[u8]));

#[test]
fn fuzz_regression_cases_replay_without_panicking() {
    let targets: [Target; 3] = [
        ("plan_toml", fourier_ao::fuzzing::plan_toml),
        ("npy", fourier_ao::fuzzing::npy),
        ("reconstruct", fourier_ao::fuzzing::reconstruct),
    ];
    for (target, run) in targets {
        for case in cases(target) {
            run(&std::fs::read(&case).unwrap());
        }
    }
}
