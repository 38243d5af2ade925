//! Beyond the paper (issue 11, E1): the extension methods on real 8 m pupils — the clear circle,
//! the VLT's central obstruction alone (annulus) and the VLT Unit Telescope with its spiders
//! (`experiments/ext-pupils.toml`), open and closed loop. Paper §5 expects Gerchberg to carry over
//! to obstructions: it fills every cell outside the valid set, interior holes included, while
//! Hudgin's extension and the edge correction act only at the ends of each row and column.

use super::common::{flat_curve, seeds_note, signed_points, stat_curve, strehl_by_seed};
use super::plot::{PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment::build::pupil_and_lenslets;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pupils");

/// The pupils, in the order of the panels (case labels are `"<pupil> | <loop> | <method>"`).
pub const PUPILS: [&str; 3] = ["circle", "annulus", "VLT UT3"];

const CASES: [&str; 24] = [
    "circle | open | gerchberg",
    "circle | open | hudgin",
    "circle | open | edge",
    "circle | open | zero padding",
    "circle | closed | gerchberg",
    "circle | closed | hudgin",
    "circle | closed | edge",
    "circle | closed | zero padding",
    "annulus | open | gerchberg",
    "annulus | open | hudgin",
    "annulus | open | edge",
    "annulus | open | zero padding",
    "annulus | closed | gerchberg",
    "annulus | closed | hudgin",
    "annulus | closed | edge",
    "annulus | closed | zero padding",
    "VLT UT3 | open | gerchberg",
    "VLT UT3 | open | hudgin",
    "VLT UT3 | open | edge",
    "VLT UT3 | open | zero padding",
    "VLT UT3 | closed | gerchberg",
    "VLT UT3 | closed | hudgin",
    "VLT UT3 | closed | edge",
    "VLT UT3 | closed | zero padding",
];

/// Gerchberg iterations of the compared Gerchberg point (the paper's choice in closed loop).
const GERCHBERG_ITERATIONS: usize = 2;

pub const FIGURE: Figure = Figure {
    id: "ext-pupils",
    title: "ext-pupils — real 8 m pupils: circle, annulus, VLT UT3",
    what: "K Strehl vs Gerchberg iterations on the circle, annulus and VLT UT3 pupils, open and closed loop",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-pupils-closed.png", "ext-pupils-open.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "ext-pupils")?;
        draw(r, "closed", &dir.join("ext-pupils-closed"))?;
        draw(r, "open", &dir.join("ext-pupils-open"))
    },
    claims,
    notes,
};

fn case(pupil: &str, mode: &str, method: &str) -> String {
    format!("{pupil} | {mode} | {method}")
}

/// The single point of a method without iterations (window 3 for Hudgin and edge).
fn reference<'a>(
    r: &'a ExperimentResult,
    pupil: &str,
    mode: &str,
    method: &str,
) -> Option<&'a PointSummary> {
    let window = (method != "zero padding").then_some(3);
    r.pick(&case(pupil, mode, method), window, None, None)
}

/// The Gerchberg point at window 3 with the periodic condition and `iterations`.
fn gerchberg<'a>(
    r: &'a ExperimentResult,
    pupil: &str,
    mode: &str,
    iterations: usize,
) -> Option<&'a PointSummary> {
    r.pick(
        &case(pupil, mode, "gerchberg"),
        Some(3),
        Some(true),
        Some(iterations),
    )
}

