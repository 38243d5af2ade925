//! Beyond the paper (issue 35, P6; paper §5 "other obstructions"): the pyramid's closed loop on
//! the VLT UT3 pupil beside the circle, the SH on the same draws as reference
//! (`experiments/ext-pyramid-pupils.toml`).

use super::common::{paired_difference, seeds_note, signed_points, stat_curve, strehl_by_seed};
use super::plot::{PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-pupils");

const P_CIRCLE: &str = "pyramid | circle";
const P_CIRCLE_HUDGIN: &str = "pyramid | circle | hudgin";
const P_VLT: &str = "pyramid | vlt";
const P_VLT_HUDGIN: &str = "pyramid | vlt | hudgin";
const P_VLT_EDGE: &str = "pyramid | vlt | edge";
const SH_CIRCLE: &str = "sh | circle";
const SH_VLT: &str = "sh | vlt";

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-pupils",
    title: "ext-pyramid-pupils — the pyramid on the VLT UT3 pupil: Gerchberg through the central hole and the spider shadows",
    what: "paper's closed loop with a 40×40 pyramid (R 3) on the VLT UT3 pupil vs the circle: Gerchberg 0/2/10, Hudgin, edge; the SH beside",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        P_CIRCLE,
        P_CIRCLE_HUDGIN,
        P_VLT,
        P_VLT_HUDGIN,
        P_VLT_EDGE,
        SH_CIRCLE,
        SH_VLT,
    ],
    images: &["ext-pyramid-pupils.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-pyramid-pupils")?, dir),
    claims,
    notes,
};

fn points<'a>(r: &'a ExperimentResult, case: &str) -> Vec<&'a PointSummary> {
    r.summary.iter().filter(|s| s.case == case).collect()
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut left = Panel {
        title: format!(
            "K Strehl ({}; flat lines: the pyramid's other extensions)",
            seeds_note(r)
        ),
        x_label: "Gerchberg iterations".into(),
        y_label: "long-exposure K Strehl".into(),
        ..Panel::default()
    };
    let strehl = |s: &PointSummary| Some(s.long_strehl);
    left.curves.push(stat_curve(
        "pyramid, circle",
        PALETTE[0],
        &points(r, P_CIRCLE),
        strehl,
    ));
    left.curves.push(stat_curve(
        "pyramid, VLT UT3",
        PALETTE[1],
        &points(r, P_VLT),
        strehl,
    ));
    left.curves.push(stat_curve(
        "SH, circle",
        PALETTE[6],
        &points(r, SH_CIRCLE),
        strehl,
    ));
    left.curves.push(stat_curve(
        "SH, VLT UT3",
        PALETTE[5],
        &points(r, SH_VLT),
        strehl,
    ));
    for (i, (case, label)) in [
        (P_CIRCLE_HUDGIN, "pyramid, circle, Hudgin + PC"),
        (P_VLT_HUDGIN, "pyramid, VLT, Hudgin + PC"),
        (P_VLT_EDGE, "pyramid, VLT, edge"),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(s) = points(r, case).first() {
            left.hlines.push((
                format!("{label}: {:.3}", s.long_strehl.mean),
                s.long_strehl.mean,
                PALETTE[i + 2],
            ));
        }
    }
    let mut right = Panel {
        title: "VLT UT3: the residual's petal pistons".into(),
        x_label: "Gerchberg iterations".into(),
        y_label: "petal piston rms [nm]".into(),
        ..Panel::default()
    };
    let petal = |s: &PointSummary| s.petal_rms_nm;
    right
        .curves
        .push(stat_curve("pyramid", PALETTE[1], &points(r, P_VLT), petal));
    right
        .curves
        .push(stat_curve("SH", PALETTE[5], &points(r, SH_VLT), petal));
    line_figure(
        &dir.join("ext-pyramid-pupils"),
        "The paper's closed loop with a 40×40 pyramid (R 3) on the VLT UT3 pupil",
        &[left, right],
        (820, 620),
    )
}

fn at<'a>(r: &'a ExperimentResult, case: &str, iterations: usize) -> Option<&'a PointSummary> {
    points(r, case)
        .into_iter()
        .find(|s| s.iterations() == iterations)
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let (Some(c), Some(v)) = (at(r, P_CIRCLE, 2), at(r, P_VLT, 2))
        && let Some(d) = paired_difference(&strehl_by_seed(r, v), &strehl_by_seed(r, c))
    {
        let sh = at(r, SH_CIRCLE, 2)
            .zip(at(r, SH_VLT, 2))
            .and_then(|(a, b)| paired_difference(&strehl_by_seed(r, b), &strehl_by_seed(r, a)));
        out.push((
                "Paper §5 with the pyramid: Gerchberg fills the VLT's central hole and spider shadows — the loop loses little from the circle to the VLT pupil (within 1 point, as the SH in ext-pupils).".into(),
                format!(
                    "Gerchberg 2: circle {}, VLT {}; VLT − circle {} points (SH {}), paired by seed",
                    pct(&c.long_strehl),
                    pct(&v.long_strehl),
                    signed_points(&d),
                    sh.map_or("—".into(), |s| signed_points(&s))
                ),
                judge.verdict(d.mean - d.ci95 >= -0.01),
            ));
    }
    if let (Some(g), Some(h), Some(e)) = (
        at(r, P_VLT, 2),
        points(r, P_VLT_HUDGIN).first().copied(),
        points(r, P_VLT_EDGE).first().copied(),
    ) {
        out.push((
            "Paper §5 and pyramid.md §3: on the obstructed pupil Gerchberg beats the extensions that act only at each row's ends (Hudgin, edge).".into(),
            format!(
                "VLT: Gerchberg 2 {}, Hudgin + PC {}, edge {}",
                pct(&g.long_strehl),
                pct(&h.long_strehl),
                pct(&e.long_strehl)
            ),
            judge.verdict(g.long_strehl.mean > h.long_strehl.mean.max(e.long_strehl.mean)),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | Gerchberg iterations | K Strehl [%] | residual [nm] | petal rms [nm] |\n|---|---|---|---|---|\n",
    );
    for p in &r.summary {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {} |",
            p.case,
            p.iterations(),
            pct(&p.long_strehl),
            p.residual_rms_nm.mean,
            p.petal_rms_nm
                .map_or("—".into(), |x| format!("{:.1} ± {:.1}", x.mean, x.ci95))
        );
    }
    s
}
