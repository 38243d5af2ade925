//! The `fourier-ao` binary as a user runs it: `reconstruct` on good and bad input, and its help.

use crate::common::{data_dir, read_npy};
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
            "--no-tip-tilt",
            "--out-grid",
            grid.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ours = read_npy(&out);
    let theirs = read_npy(&vectors("phase_gerchberg_w6_periodic_it6.npy"));
    let pupil = read_npy(&vectors("pupil.npy"));
    let rms = crate::common::masked_residual_var(&ours, &theirs, &pupil).sqrt();
    assert!(rms < 1e-8, "rms {rms}");
    assert_eq!(read_npy(&grid).dim(), (32, 32));
}

/// NaN outside the mask (MATLAB data often has it there) is ignored as any value there is: the
/// phase equals that of zeros in its place.
#[test]
fn reconstruct_ignores_nan_outside_the_mask() {
    let dir = tmpdir("nan-outside");
    let valid = read_npy(&vectors("valid.npy"));
    assert_eq!(
        valid[[0, 0]],
        0.0,
        "the corner lenslet is outside the pupil"
    );
    let mut sx = read_npy(&vectors("slopes_x.npy"));
    sx[[0, 0]] = 0.0;
    let zeros = dir.join("zeros.npy");
    std::fs::write(&zeros, npy::to_bytes(&sx)).unwrap();
    sx[[0, 0]] = f64::NAN;
    let nan = dir.join("nan.npy");
    std::fs::write(&nan, npy::to_bytes(&sx)).unwrap();
    let (a, b) = (dir.join("a.npy"), dir.join("b.npy"));
    for (x, out) in [(&zeros, &a), (&nan, &b)] {
        let o = reconstruct(x, &vectors("slopes_y.npy"), &vectors("valid.npy"), out, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(read_npy(&a), read_npy(&b));
}

/// `--window auto` takes the window whose grid has the smallest prime factors: at 20 lenslets
/// n = 6 (N = 32 = 2⁵; the default n = 3 gives 26 = 2·13), the same grid as `--window 6`.
#[test]
fn reconstruct_window_auto_picks_the_fast_grid() {
    let dir = tmpdir("auto-window");
    let (out, grid, grid6) = (
        dir.join("phase.npy"),
        dir.join("grid.npy"),
        dir.join("grid6.npy"),
    );
    let run = |window: &str, g: &Path| {
        let o = reconstruct(
            &vectors("slopes_x.npy"),
            &vectors("slopes_y.npy"),
            &vectors("valid.npy"),
            &out,
            &["--window", window, "--out-grid", g.to_str().unwrap()],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run("auto", &grid);
    run("6", &grid6);
    assert_eq!(read_npy(&grid).dim(), (32, 32));
    assert_eq!(read_npy(&grid), read_npy(&grid6));
}

/// `--precision f32` (the real-time path) and `--gerchberg-iterate real` stay close to the test
/// vector: f32 to 10⁻⁶ of the phase rms, the real iterate within 5 % of the residual rms.
#[test]
fn reconstruct_runs_in_f32_and_with_the_real_iterate() {
    let dir = tmpdir("f32");
    let theirs = read_npy(&vectors("phase_gerchberg_w6_periodic_it6.npy"));
    let truth = read_npy(&vectors("phase_true.npy"));
    let pupil = read_npy(&vectors("pupil.npy"));
    let base = [
        "--iterations",
        "6",
        "--window",
        "6",
        "--periodic",
        "--no-tip-tilt",
    ];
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
        read_npy(&out)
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
        (&good_x, &good_y, &valid, &["--window", "5000"], "--window"),
        (
            &good_x,
            &good_y,
            &valid,
            &["--pixels-per-lenslet", "1000"],
            "--pixels-per-lenslet",
        ),
        (
            &good_x,
            &good_y,
            &valid,
            &["--iterations", "1000000000000"],
            "--iterations",
        ),
        (
            &good_x,
            &good_y,
            &valid,
            &["--max-iterations", "5000"],
            "--max-iterations",
        ),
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

/// Zernike-like low-order modes and von Kármán turbulence on a 40×40 pupil (d = 0.2 m, 6 px per
/// lenslet) through the geometric SH, reconstructed by the CLI with its single-frame defaults and
/// with the closed-loop preset. Each mode must come back within 3 %; the turbulence residual is
/// compared with the fitting + aliasing expectation: `0.23 (d/r0)^{5/3}` plus the least-squares
/// aliasing of this sensor's slope model (within 10 %).
#[test]
fn single_frame_defaults_recover_low_order_modes_and_turbulence() {
    use fourier_ao::atmosphere::PhaseScreen;
    use fourier_ao::wfs::{geometric_slopes, valid_from_pupil};
    use rand::SeedableRng;
    let (nl, p, d) = (40usize, 6usize, 0.2);
    let n = nl * p;
    let dir = tmpdir("single-frame");
    let pupil = fourier_ao::optics::circular_pupil(n, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5).mapv(|v| if v { 1.0 } else { 0.0 });
    let valid_path = dir.join("valid.npy");
    std::fs::write(&valid_path, npy::to_bytes(&valid)).unwrap();
    let r = n as f64 / 2.0;
    let coord = |k: usize| (k as f64 + 0.5 - r) / r; // −1 … 1 across the pupil
    let mode = |f: &dyn Fn(f64, f64) -> f64, amp: f64| {
        Array2::from_shape_fn((n, n), |(i, j)| amp * f(coord(j), coord(i)))
    };
    let modes: Vec<(&str, Array2<f64>)> = vec![
        ("tilt x", mode(&|x, _| x, 3.0)),
        ("tilt y", mode(&|_, y| y, 3.0)),
        ("defocus", mode(&|x, y| 2.0 * (x * x + y * y) - 1.0, 2.0)),
        ("astigmatism 0°", mode(&|x, y| x * x - y * y, 2.0)),
        ("astigmatism 45° (X)", mode(&|x, y| 2.0 * x * y, 2.0)),
    ];
    let run = |phase: &Array2<f64>, name: &str, extra: &[&str]| -> Array2<f64> {
        let (gx, gy) = geometric_slopes(phase, &pupil, nl);
        let (sx, sy) = (
            dir.join(format!("{name}-sx.npy")),
            dir.join(format!("{name}-sy.npy")),
        );
        std::fs::write(&sx, npy::to_bytes(&gx)).unwrap();
        std::fs::write(&sy, npy::to_bytes(&gy)).unwrap();
        let out = dir.join(format!("{name}-phase.npy"));
        let o = reconstruct(&sx, &sy, &valid_path, &out, extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        read_npy(&out)
    };
    // Projection coefficient of `rec` on `truth` over the pupil, both piston-removed.
    let coefficient = |rec: &Array2<f64>, truth: &Array2<f64>| {
        let sel = |a: &Array2<f64>| -> Vec<f64> {
            let v: Vec<f64> = a
                .iter()
                .zip(&pupil)
                .filter(|(_, m)| **m > 0.0)
                .map(|(x, _)| *x)
                .collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            v.into_iter().map(|x| x - mean).collect()
        };
        let (a, b) = (sel(rec), sel(truth));
        a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / b.iter().map(|y| y * y).sum::<f64>()
    };
    println!(
        "{:<22} {:>14} {:>14}",
        "mode", "single-frame", "closed-loop"
    );
    for (name, phase) in &modes {
        let new = coefficient(&run(phase, "new", &[]), phase);
        let old = coefficient(&run(phase, "old", &["--preset", "closed-loop"]), phase);
        println!("{name:<22} {:>13.1}% {:>13.1}%", 100.0 * new, 100.0 * old);
        assert!((new - 1.0).abs() < 0.03, "{name}: recovered {new}");
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let (r0, l0) = (0.15, 30.0);
    let (mut new_var, mut old_var, mut turb_var) = (0.0, 0.0, 0.0);
    let screens = 4;
    for k in 0..screens {
        let s = PhaseScreen::von_karman(512, d / p as f64, r0, l0, true, &mut rng);
        let phase = s.phase_rad.slice(ndarray::s![..n, ..n]).to_owned();
        let name = format!("screen{k}");
        new_var += crate::common::masked_residual_var(&run(&phase, &name, &[]), &phase, &pupil);
        old_var += crate::common::masked_residual_var(
            &run(
                &phase,
                &(name.clone() + "-old"),
                &["--preset", "closed-loop"],
            ),
            &phase,
            &pupil,
        );
        turb_var += crate::common::masked_residual_var(&phase, &(&phase * 0.0), &pupil);
    }
    let (new_var, old_var, turb_var) = (
        new_var / screens as f64,
        old_var / screens as f64,
        turb_var / screens as f64,
    );
    // Fitting (0.23 (d/r0)^{5/3}) plus the least-squares aliasing of this sensor's own slope
    // model, the `d − d/P` difference (`ls_aliasing_variance`; 0.224 rad² here): the
    // `0.073 (d/r0)^{5/3}` line (0.118) is that of a full-lenslet average gradient.
    let atm = fourier_ao::atmosphere::AtmosphereSpec {
        r0_m: r0,
        outer_scale_m: l0,
        ..Default::default()
    };
    let lambda = atm.r0_wavelength_m; // the screens are radians at r0's wavelength
    let sensor = fourier_ao::reconstruct::ShackHartmannModel {
        samples_per_lenslet: p,
    };
    let aliasing =
        fourier_ao::metrics::budget::ls_aliasing_variance(&sensor, &atm, d, nl, lambda, p);
    let expected = 0.23 * (d / r0).powf(5.0 / 3.0) + aliasing;
    println!(
        "turbulence ({screens} screens, r0 {r0} m, L0 {l0} m): residual single-frame {new_var:.3} rad², closed-loop preset {old_var:.3} rad², fitting + aliasing expectation {expected:.3} rad² (aliasing {aliasing:.3}; with the 0.073 line {:.3}; turbulence {turb_var:.1} rad²)",
        (0.23 + 0.073) * (d / r0).powf(5.0 / 3.0)
    );
    assert!(
        new_var < old_var / 10.0,
        "single-frame residual {new_var} not far below the closed-loop preset's {old_var}"
    );
    // Split term by term on these screens: fitting 0.366 rad² (analytic
    // 0.372), the band-limited part reconstructed to 0.011 rad², aliasing 0.267 rad²; against the
    // 0.073 line the residual was 19 % high, against this sensor's own aliasing it is within 10 %.
    assert!(
        (new_var / expected - 1.0).abs() < 0.10,
        "single-frame residual {new_var} vs expectation {expected} (aliasing {aliasing})"
    );
}

#[test]
fn hudgin_without_the_periodic_condition_warns_and_auto_reports_its_count() {
    let dir = tmpdir("warn");
    let out = dir.join("phase.npy");
    let o = reconstruct(
        &vectors("slopes_x.npy"),
        &vectors("slopes_y.npy"),
        &vectors("valid.npy"),
        &out,
        &["--extension", "hudgin", "--no-periodic"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning") && err.contains("--periodic"),
        "no warning naming --periodic: {err}"
    );
    let o = reconstruct(
        &vectors("slopes_x.npy"),
        &vectors("slopes_y.npy"),
        &vectors("valid.npy"),
        &out,
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let count: usize = err
        .split("converged after ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no iteration count reported: {err}"));
    assert!((2..100).contains(&count), "{count} iterations: {err}");
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn reconstruct_neither_lists_nor_takes_the_experiment_options() {
    let help = bin().args(["reconstruct", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(help.contains("--out <PHASE.npy>"), "{help}");
    for option in ["--quick", "--jobs", "--no-rerun", "--record-cached"] {
        assert!(!help.contains(option), "{option} in reconstruct --help");
    }
    let dir = tmpdir("harness-options");
    let out = dir.join("phase.npy");
    for extra in [&["--quick"][..], &["--jobs", "2"], &["--no-rerun"]] {
        let o = reconstruct(
            &vectors("slopes_x.npy"),
            &vectors("slopes_y.npy"),
            &vectors("valid.npy"),
            &out,
            extra,
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.contains(extra[0]) && err.contains("experiment commands"),
            "{err}"
        );
        assert!(!out.exists(), "nothing written");
    }
    let run = bin().args(["run", "--help"]).output().unwrap();
    assert!(String::from_utf8_lossy(&run.stdout).contains("--quick"));
}