fn draw(r: &ExperimentResult, mode: &str, stem: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for pupil in PUPILS {
        let g = case(pupil, mode, "gerchberg");
        let mut p = Panel {
            title: format!("{pupil}, {mode} loop ({})", seeds_note(r)),
            x_label: "Gerchberg iterations".into(),
            y_label: "K-band Strehl (long exposure)".into(),
            ..Panel::default()
        };
        let series: &[(usize, bool, &str)] = if mode == "open" {
            &[
                (3, true, "Gerchberg + periodic, n = 3"),
                (6, true, "Gerchberg + periodic, n = 6"),
                (3, false, "Gerchberg, no periodic, n = 3"),
                (6, false, "Gerchberg, no periodic, n = 6"),
            ]
        } else {
            &[(3, true, "Gerchberg + periodic, n = 3")]
        };
        for (k, &(w, per, label)) in series.iter().enumerate() {
            let pts = r.select(&g, Some(w), Some(per));
            p.curves
                .push(stat_curve(label, PALETTE[k], &pts, |s| Some(s.long_strehl)));
        }
        let max_it = r
            .select(&g, None, None)
            .iter()
            .map(|s| s.iterations())
            .max()
            .unwrap_or(10) as f64;
        for (k, (method, label)) in [
            ("hudgin", "Hudgin, n = 3"),
            ("edge", "edge correction, n = 3"),
            ("zero padding", "zero padding, n = 16"),
        ]
        .iter()
        .enumerate()
        {
            if let Some(s) = reference(r, pupil, mode, method) {
                p.curves
                    .push(flat_curve(label, PALETTE[4 + k], s.long_strehl, max_it));
            }
        }
        // Zoom on the converged methods; a curve far below (no periodic condition at 0
        // iterations, zero padding in open loop) leaves the axis.
        let lo = gerchberg(r, pupil, mode, GERCHBERG_ITERATIONS)
            .into_iter()
            .chain(reference(r, pupil, mode, "hudgin"))
            .chain(reference(r, pupil, mode, "edge"))
            .map(|s| s.long_strehl.lo())
            .fold(1.0f64, f64::min);
        let y0 = (lo - if mode == "open" { 0.08 } else { 0.02 }).max(0.0);
        let y1 = if mode == "open" { 0.96 } else { 0.97 };
        p.y_range = Some((y0, y1));
        for c in p.curves.iter_mut() {
            if !c.points.is_empty() && c.points.iter().all(|q| q.1 < y0) {
                c.points.clear();
                c.band.clear();
                c.label.push_str(" — below the axis");
            }
        }
        panels.push(p);
    }
    let title = format!(
        "{} loop: K-band Strehl on three 8 m pupils (VLT UT3 = obstruction 1.116 m + four 40 mm spiders)",
        if mode == "open" { "Open" } else { "Closed" }
    );
    line_figure(stem, &title, &panels, (620, 520))
}

/// The compared point of a method (Gerchberg at [`GERCHBERG_ITERATIONS`]).
fn method_point<'a>(
    r: &'a ExperimentResult,
    pupil: &str,
    mode: &str,
    method: &str,
) -> Option<&'a PointSummary> {
    if method == "gerchberg" {
        gerchberg(r, pupil, mode, GERCHBERG_ITERATIONS)
    } else {
        reference(r, pupil, mode, method)
    }
}

/// Strehl lost from the circle to `pupil` by `method`, per seed (the pupils share the seeds'
/// turbulence and noise draws, so the difference is paired).
fn loss_per_seed(
    r: &ExperimentResult,
    pupil: &str,
    mode: &str,
    method: &str,
) -> Option<BTreeMap<u64, f64>> {
    let c = strehl_by_seed(r, method_point(r, "circle", mode, method)?);
    let p = strehl_by_seed(r, method_point(r, pupil, mode, method)?);
    Some(
        c.iter()
            .filter_map(|(k, vc)| p.get(k).map(|vp| (*k, vc - vp)))
            .collect(),
    )
}

fn stat_of(values: &BTreeMap<u64, f64>) -> Option<Stat> {
    let v: Vec<f64> = values.values().copied().collect();
    (!v.is_empty()).then(|| Stat::of(&v))
}

fn loss(r: &ExperimentResult, pupil: &str, mode: &str, method: &str) -> Option<Stat> {
    stat_of(&loss_per_seed(r, pupil, mode, method)?)
}

