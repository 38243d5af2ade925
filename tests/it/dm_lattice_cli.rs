//! Non-Cartesian mirrors from the command line (issue 40): an actuator file runs like the layout
//! it holds, and bad lattices (NaN, duplicates, no actuator near the pupil, a bad pitch, coupling,
//! layout name or an option without its layout) are one-line errors with exit code 2.

use crate::common::first_strehl;
use fourier_ao::correct::dm::layout::triangular_lattice;
use ndarray::Array2;

#[test]
fn an_actuator_file_runs_like_its_layout_and_bad_lattices_exit_2() {
    let dir = crate::common::fresh_tmpdir("dm_lattice", "file");
    // The triangular layout of a 12-lenslet, 8 m loop written out as a file (d = 2/3 m).
    let pitch = 8.0 / 12.0 * (2.0 / 3f64.sqrt()).sqrt();
    let pts = triangular_lattice(pitch, 0.0, 4.0 * 1.5);
    let write = |name: &str, p: &[(f64, f64)]| {
        let a = Array2::from_shape_fn((p.len(), 2), |(i, j)| if j == 0 { p[i].0 } else { p[i].1 });
        std::fs::write(dir.join(name), fourier_ao::io::npy::to_bytes(&a)).unwrap();
    };
    write("tri.npy", &pts);
    let mut nan = pts.clone();
    nan[3].0 = f64::NAN;
    write("nan.npy", &nan);
    let mut dup = pts.clone();
    dup.push(pts[5]);
    write("dup.npy", &dup);
    write("far.npy", &[(40.0, 40.0), (41.0, 40.0)]);
    let run = |name: &str, corrector: &str| {
        let file = dir.join(name);
        let coupling = if corrector.contains("coupling") {
            ""
        } else {
            "coupling = 0.3\n"
        };
        let body = format!(
            "name = \"lattice\"\nseeds = 1\n[wfs]\nn_lenslets = 12\n[reconstructor]\nwindow = 2\n[loop]\nmode = \"closed\"\nwarmup_frames = 5\nexposure_frames = 5\n[outputs]\nrerun = false\n[corrector]\nkind = \"dm\"\n{coupling}{corrector}\n"
        );
        std::fs::write(&file, body).unwrap();
        let out = dir.join(format!("out-{name}"));
        let (code, err) = crate::common::run_experiment_file(&out, &file, &["--no-rerun"]);
        (code, err, out)
    };
    let (code, err, a) = run("layout.toml", "layout = \"triangular\"");
    assert_eq!(code, Some(0), "{err}");
    let (code, err, b) = run(
        "file.toml",
        &format!("layout = {{ file = \"tri.npy\" }}\npitch_m = {pitch}"),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        first_strehl(&a, "lattice"),
        first_strehl(&b, "lattice"),
        "a file of the lattice runs like the lattice"
    );
    for (name, corrector, field, needle) in [
        (
            "nan.toml",
            "layout = { file = \"nan.npy\" }",
            "corrector.layout.file",
            "not finite",
        ),
        (
            "dup.toml",
            "layout = { file = \"dup.npy\" }",
            "corrector.layout.file",
            "same place",
        ),
        (
            "far.toml",
            "layout = { file = \"far.npy\" }",
            "corrector.layout",
            "no actuator",
        ),
        (
            "pitch.toml",
            "layout = \"triangular\"\npitch_m = 0.0",
            "corrector.pitch_m",
            "> 0",
        ),
        (
            "coupling.toml",
            "layout = \"m4-like\"\ncoupling = 1.0",
            "coupling",
            "(0, 1)",
        ),
        (
            "name.toml",
            "layout = \"hexagonal\"",
            "layout",
            "unknown layout",
        ),
        (
            "fried.toml",
            "rotation_deg = 15.0",
            "corrector.rotation_deg",
            "lattice layout",
        ),
        (
            "slave.toml",
            "layout = \"triangular\"\nslave_seams = true",
            "corrector.slave_seams",
            "m4-like",
        ),
    ] {
        let (code, err, _) = run(name, corrector);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(field) && err.contains(needle), "{name}: {err}");
    }
}
