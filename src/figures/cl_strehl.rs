//! Paper Fig. 7: closed-loop K-band Strehl vs Gerchberg iteration (200-frame exposure), windows 3
//! and 6, with and without the periodic condition; Hudgin extension, no extension and larger
//! zero-padding windows as references.

use super::common::{budget_note, strehl_vs_iteration, unconverged_note};
use super::{Claim, Figure, Judge, Outcome, PaperNumber, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat, exposure_rms_nm};

const FILE: (&str, &str) = experiment_file!("fig-cl-strehl");

pub const NUMBERS: &[PaperNumber] = &[
    PaperNumber {
        quantity: "cl_none",
        paper: 0.816,
        tolerance: 0.01,
        case: "none",
        window: Some(0),
        periodic: None,
        iterations: None,
    },
    PaperNumber {
        quantity: "cl_none_periodic",
        paper: 0.816,
        tolerance: 0.01,
        case: "none + periodic",
        window: Some(0),
        periodic: None,
        iterations: None,
    },
    PaperNumber {
        quantity: "cl_hudgin",
        paper: 0.954,
        tolerance: 0.01,
        case: "hudgin",
        window: Some(3),
        periodic: None,
        iterations: None,
    },
    PaperNumber {
        quantity: "cl_gerchberg",
        paper: 0.969,
        tolerance: 0.01,
        case: "gerchberg",
        window: Some(3),
        periodic: Some(false),
        iterations: Some(2),
    },
    PaperNumber {
        quantity: "cl_zeropad_large",
        paper: 0.965,
        tolerance: 0.01,
        case: "zero padding",
        window: Some(16),
        periodic: None,
        iterations: None,
    },
];

pub const FIGURE: Figure = Figure {
    id: "fig-cl-strehl",
    title: "Fig. 7 — closed-loop Strehl vs iteration",
    what: "closed-loop K Strehl vs iteration",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        "gerchberg",
        "hudgin",
        "none",
        "none + periodic",
        "zero padding",
    ],
    images: &["fig-cl-strehl.png"],
    numbers: NUMBERS,
    draw: |o, dir| {
        strehl_vs_iteration(
            expect_experiment(o, "fig-cl-strehl")?,
            &dir.join("fig-cl-strehl"),
            "Closed loop: K-band Strehl vs Gerchberg iteration",
        )
    },
    claims,
    notes: |o| o.experiment().map(budget_note).unwrap_or_default(),
};

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let number = |q: &str| PaperNumber::find(NUMBERS, q).expect("listed");
    let ours = |q: &str| number(q).ours(r);
    let within = |q: &str, s: &Stat| number(q).within(s);
    let paper = |q: &str| 100.0 * number(q).paper;
    let gp = r
        .pick("gerchberg", Some(3), Some(true), Some(2))
        .map(|s| s.long_strehl);
    if let (Some(n), Some(h), Some(g), Some(gp)) =
        (ours("cl_none"), ours("cl_hudgin"), ours("cl_gerchberg"), gp)
    {
        let np = ours("cl_none_periodic");
        let point = |q: &str| number(q).point(r);
        let runs = |q: &str| point(q).map_or(String::new(), |s| runs_note(r, s));
        let unconverged = point("cl_none_periodic").map_or(0, |s| s.unconverged);
        out.push((
            format!("Closed loop without extension: {:.1} %.", paper("cl_none")),
            format!(
                "window 0, no periodic condition: {} ({}); window 0 with the periodic condition (OOMAO's default `periodicCond = 1`): {} ({})",
                pct(&n),
                runs("cl_none"),
                np.map_or("—".into(), |p| pct(&p)),
                runs("cl_none_periodic")
            ),
            format!(
                "{} without, {} with the periodic condition{}",
                judge.verdict(within("cl_none", &n)),
                np.map_or("—".into(), |p| judge.verdict(within("cl_none_periodic", &p))),
                match unconverged {
                    0 => String::new(),
                    k => format!(" (in the mean over its runs, {k} of which did not converge)"),
                }
            ),
        ));
        out.push((
            format!(
                "Closed loop: Hudgin {:.1} %, Gerchberg {:.1} % after 1–2 iterations (n = 3 here).",
                paper("cl_hudgin"),
                paper("cl_gerchberg")
            ),
            format!("Hudgin {}; Gerchberg 2 it {}", pct(&h), pct(&g)),
            format!(
                "{} (Gerchberg ≥ Hudgin: {})",
                judge.verdict(within("cl_hudgin", &h) && within("cl_gerchberg", &g)),
                g.mean >= h.mean
            ),
        ));
        out.push((
            "In closed loop the periodic condition is not needed and slightly hurts.".into(),
            format!(
                "Gerchberg 2 it, n = 3: no periodic {:.4}, periodic {:.4}",
                g.mean, gp.mean
            ),
            judge.verdict(g.mean >= gp.mean),
        ));
    }
    let zs: Vec<String> = r
        .select("zero padding", None, None)
        .iter()
        .map(|s| format!("n = {}: {}", s.window(), pct(&s.long_strehl)))
        .collect();
    if let Some(z) = ours("cl_zeropad_large") {
        out.push((
            format!(
                "Larger zero-padding windows tend to ~{:.1} %.",
                paper("cl_zeropad_large")
            ),
            zs.join("; "),
            judge.verdict(within("cl_zeropad_large", &z)),
        ));
    }
    out
}

/// How a point's runs ended, from their records: how many converged ([`crate::health::health`])
/// and the range of their exposure residual and K Strehl over the seeds.
fn runs_note(r: &ExperimentResult, s: &PointSummary) -> String {
    let jobs: Vec<_> = r.records.iter().filter(|j| j.point == s.point).collect();
    let range = |v: Vec<f64>| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            })
    };
    let (rms_lo, rms_hi) = range(jobs.iter().map(|j| exposure_rms_nm(j)).collect());
    let (k_lo, k_hi) = range(jobs.iter().map(|j| 100.0 * j.output.long_strehl).collect());
    let health = unconverged_note(s).unwrap_or_else(|| "every run converged".into());
    format!(
        "{health}; residual {rms_lo:.0}–{rms_hi:.0} nm rms, K Strehl {k_lo:.1}–{k_hi:.1} % over the seeds"
    )
}
