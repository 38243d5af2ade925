//! Beyond the paper (issue 35, P4): the paper's closed loop with the modulated pyramid in place of
//! the Shack–Hartmann (`experiments/ext-pyramid-cl.toml`) — K Strehl against the guide star's
//! magnitude, against Gerchberg iterations, and with the reconstructor's other pyramid models.

use super::common::{paired_difference, seeds_note, signed_points, strehl_by_seed};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-cl");

const SH: &str = "sh";
const SH_HUDGIN: &str = "sh hudgin";
const SH_MAG: &str = "sh magnitude";
const SH_THRESHOLD: &str = "sh threshold magnitude";
const R3: &str = "pyramid r3";
const R3_HUDGIN: &str = "pyramid r3 hudgin";
const R3_MAG: &str = "pyramid r3 magnitude";
const R5: &str = "pyramid r5";
const R10: &str = "pyramid r10";
const R3_GRADIENT: &str = "pyramid r3 gradient model";
const R3_OOMAO: &str = "pyramid r3 oomao-1d model";

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-cl",
    title: "ext-pyramid-cl — the paper's closed loop with the pyramid, against the Shack–Hartmann",
    what: "paper's closed loop, 40×40: pyramid R 3/5/10 vs the SH — K Strehl vs magnitude 8–14 and Gerchberg iterations; the pyramid's three models",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        SH,
        SH_HUDGIN,
        SH_MAG,
        SH_THRESHOLD,
        R3,
        R3_HUDGIN,
        R3_MAG,
        R5,
        R10,
        R3_GRADIENT,
        R3_OOMAO,
    ],
    images: &["ext-pyramid-cl.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-pyramid-cl")?, dir),
    claims,
    notes,
};

fn magnitude(s: &PointSummary) -> f64 {
    s.first.config.source.magnitude
}

/// The Gerchberg-2 points of a sensor against magnitude: the iteration case's point at its
/// magnitude and the magnitude case's.
fn by_magnitude<'a>(
    r: &'a ExperimentResult,
    iter_case: &str,
    mag_case: &str,
) -> Vec<&'a PointSummary> {
    let mut v: Vec<&PointSummary> = r
        .summary
        .iter()
        .filter(|s| (s.case == iter_case && s.iterations() == 2) || s.case == mag_case)
        .collect();
    v.sort_by(|a, b| magnitude(a).total_cmp(&magnitude(b)));
    v
}

fn curve_of(
    label: &str,
    color: plotters::style::RGBColor,
    pts: &[&PointSummary],
    x: impl Fn(&PointSummary) -> f64,
) -> Curve {
    let mut c = Curve::new(label, color);
    for s in pts {
        let (lo, hi) = (s.long_strehl.lo().max(0.0), s.long_strehl.hi().min(1.0));
        c.points.push((x(s), s.long_strehl.mean));
        c.band.push((x(s), lo, hi));
    }
    c
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut left = Panel {
        title: format!(
            "Gerchberg 2, window 3 ({}; near 0: the loop diverged)",
            seeds_note(r)
        ),
        x_label: "guide star magnitude".into(),
        y_label: "long-exposure K Strehl".into(),
        y_range: Some((0.0, 1.0)),
        ..Panel::default()
    };
    left.curves.push(curve_of(
        "Shack–Hartmann, no threshold",
        PALETTE[6],
        &by_magnitude(r, SH, SH_MAG),
        magnitude,
    ));
    left.curves.push(curve_of(
        "pyramid R 3",
        PALETTE[0],
        &by_magnitude(r, R3, R3_MAG),
        magnitude,
    ));
    left.curves.push(curve_of(
        "Shack–Hartmann, 4 e⁻ threshold",
        PALETTE[3],
        &by_magnitude(r, SH_THRESHOLD, SH_THRESHOLD),
        magnitude,
    ));
    let r5: Vec<&PointSummary> = r.summary.iter().filter(|s| s.case == R5).collect();
    left.curves
        .push(curve_of("pyramid R 5", PALETTE[1], &r5, magnitude));
    let mut right = Panel {
        title: "magnitude 8: Gerchberg iterations (flat lines: other set-ups)".into(),
        x_label: "Gerchberg iterations".into(),
        y_label: "long-exposure K Strehl".into(),
        ..Panel::default()
    };
    let iters = |case: &str| -> Vec<&PointSummary> {
        r.summary.iter().filter(|s| s.case == case).collect()
    };
    right
        .curves
        .push(curve_of("Shack–Hartmann", PALETTE[6], &iters(SH), |s| {
            s.iterations() as f64
        }));
    right.curves.push(curve_of(
        "pyramid R 3, closed form",
        PALETTE[0],
        &iters(R3),
        |s| s.iterations() as f64,
    ));
    for (i, (case, label)) in [
        (SH_HUDGIN, "SH, Hudgin + PC"),
        (R3_HUDGIN, "pyramid R 3, Hudgin + PC"),
        (R10, "pyramid R 10, Gerchberg 2"),
        (R3_GRADIENT, "pyramid R 3, gradient model, G2"),
        (R3_OOMAO, "pyramid R 3, OOMAO 1-D model, G2"),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(s) = r
            .summary
            .iter()
            .find(|s| s.case == case && magnitude(s) == 8.0)
        {
            right.hlines.push((
                format!("{label}: {:.3}", s.long_strehl.mean),
                s.long_strehl.mean,
                PALETTE[i + 1],
            ));
        }
    }
    line_figure(
        &dir.join("ext-pyramid-cl"),
        "The paper's closed loop (40×40, 1 kHz, gain 0.5): the pyramid in place of the Shack–Hartmann",
        &[left, right],
        (820, 620),
    )
}

