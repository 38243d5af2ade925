//! The `fourier-ao` binary as a user runs it: `reconstruct` on good and bad input.

use crate::common::data_dir;
use fourier_ao::io::npy;
use ndarray::Array2;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fourier-ao-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn vectors(f: &str) -> PathBuf {
    data_dir().join("reconstructor-20x20").join(f)
}

fn reconstruct(
    sx: &Path,
    sy: &Path,
    valid: &Path,
    out: &Path,
    extra: &[&str],
) -> std::process::Output {
    bin()
        .arg("reconstruct")
        .args([
            "--slopes-x",
            sx.to_str().unwrap(),
            "--slopes-y",
            sy.to_str().unwrap(),
        ])
        .args([
            "--valid",
            valid.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn reconstruct_reproduces_a_test_vector() {
    let dir = tmpdir("ok");
    let out = dir.join("phase.npy");
    let grid = dir.join("grid.npy");
    let o = reconstruct(
        &vectors("slopes_x.npy"),
        &vectors("slopes_y.npy"),
        &vectors("valid.npy"),
        &out,
        &[
            "--extension",
            "gerchberg",
            "--iterations",
            "6",
            "--window",
            "6",
            "--periodic",
            "--out-grid",
            grid.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ours = npy::parse(&std::fs::read(&out).unwrap()).unwrap().data;
    let theirs =
        npy::parse(&std::fs::read(vectors("phase_gerchberg_w6_periodic_it6.npy")).unwrap())
            .unwrap()
            .data;
    let pupil = npy::parse(&std::fs::read(vectors("pupil.npy")).unwrap())
        .unwrap()
        .data;
    let rms = crate::common::masked_residual_var(&ours, &theirs, &pupil).sqrt();
    assert!(rms < 1e-8, "rms {rms}");
    assert_eq!(
        npy::parse(&std::fs::read(&grid).unwrap())
            .unwrap()
            .data
            .dim(),
        (32, 32)
    );
}

/// `--precision f32` (the real-time path) and `--gerchberg-iterate real` stay close to the test
/// vector: f32 to 10⁻⁶ of the phase rms, the real iterate within 5 % of the residual rms.
#[test]
fn reconstruct_runs_in_f32_and_with_the_real_iterate() {
    let dir = tmpdir("f32");
    let load = |p: &Path| npy::parse(&std::fs::read(p).unwrap()).unwrap().data;
    let theirs = load(&vectors("phase_gerchberg_w6_periodic_it6.npy"));
    let truth = load(&vectors("phase_true.npy"));
    let pupil = load(&vectors("pupil.npy"));
    let base = ["--iterations", "6", "--window", "6", "--periodic"];
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let o = reconstruct(
            &vectors("slopes_x.npy"),
            &vectors("slopes_y.npy"),
            &vectors("valid.npy"),
            &out,
            &args,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        load(&out)
    };
    let var = |a: &ndarray::Array2<f64>, b: &ndarray::Array2<f64>| {
        crate::common::masked_residual_var(a, b, &pupil)
    };
    let f32_phase = run("f32.npy", &["--precision", "f32"]);
    let rel = var(&f32_phase, &theirs).sqrt() / var(&theirs, &(&theirs * 0.0)).sqrt();
    assert!(rel < 1e-6, "f32 relative rms {rel:e}");
    let real = run("real.npy", &["--gerchberg-iterate", "real"]);
    let (vr, vc) = (var(&real, &truth), var(&theirs, &truth));
    assert!(
        (vr - vc).abs() < 0.05 * vc,
        "real iterate residual {vr} vs {vc}"
    );
}

#[test]
fn reconstruct_rejects_bad_input_with_exit_code_2() {
    let dir = tmpdir("bad");
    let out = dir.join("phase.npy");
    std::fs::write(&out, b"keep me").unwrap();
    let write = |name: &str, a: &Array2<f64>| {
        let p = dir.join(name);
        std::fs::write(&p, npy::to_bytes(a)).unwrap();
        p
    };
    let good_x = vectors("slopes_x.npy");
    let good_y = vectors("slopes_y.npy");
    let valid = vectors("valid.npy");
    let mut nan = Array2::<f64>::zeros((20, 20));
    nan[[3, 4]] = f64::NAN;
    let nan = write("nan.npy", &nan);
    let wrong = write("wrong.npy", &Array2::zeros((20, 19)));
    let small_mask = write("mask16.npy", &Array2::from_elem((16, 16), 1.0));
    let text = dir.join("text.npy");
    std::fs::write(&text, b"not an array").unwrap();
    let mut i8 = npy::to_bytes(&Array2::zeros((20, 20)));
    let pos = i8.windows(3).position(|w| w == b"<f8").unwrap();
    i8[pos..pos + 3].copy_from_slice(b"<c8");
    let cplx = dir.join("complex.npy");
    std::fs::write(&cplx, &i8).unwrap();
    let missing = dir.join("missing.npy");
    let cases: Vec<(&Path, &Path, &Path, &[&str], &str)> = vec![
        (&missing, &good_y, &valid, &[], "missing.npy"),
        (&nan, &good_y, &valid, &[], "non-finite"),
        (&good_x, &wrong, &valid, &[], "not square"),
        (&good_x, &good_y, &small_mask, &[], "differs"),
        (&text, &good_y, &valid, &[], "bad magic"),
        (&cplx, &good_y, &valid, &[], "unsupported dtype"),
        (
            &good_x,
            &good_y,
            &valid,
            &["--window", "0", "--extension", "edge"],
            "window",
        ),
        (&good_x, &good_y, &valid, &["--gamma", "1"], "--noise-var"),
    ];
    for (sx, sy, v, extra, needle) in cases {
        let o = reconstruct(sx, sy, v, &out, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {err}");
        assert!(err.contains(needle), "error for {needle} says: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "one-line error expected: {err}"
        );
    }
    assert_eq!(
        std::fs::read(&out).unwrap(),
        b"keep me",
        "a failed run touched the output"
    );
}
