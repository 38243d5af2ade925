//! A user's own experiment that fails: the newcomer's first experiment (a 20 × 20 diffractive SH
//! on the VLT pupil whose default detector sees 3 λ/d against 2.7 λ/d of seeing) is warned about
//! before it runs and flagged after, point and seed named; with a detector of 1 λ/d pixels the
//! same loop converges and nothing is flagged.

use fourier_ao::experiment::spec::CorrectorSpec;
use fourier_ao::experiment::{Plan, RunOptions, run_plan};
use fourier_ao::figures::Outcome;
use fourier_ao::health::{Health, advice, health, verdicts};
use fourier_ao::report::unconverged_line;
use fourier_ao::results::{ExperimentResult, summarise};

const NEWCOMER: &str = include_str!("../data/health/newcomer.toml");

fn plan(text: &str) -> Plan {
    Plan::from_toml(text, "newcomer.toml", false, None).unwrap()
}

#[test]
fn the_newcomers_experiment_is_warned_about_and_flagged() {
    let p = plan(NEWCOMER);
    let before = advice(&p);
    assert_eq!(before.len(), 1, "{before:?}");
    assert!(before[0].contains("field of view") && before[0].contains("every point"));
    let out = crate::common::fresh_tmpdir("health", "default");
    let records = run_plan(&p, &RunOptions::new(&out, false, Some(2))).unwrap();
    let flagged = verdicts(&p, &records);
    // On this marginal detector the draw decides: seed 0's loops run away (K Strehl 0.004 and
    // 0.18, tens of µm of residual), seed 1's close. Every run that did not converge is
    // flagged, point and seed named, and no converged run is.
    let unhealthy: Vec<_> = records
        .iter()
        .filter(|r| health(r) != Health::Converged)
        .collect();
    assert_eq!(flagged.len(), unhealthy.len(), "{flagged:?}");
    for case in ["hudgin", "gerchberg 2"] {
        let r = records
            .iter()
            .find(|r| r.case == case && r.seed == 0)
            .unwrap();
        assert!(matches!(health(r), Health::Diverged { .. }), "{case}");
        // The same residual with no corrector in the loop (the budget's fitting run, whose
        // residual is the turbulence) has nothing to converge.
        let mut uncorrected = r.clone();
        uncorrected.config.corrector = CorrectorSpec::None;
        assert_eq!(health(&uncorrected), Health::Converged, "{case}");
    }
    for (r, v) in unhealthy.iter().zip(&flagged) {
        assert!(
            v.contains(&format!("seed {}", r.seed)) && v.contains(&r.label),
            "{v}"
        );
        assert!(v.contains("field of view"), "{v}");
    }

    // The study's section says which points' means include such runs, and how many.
    let result = Outcome::Experiment(ExperimentResult {
        summary: summarise(&records),
        plan: p.clone(),
        records: records.clone(),
    });
    let line = unconverged_line(&result);
    for s in summarise(&records).iter().filter(|s| s.unconverged > 0) {
        let named = format!("`{}` {} of 2", s.label, s.unconverged);
        assert!(line.contains(&named), "{named}: {line}");
    }
    assert!(line.contains("newcomer.csv"), "{line}");

    let fixed = NEWCOMER.replace(
        "n_lenslets = 20\n",
        "n_lenslets = 20\npixel_scale_lambda_over_d = 1.0\n",
    );
    let p = plan(&fixed);
    assert!(advice(&p).is_empty(), "{:?}", advice(&p));
    let out = crate::common::fresh_tmpdir("health", "fixed");
    let records = run_plan(&p, &RunOptions::new(&out, false, Some(2))).unwrap();
    assert!(verdicts(&p, &records).is_empty());
    let result = Outcome::Experiment(ExperimentResult {
        summary: summarise(&records),
        plan: p.clone(),
        records: records.clone(),
    });
    assert_eq!(unconverged_line(&result), "");
    for r in records.iter().filter(|r| r.case == "gerchberg 2") {
        assert!(
            r.output.long_strehl > 0.7,
            "seed {}: {}",
            r.seed,
            r.output.long_strehl
        );
    }
}

#[test]
fn run_prints_the_warnings() {
    let out = crate::common::fresh_tmpdir("health", "cli");
    let text = NEWCOMER.replace("seeds = 2", "seeds = 1");
    let (code, err) = crate::common::run_experiment_text(&out, "newcomer.toml", &text);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning: newcomer: every point: the Shack–Hartmann field of view"),
        "{err}"
    );
    assert!(
        err.contains("'hudgin") && err.contains("seed 0: the closed loop diverged"),
        "{err}"
    );
    assert!(err.contains("2 of 2 runs did not converge"), "{err}");
    // The figure beside the tables: a PNG whose path is printed, and its SVG.
    let png = out.join("figures").join("newcomer.png");
    assert!(err.contains(&format!("figure: {}", png.display())), "{err}");
    let bytes = std::fs::read(&png).expect("the run's figure");
    assert!(
        bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000,
        "{}",
        bytes.len()
    );
    let svg = std::fs::read_to_string(png.with_extension("svg")).unwrap();
    assert!(
        svg.contains("not converged"),
        "the unconverged points are marked"
    );
}

#[test]
fn a_gain_beyond_the_delays_limit_is_advised_against() {
    let text = NEWCOMER.replace("gain = 0.3", "gain = 1.2").replace(
        "n_lenslets = 20\n",
        "n_lenslets = 20\npixel_scale_lambda_over_d = 1.0\n",
    );
    let a = advice(&plan(&text));
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        a[0].contains("loop.gain 1.2") && a[0].contains("stability limit"),
        "{a:?}"
    );
}