/// `other`'s loss − Gerchberg's, per seed.
fn excess_loss(r: &ExperimentResult, pupil: &str, mode: &str, other: &str) -> Option<Stat> {
    let g = loss_per_seed(r, pupil, mode, "gerchberg")?;
    let o = loss_per_seed(r, pupil, mode, other)?;
    stat_of(
        &o.iter()
            .filter_map(|(k, vo)| g.get(k).map(|vg| (*k, vo - vg)))
            .collect(),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for mode in ["closed", "open"] {
        let losses: Vec<Option<Stat>> = ["gerchberg", "hudgin", "edge"]
            .iter()
            .map(|m| loss(r, "VLT UT3", mode, m))
            .collect();
        let (Some(g), Some(h), Some(e)) = (losses[0], losses[1], losses[2]) else {
            continue;
        };
        // Gerchberg loses less than each of the others: the paired difference of the losses is
        // positive beyond its CI.
        let (bh, be) = (
            excess_loss(r, "VLT UT3", mode, "hudgin"),
            excess_loss(r, "VLT UT3", mode, "edge"),
        );
        let holds = bh.is_some_and(|s| s.lo() > 0.0) && be.is_some_and(|s| s.lo() > 0.0);
        out.push((
            format!(
                "Paper §5: the Gerchberg method \"is potentially applicable to other obstructions\" — from the circle to the VLT UT3 pupil it should lose the least Strehl, since Hudgin's extension and the edge correction leave the central hole and spider shadows at zero ({mode} loop)."
            ),
            format!(
                "K Strehl lost, circle → VLT UT3, points (paired by seed): Gerchberg {GERCHBERG_ITERATIONS} it {}, Hudgin {}, edge {}; Hudgin's loss − Gerchberg's {}, edge's − Gerchberg's {}",
                signed_points(&g),
                signed_points(&h),
                signed_points(&e),
                bh.map_or("—".into(), |s| signed_points(&s)),
                be.map_or("—".into(), |s| signed_points(&s)),
            ),
            judge.verdict(holds),
        ));
    }
    // Convergence on interior holes: iterations for the VLT pupil to reach the 10-iteration
    // Strehl within its CI, against the circle's (open loop, window 3, periodic).
    let converged = |pupil: &str| -> Option<usize> {
        let g = r.select(&case(pupil, "open", "gerchberg"), Some(3), Some(true));
        let last = g.last()?.long_strehl;
        g.iter()
            .find(|s| s.long_strehl.hi() >= last.lo())
            .map(|s| s.iterations())
    };
    if let (Some(c), Some(v)) = (converged("circle"), converged("VLT UT3")) {
        out.push((
            "Interior holes are surrounded by data, so Gerchberg should fill them in as few iterations as the outer edge needs (~1–3; reference E1) — the spiders and central hole should not slow its convergence.".into(),
            format!(
                "open loop, n = 3 with the periodic condition: within the 95 % CI of the 10-iteration Strehl from {v} iterations on VLT UT3, {c} on the circle"
            ),
            judge.verdict(v <= c + 1 && v <= 3),
        ));
    }
    out
}

/// The valid-lenslet counts and the Strehl table of every pupil and method.
fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let mut counts = Vec::new();
    for pupil in PUPILS {
        let Some(p) = r.plan.points.iter().find(|p| p.case.starts_with(pupil)) else {
            continue;
        };
        if let Ok((_, lenslets)) = pupil_and_lenslets(p) {
            counts.push(format!("{pupil} {}", lenslets.n_valid()));
        }
    }
    let _ = writeln!(
        s,
        "\nValid lenslets (≥ 50 % of the brightest lenslet's light): {}. Long-exposure K Strehl, mean ± 95 % CI over {} seeds; in brackets the loss against the circle in points, paired by seed; the petal column is the residual's `rms_k P_k` (the four VLT pupil fragments between spiders), nm:\n",
        counts.join(", "),
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| loop | method | circle | annulus | VLT UT3 | VLT petal rms [nm] |\n|---|---|---|---|---|---|"
    );
    for mode in ["closed", "open"] {
        for method in ["gerchberg", "hudgin", "edge", "zero padding"] {
            let name = match method {
                "gerchberg" => format!("Gerchberg {GERCHBERG_ITERATIONS} it, n = 3 + periodic"),
                "hudgin" => "Hudgin, n = 3".into(),
                "edge" => "edge correction, n = 3".into(),
                _ => "zero padding, n = 16".into(),
            };
            let mut row = format!("| {mode} | {name} |");
            for pupil in PUPILS {
                let cell = method_point(r, pupil, mode, method).map_or("—".into(), |p| {
                    let l = (pupil != "circle")
                        .then(|| loss(r, pupil, mode, method))
                        .flatten()
                        .map_or(String::new(), |l| {
                            format!(" ({})", signed_points(&Stat { mean: -l.mean, ..l }))
                        });
                    format!(
                        "{:.1} ± {:.1}{l}",
                        100.0 * p.long_strehl.mean,
                        100.0 * p.long_strehl.ci95
                    )
                });
                let _ = write!(row, " {cell} |");
            }
            let petal = method_point(r, "VLT UT3", mode, method)
                .and_then(|p| p.petal_rms_nm)
                .map_or("—".into(), |p| format!("{:.1} ± {:.1}", p.mean, p.ci95));
            let _ = writeln!(s, "{row} {petal} |");
        }
    }
    s
}
