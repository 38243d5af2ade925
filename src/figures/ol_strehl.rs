//! Paper Fig. 4: open-loop K-band Strehl vs Gerchberg iteration, windows 3 and 6, with and without
//! the periodic condition; Hudgin extension and no extension as references.

use super::common::{budget_note, strehl_vs_iteration};
use super::{Claim, Figure, Judge, Outcome, PaperNumber, Source, expect_experiment, pct};
use crate::experiment_file;

const FILE: (&str, &str) = experiment_file!("fig-ol-strehl");

/// Iterations the paper gives for its open-loop peak ("at 2 iterations with the periodic condition").
const PEAK_ITERATIONS: usize = 2;

const NUMBERS: &[PaperNumber] = &[
    PaperNumber {
        quantity: "ol_none",
        paper: 0.253,
        tolerance: 0.01,
        case: "none",
        window: Some(0),
        periodic: None,
        iterations: None,
    },
    PaperNumber {
        quantity: "ol_none_periodic",
        paper: 0.253,
        tolerance: 0.01,
        case: "none + periodic",
        window: Some(0),
        periodic: None,
        iterations: None,
    },
    PaperNumber {
        quantity: "ol_zeropad_n3",
        paper: 0.30,
        tolerance: 0.03,
        case: "gerchberg",
        window: Some(3),
        periodic: Some(false),
        iterations: Some(0),
    },
    PaperNumber {
        quantity: "ol_zeropad_n6",
        paper: 0.35,
        tolerance: 0.03,
        case: "gerchberg",
        window: Some(6),
        periodic: Some(false),
        iterations: Some(0),
    },
];

pub const FIGURE: Figure = Figure {
    id: "fig-ol-strehl",
    title: "Fig. 4 — open-loop Strehl vs iteration",
    what: "open-loop K Strehl vs Gerchberg iteration",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["gerchberg", "hudgin", "none", "none + periodic"],
    images: &["fig-ol-strehl.png"],
    numbers: NUMBERS,
    draw: |o, dir| {
        strehl_vs_iteration(
            expect_experiment(o, "fig-ol-strehl")?,
            &dir.join("fig-ol-strehl"),
            "Open loop: K-band Strehl vs Gerchberg iteration",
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
    let ours = |q: &str| PaperNumber::find(NUMBERS, q).and_then(|n| n.ours(r));
    let paper = |q: &str| PaperNumber::value(NUMBERS, q);
    let within = |q: &str, s: &crate::results::Stat| {
        PaperNumber::find(NUMBERS, q).is_some_and(|n| n.within(s))
    };
    if let (Some(n), Some(a), Some(b)) = (
        ours("ol_none"),
        ours("ol_zeropad_n3"),
        ours("ol_zeropad_n6"),
    ) {
        let np = ours("ol_none_periodic");
        out.push((
            format!(
                "Open loop without extension is poor: {:.1} %.",
                100.0 * paper("ol_none")
            ),
            format!(
                "window 0, no periodic condition: {}; window 0 with the periodic condition: {}",
                pct(&n),
                np.map_or("—".into(), |p| pct(&p))
            ),
            format!(
                "{} without, {} with the periodic condition",
                judge.verdict(within("ol_none", &n)),
                np.map_or("—".into(), |p| judge
                    .verdict(within("ol_none_periodic", &p)))
            ),
        ));
        out.push((
            format!(
                "Zero padding alone helps: ~{:.0} % (n = 3), ~{:.0} % (n = 6).",
                100.0 * paper("ol_zeropad_n3"),
                100.0 * paper("ol_zeropad_n6")
            ),
            format!("n = 3: {}; n = 6: {}", pct(&a), pct(&b)),
            format!(
                "{} (helps: {})",
                judge.verdict(within("ol_zeropad_n3", &a) && within("ol_zeropad_n6", &b)),
                a.mean > n.mean && b.mean > n.mean
            ),
        ));
    }
    let mut beats = Vec::new();
    let mut fast = Vec::new();
    let mut peaks = Vec::new();
    for w in [3, 6] {
        let Some(h) = r.pick("hudgin", Some(w), None, None) else {
            continue;
        };
        for per in [true, false] {
            let g = r.select("gerchberg", Some(w), Some(per));
            if let Some(last) = g.last() {
                beats.push(format!(
                    "n={w} {}: {:.3} vs Hudgin {:.3}",
                    if per { "periodic" } else { "no periodic" },
                    last.long_strehl.mean,
                    h.long_strehl.mean
                ));
                fast.push((
                    per,
                    g.iter()
                        .filter(|s| s.iterations() <= PEAK_ITERATIONS)
                        .map(|s| s.long_strehl.mean)
                        .fold(0.0, f64::max),
                ));
                if per {
                    let best = g
                        .iter()
                        .max_by(|a, b| a.long_strehl.mean.total_cmp(&b.long_strehl.mean))
                        .expect("non-empty");
                    let two = g.iter().find(|s| s.iterations() == PEAK_ITERATIONS);
                    let near = two.is_some_and(|t| t.long_strehl.hi() >= best.long_strehl.lo());
                    peaks.push(format!(
                        "n={w}: peak at {} iterations ({:.4}), {PEAK_ITERATIONS} iterations {:.4}{}",
                        best.iterations(),
                        best.long_strehl.mean,
                        two.map_or(f64::NAN, |t| t.long_strehl.mean),
                        if near {
                            " (within the CIs)"
                        } else {
                            " (below the peak's CI)"
                        }
                    ));
                }
            }
        }
    }
    let all_beat = r.select("gerchberg", None, None).is_empty()
        || [3, 6].iter().all(|&w| {
            let h = r
                .pick("hudgin", Some(w), None, None)
                .map_or(1.0, |h| h.long_strehl.mean);
            [true, false].iter().all(|&p| {
                r.select("gerchberg", Some(w), Some(p))
                    .last()
                    .is_some_and(|s| s.long_strehl.mean > h)
            })
        });
    out.push((
        "With enough iterations every Gerchberg variant beats the Hudgin extension.".into(),
        format!("at the largest iteration count: {}", beats.join("; ")),
        judge.verdict(all_beat),
    ));
    let fp: f64 = fast.iter().filter(|x| x.0).map(|x| x.1).fold(0.0, f64::max);
    let fnp: f64 = fast
        .iter()
        .filter(|x| !x.0)
        .map(|x| x.1)
        .fold(0.0, f64::max);
    let peak_near = peaks.iter().all(|p| p.contains("within"));
    out.push((
        format!(
            "The periodic condition is needed for a good open-loop Strehl within 1–{PEAK_ITERATIONS} iterations, and peaks near {PEAK_ITERATIONS} iterations."
        ),
        format!(
            "best Strehl within ≤ {PEAK_ITERATIONS} iterations: periodic {fp:.3}, no periodic {fnp:.3}; {}",
            peaks.join("; ")
        ),
        format!(
            "{} (needed); peak near {PEAK_ITERATIONS} iterations: {}",
            judge.verdict(fp > fnp + 0.05),
            if judge.quick {
                judge.verdict(peak_near)
            } else if peak_near {
                "**reproduced**".into()
            } else {
                "**differs** (later peak)".to_string()
            }
        ),
    ));
    out
}
