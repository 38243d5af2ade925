//! Paper Fig. 9: short-exposure K Strehl vs closed-loop step over 2000 steps — Hudgin extension,
//! edge correction and Gerchberg 2 iterations with global and local waffle filtered, and
//! Gerchberg 2 iterations without waffle filters.

use super::common::seeds_note;
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Source, expect_experiment, no_notes};
use crate::experiment::JobRecord;
use crate::experiment_file;
use crate::results::{ExperimentResult, Stat};
use std::collections::BTreeMap;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("fig-cl-stability");

/// Steps before the stability comparison starts (the loop has converged by then).
const SETTLE_STEPS: usize = 100;

pub const FIGURE: Figure = Figure {
    id: "fig-cl-stability",
    title: "Fig. 9 — closed-loop stability",
    what: "short-exposure Strehl vs closed-loop step (2000 steps)",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        "hudgin",
        "edge",
        "gerchberg 2",
        "gerchberg 2, no waffle filter",
    ],
    images: &["fig-cl-stability.png"],
    numbers: &[],
    draw: |o, dir| {
        draw_stability(
            expect_experiment(o, "fig-cl-stability")?,
            &dir.join("fig-cl-stability"),
            "Closed loop: stability over time (global and local waffle filtered)",
        )
    },
    claims: |o, judge| {
        o.experiment()
            .map(|r| {
                vec![stability_claim(
                    r,
                    judge,
                    "Hudgin and edge correction drift towards instability over long runs; Gerchberg stays stable.",
                )]
            })
            .unwrap_or_default()
    },
    notes: no_notes,
};

fn tail_mean(recs: &[&JobRecord], tail: usize) -> f64 {
    let v: Vec<f64> = recs
        .iter()
        .map(|x| {
            let s = &x.output.strehl;
            let t = &s[s.len().saturating_sub(tail)..];
            t.iter().sum::<f64>() / t.len() as f64
        })
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Short-exposure Strehl against the loop step, one curve per point (20-step bins, 95 % CI over
/// seeds), into `stem`.
pub fn draw_stability(r: &ExperimentResult, stem: &Path, title: &str) -> anyhow::Result<()> {
    let mut p = Panel {
        title: seeds_note(r),
        x_label: "closed-loop step".into(),
        y_label: "short-exposure K-band Strehl".into(),
        ..Panel::default()
    };
    for (i, s) in r.summary.iter().enumerate() {
        let recs = r.records_of(s.point);
        let n = recs[0].output.strehl.len();
        // 20-step bins keep the plot readable; the band is the 95 % CI over seeds of the bin mean.
        let bin = 20;
        let mut c = Curve::new(
            format!("{} (last 500 steps: {:.3})", s.case, tail_mean(&recs, 500)),
            PALETTE[i % 6],
        );
        for b in 0..n / bin {
            let v: Vec<f64> = recs
                .iter()
                .map(|x| x.output.strehl[b * bin..(b + 1) * bin].iter().sum::<f64>() / bin as f64)
                .collect();
            let st = Stat::of(&v);
            let x = (b * bin + bin / 2) as f64;
            c.points.push((x, st.mean));
            c.band.push((x, st.lo(), st.hi()));
        }
        c.markers = false;
        p.curves.push(c);
    }
    line_figure(stem, title, &[p], (1200, 650))
}

/// The claim `text` that the Gerchberg points stay stable and the others drift: mean Strehl over
/// the first and the last quarter of the run (after [`SETTLE_STEPS`]), a drift being a fall
/// beyond the two CIs.
pub fn stability_claim(r: &ExperimentResult, judge: &Judge, text: &str) -> Claim {
    let mut txt = Vec::new();
    let mut drift = BTreeMap::new();
    for s in &r.summary {
        let recs = r.records_of(s.point);
        let mean = |a: usize, b: usize| {
            Stat::of(
                &recs
                    .iter()
                    .map(|x| {
                        x.output.strehl[a.min(x.output.strehl.len())..b.min(x.output.strehl.len())]
                            .iter()
                            .sum::<f64>()
                            / (b - a) as f64
                    })
                    .collect::<Vec<_>>(),
            )
        };
        let n = recs[0].output.strehl.len();
        let early = mean(SETTLE_STEPS, SETTLE_STEPS + n / 4);
        let late = mean(n - n / 4, n);
        txt.push(format!("{}: {:.4} → {:.4}", s.case, early.mean, late.mean));
        drift.insert(
            s.case.clone(),
            early.mean - late.mean > early.ci95 + late.ci95,
        );
    }
    let g_stable = drift
        .iter()
        .filter(|(k, _)| k.starts_with("gerchberg"))
        .all(|(_, d)| !d);
    let others_drift = drift
        .iter()
        .filter(|(k, _)| !k.starts_with("gerchberg"))
        .all(|(_, d)| *d);
    (
        text.into(),
        format!(
            "mean Strehl, first vs last quarter (after {SETTLE_STEPS} steps): {}",
            txt.join("; ")
        ),
        format!(
            "Gerchberg stable: {}; Hudgin/edge drift: {} → {}",
            g_stable,
            others_drift,
            judge.verdict(g_stable && others_drift)
        ),
    )
}