/// The point of `case` at magnitude `mag` and (where the case sweeps them) `iterations`.
fn at<'a>(
    r: &'a ExperimentResult,
    case: &str,
    mag: f64,
    iterations: Option<usize>,
) -> Option<&'a PointSummary> {
    r.summary.iter().find(|s| {
        s.case == case && magnitude(s) == mag && iterations.is_none_or(|i| s.iterations() == i)
    })
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let (Some(sh), Some(p)) = (at(r, SH, 8.0, Some(2)), at(r, R3, 8.0, Some(2)))
        && let Some(d) = paired_difference(&strehl_by_seed(r, p), &strehl_by_seed(r, sh))
    {
        out.push((
                "pyramid.md §6 P4: at magnitude 8 the pyramid (R 3, closed form, Gerchberg 2) reaches at least the SH's K Strehl in the paper's loop.".into(),
                format!("pyramid {} vs SH {}; pyramid − SH {} points, paired by seed", pct(&p.long_strehl), pct(&sh.long_strehl), signed_points(&d)),
                judge.verdict(d.mean + d.ci95 >= 0.0),
            ));
    }
    // The faintest magnitude at which every seed's loop converged, per sensor.
    let faintest = |iter_case: &str, mag_case: &str| -> Option<f64> {
        by_magnitude(r, iter_case, mag_case)
            .iter()
            .filter(|s| s.unconverged == 0)
            .map(|s| magnitude(s))
            .reduce(f64::max)
    };
    let row = |iter_case: &str, mag_case: &str| {
        by_magnitude(r, iter_case, mag_case)
            .iter()
            .map(|s| {
                let nc = if s.unconverged > 0 { " (diverged)" } else { "" };
                format!("{}: {:.3}{nc}", magnitude(s), s.long_strehl.mean)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let (Some(sh), Some(py)) = (faintest(SH, SH_MAG), faintest(R3, R3_MAG)) {
        out.push((
            "pyramid.md §6 P4: at the faint end the pyramid beats the SH (photon noise 0.5/n against 7/n rad² at low ν): its loop holds to fainter guide stars.".into(),
            format!(
                "faintest magnitude with every loop converged: SH {sh}, pyramid R 3 {py}. K Strehl — SH {}; pyramid R 3 {}",
                row(SH, SH_MAG),
                row(R3, R3_MAG)
            ),
            judge.verdict(py > sh),
        ));
    }
    if let (Some(sh), Some(py)) = (faintest(SH_THRESHOLD, SH_THRESHOLD), faintest(R3, R3_MAG)) {
        out.push((
            "The pyramid's faint-end margin holds against an SH whose centre of gravity has a threshold (4 e⁻), which keeps the SH's read noise from throwing its loop off the spots.".into(),
            format!(
                "faintest magnitude with every loop converged: thresholded SH {sh}, pyramid R 3 {py}. K Strehl — thresholded SH {}",
                row(SH_THRESHOLD, SH_THRESHOLD)
            ),
            judge.verdict(py > sh),
        ));
    }
    if let (Some(c), Some(g)) = (at(r, R3, 8.0, Some(2)), at(r, R3_GRADIENT, 8.0, None)) {
        out.push((
            "pyramid.md §6 P4: with the gradient model the loop loses high-ν correction (R 3 < nL/2): the closed form does better.".into(),
            format!(
                "Gerchberg 2 at magnitude 8: closed form {}, gradient {}, OOMAO 1-D {}",
                pct(&c.long_strehl),
                pct(&g.long_strehl),
                at(r, R3_OOMAO, 8.0, None).map_or("—".into(), |s| pct(&s.long_strehl))
            ),
            judge.verdict(c.long_strehl.mean - c.long_strehl.ci95 > g.long_strehl.mean + g.long_strehl.ci95),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | magnitude | Gerchberg iterations | K Strehl [%] | residual [nm] | not converged |\n|---|---|---|---|---|---|\n",
    );
    for p in &r.summary {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1} ± {:.1} | {} |",
            p.case,
            magnitude(p),
            p.iterations(),
            pct(&p.long_strehl),
            p.residual_rms_nm.mean,
            p.residual_rms_nm.ci95,
            p.unconverged
        );
    }
    s
}
