//! What a run leaves behind and says: `--quick` only reduces and says what, labels of inline
//! tables stay short, a cached job's missing recording is said and can be made, and Fig. 2's
//! timings are read back from the `bench.csv` they were written to.

use fourier_ao::bench::time_us;
use fourier_ao::experiment::Plan;
use fourier_ao::results::BenchRow;
use fourier_ao::tables::{frame_of, read_bench_csv, write_frame};

const TINY: &str = r#"
name = "tiny"
seeds = 1

[telescope]
diameter_m = 2.4

[wfs]
n_lenslets = 8
kind = "geometric"

[loop]
mode = "closed"
warmup_frames = 10
exposure_frames = 30

[[case]]
label = "g2"
set = { "reconstructor.extension" = { method = "gerchberg", iterations = 2 }, "reconstructor.window" = 3 }
"#;

#[test]
fn quick_only_reduces_and_says_what_it_changed() {
    // One seed stays one and 30 exposure frames stay 30 (the default [quick] has 2 seeds and 40
    // frames): --quick only reduces.
    let plan = Plan::from_toml(TINY, "tiny.toml", true, None).unwrap();
    assert_eq!(plan.seeds, vec![0]);
    assert_eq!(plan.points[0].config.loop_.exposure_frames, 30);
    assert_eq!(plan.points[0].config.loop_.warmup_frames, 10);
    assert!(plan.quick_changes.is_empty(), "{:?}", plan.quick_changes);
    let longer = TINY
        .replace("seeds = 1", "seeds = 5")
        .replace("warmup_frames = 10", "warmup_frames = 100");
    let plan = Plan::from_toml(&longer, "tiny.toml", true, None).unwrap();
    assert_eq!(plan.seeds, vec![0, 1]);
    assert_eq!(
        plan.quick_changes,
        ["loop.warmup_frames 100 → 20", "seeds 5 → 2"],
        "sorted, each said once"
    );
    let full = Plan::from_toml(&longer, "tiny.toml", false, None).unwrap();
    assert!(full.quick_changes.is_empty() && full.seeds.len() == 5);
}

#[test]
fn an_inline_table_override_gets_a_short_label() {
    let plan = Plan::from_toml(TINY, "tiny.toml", false, None).unwrap();
    let label = plan.points[0].label();
    assert_eq!(label, "g2 extension=gerchberg(iterations=2) window=3");
    assert_eq!(
        plan.points[0].slug(),
        "g2_extension_gerchberg_iterations_2_window_3"
    );
}

#[test]
fn a_cached_jobs_missing_recording_is_said_and_made_on_request() {
    let out = crate::common::fresh_tmpdir("outputs", "record-cached");
    let file = out.join("tiny.toml");
    std::fs::write(&file, TINY).unwrap();
    let run = |extra: &[&str]| {
        let (code, err) = crate::common::run_experiment_file(&out, &file, extra);
        assert_eq!(code, Some(0), "{err}");
        err
    };
    let recordings = out.join("recordings").join("tiny");
    // The job recordings (`000-<label>-seed00.rrd`), not the experiment's `summary.rrd`.
    let count = || {
        std::fs::read_dir(&recordings).map_or(0, |d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().ends_with("-seed00.rrd"))
                .count()
        })
    };
    run(&["--no-rerun"]);
    assert_eq!(count(), 0);
    let err = run(&[]);
    assert!(
        err.contains("1 jobs came from the cache without their recording")
            && err.contains("--record-cached"),
        "{err}"
    );
    assert_eq!(count(), 0, "the cached job is not computed again unasked");
    let err = run(&["--record-cached"]);
    assert!(!err.contains("without their recording"), "{err}");
    assert_eq!(count(), 1, "its recording written");
}

#[test]
fn bench_rows_read_back_as_written() {
    let rows: Vec<BenchRow> = [
        ("fourier-gerchberg", "real", 2, 17.25),
        ("mvm", "", 0, f64::NAN),
    ]
    .iter()
    .map(
        |&(reconstructor, iterate, iterations, transform_us)| BenchRow {
            n_lenslets: 40,
            reconstructor: reconstructor.into(),
            iterations,
            precision: "f32".into(),
            us_per_frame: time_us(3, || {}) + 21.5,
            transform_us,
            iterate: iterate.into(),
            window: 4,
            n_modes: 2304,
            n_slopes: 2528,
            exact_matrix: true,
        },
    )
    .collect();
    let out = crate::common::fresh_tmpdir("outputs", "bench");
    write_frame(&mut frame_of(&rows).unwrap(), &out.join("bench")).unwrap();
    let back = read_bench_csv(&std::fs::read_to_string(out.join("bench.csv")).unwrap()).unwrap();
    assert_eq!(back.len(), 2);
    for (a, b) in rows.iter().zip(&back) {
        assert_eq!(
            (
                a.n_lenslets,
                &a.reconstructor,
                a.iterations,
                &a.precision,
                &a.iterate
            ),
            (
                b.n_lenslets,
                &b.reconstructor,
                b.iterations,
                &b.precision,
                &b.iterate
            )
        );
        assert_eq!(a.us_per_frame.to_bits(), b.us_per_frame.to_bits());
        assert!(
            a.transform_us.to_bits() == b.transform_us.to_bits()
                || a.transform_us.is_nan() && b.transform_us.is_nan()
        );
        assert_eq!(
            (a.window, a.n_modes, a.n_slopes, a.exact_matrix),
            (b.window, b.n_modes, b.n_slopes, b.exact_matrix)
        );
    }
    assert!(read_bench_csv("n_lenslets,reconstructor\nforty,x\n").is_err());
}
