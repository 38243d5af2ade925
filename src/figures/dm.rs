//! Beyond the paper (issue 12, first part of E5): the paper's closed loop with a Gaussian-
//! influence deformable mirror fitted by least squares (`experiments/ext-dm.toml`) against its
//! ideal (no-DM) corrector on the same seeds, versus the coupling.

use super::common::{paired_difference, seeds_note, signed_points, strehl_by_seed};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::correct::dm::transfer;
use crate::experiment::spec::CorrectorSpec;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-dm");

const RECONSTRUCTORS: [&str; 2] = ["gerchberg 2", "hudgin"];
/// The projections (§3.5 of the reference) as the case labels name them, with their legend.
const PROJECTIONS: [(&str, &str); 3] = [
    ("DM", "(d) least-squares fit of the pupil estimate"),
    (
        "DM fourier-ls",
        "(c) least-squares fit in the Fourier domain",
    ),
    ("DM deconvolution", "(b) deconvolution by Hd(f)"),
];
const CASES: [&str; 8] = [
    "gerchberg 2 | no DM",
    "gerchberg 2 | DM",
    "gerchberg 2 | DM deconvolution",
    "gerchberg 2 | DM fourier-ls",
    "hudgin | no DM",
    "hudgin | DM",
    "hudgin | DM deconvolution",
    "hudgin | DM fourier-ls",
];

pub const FIGURE: Figure = Figure {
    id: "ext-dm",
    title: "ext-dm — the closed loop with a deformable mirror, against the paper's ideal corrector",
    what: "closed-loop K Strehl with a Gaussian-influence DM (projections (b), (c), (d)) vs coupling, Gerchberg 2 it and Hudgin, against the no-DM loop",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-dm.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-dm")?, &dir.join("ext-dm")),
    claims,
    notes,
};

fn coupling(s: &PointSummary) -> Option<f64> {
    match s.first.config.corrector {
        CorrectorSpec::Dm { coupling, .. } => Some(coupling),
        _ => None,
    }
}

/// The DM points of a reconstructor and projection by coupling.
fn dm_points<'a>(
    r: &'a ExperimentResult,
    recon: &str,
    projection: &str,
) -> Vec<(f64, &'a PointSummary)> {
    let mut v: Vec<(f64, &PointSummary)> = r
        .select(&format!("{recon} | {projection}"), None, None)
        .into_iter()
        .filter_map(|s| Some((coupling(s)?, s)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn no_dm<'a>(r: &'a ExperimentResult, recon: &str) -> Option<&'a PointSummary> {
    r.select(&format!("{recon} | no DM"), None, None)
        .into_iter()
        .next()
}

/// DM − no DM, K Strehl per seed (paired: the same turbulence and noise draws).
fn gain(r: &ExperimentResult, dm: &PointSummary, ideal: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, dm), &strehl_by_seed(r, ideal))
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for recon in RECONSTRUCTORS {
        let mut p = Panel {
            title: format!("{recon}, window 3 + periodic condition ({})", seeds_note(r)),
            x_label: "DM coupling c (influence at one pitch)".into(),
            y_label: "K-band Strehl (long exposure)".into(),
            ..Panel::default()
        };
        for (k, (projection, legend)) in PROJECTIONS.iter().enumerate() {
            let mut c = Curve::new(*legend, PALETTE[k]);
            for (x, s) in dm_points(r, recon, projection) {
                c.points.push((x, s.long_strehl.mean));
                c.band.push((x, s.long_strehl.lo(), s.long_strehl.hi()));
            }
            p.curves.push(c);
        }
        if let Some(s) = no_dm(r, recon) {
            let st = s.long_strehl;
            let mut flat = Curve::new(
                format!("no DM — the paper's loop ({:.3} ± {:.3})", st.mean, st.ci95),
                PALETTE[6],
            );
            flat.points = vec![(0.1, st.mean), (0.55, st.mean)];
            flat.band = vec![(0.1, st.lo(), st.hi()), (0.55, st.lo(), st.hi())];
            flat.dashed = true;
            flat.markers = false;
            p.curves.push(flat);
        }
        // Zoom on the converged loops; a diverging one leaves the axis.
        let lo = p
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|q| q.1))
            .filter(|v| *v > 0.85)
            .fold(1.0f64, f64::min);
        p.y_range = Some(((lo - 0.01).max(0.0), 0.965));
        p.x_range = Some((0.1, 0.55));
        panels.push(p);
    }
    line_figure(
        stem,
        "A Gaussian-influence DM in the paper's closed loop (1345 actuators), three projections",
        &panels,
        (760, 560),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut text = Vec::new();
    let mut any_better = false;
    for recon in RECONSTRUCTORS {
        let Some(ideal) = no_dm(r, recon) else {
            continue;
        };
        for (projection, _) in PROJECTIONS {
            let gains: Vec<String> = dm_points(r, recon, projection)
                .iter()
                .filter_map(|(c, s)| {
                    let g = gain(r, s, ideal)?;
                    any_better |= g.lo() > 0.0;
                    Some(format!("c = {c}: {}", signed_points(&g)))
                })
                .collect();
            text.push(format!("{recon}, {projection}: {}", gains.join(", ")));
        }
    }
    out.push((
        "Paper §4.1 (open loop): \"the DM will provide some additional correction at these high frequencies\" — a smooth DM filters the reconstruction's errors near the band edge, so a DM loop may beat the ideal no-DM corrector despite its fitting error (reference §3.5 expects about −0.2 K-Strehl point from the least-squares DM's own fitting at c = 0.35).".into(),
        format!("K Strehl, DM − no DM, points, paired by seed: {}", text.join("; ")),
        judge.verdict(any_better),
    ));
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nLong-exposure K Strehl and residual rms, mean ± 95 % CI over {} seeds; the DM's transfer at DC and at the waffle frequency, `Hd(0)` and `Hd(1/2d, 1/2d)` (reference §3.2); the least-squares fitting error on von Kármán phase is measured in the tests (`a_F` = 0.222 at c = 0.35 on this 240-px grid, 0.233 in the reference on 480 px):\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| reconstructor | corrector | Hd(0) | Hd(waffle) | K Strehl [%] | residual rms [nm] | DM − no DM [points] |\n|---|---|---|---|---|---|---|"
    );
    for recon in RECONSTRUCTORS {
        let ideal = no_dm(r, recon);
        if let Some(i) = ideal {
            let _ = writeln!(
                s,
                "| {recon} | none (ideal) | — | — | {:.2} ± {:.2} | {:.1} ± {:.1} | — |",
                100.0 * i.long_strehl.mean,
                100.0 * i.long_strehl.ci95,
                i.residual_rms_nm.mean,
                i.residual_rms_nm.ci95
            );
        }
        for (projection, (c, p)) in PROJECTIONS.iter().flat_map(|(proj, _)| {
            dm_points(r, recon, proj)
                .into_iter()
                .map(move |x| (*proj, x))
        }) {
            let g = ideal
                .and_then(|i| gain(r, p, i))
                .map_or("—".into(), |g| signed_points(&g));
            let _ = writeln!(
                s,
                "| {recon} | {projection}, c = {c} | {:.3} | {:.4} | {:.2} ± {:.2} | {:.1} ± {:.1} | {g} |",
                transfer(0.0, 0.0, c),
                transfer(0.5, 0.5, c),
                100.0 * p.long_strehl.mean,
                100.0 * p.long_strehl.ci95,
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95
            );
        }
    }
    s
}
