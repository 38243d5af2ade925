//! Beyond the paper (issue 36, fourier-control.md §3 failure modes, §6 E3–E4): OFC and PFC when
//! the turbulence is not frozen flow — boiling, a wind change mid-run, a mis-identified layer
//! (`experiments/ext-control-robust.toml`).

use super::common::{seeds_note, signed_points};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::scan::{self, gain_cell, gap, sorted_points, values};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment::JobRecord;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-control-robust");

const INT: &str = "integrator";
const OFC: &str = "ofc";
const PFC: &str = "pfc";
const OPEN: &str = "pfc open-loop form";
const SPECTRUM: &str = "pfc spectrum telemetry";
const CHANGE: [(&str, &str); 4] = [
    ("change integrator", "integrator, best gain"),
    ("change ofc", "OFC"),
    ("change pfc", "PFC, 2048-frame telemetry"),
    ("change pfc 1024", "PFC, 1024-frame telemetry"),
];
const GIVEN: [&str; 4] = [
    "given true",
    "given true, no guard",
    "given reversed",
    "given reversed, no guard",
];
/// Frames of the running mean of the Strehl series.
const SMOOTH_FRAMES: usize = 50;
/// A layer within this of the new wind (m/s, per axis) counts as re-identified.
const FOUND_M_PER_S: f64 = 1.0;

pub const FIGURE: Figure = Figure {
    id: "ext-control-robust",
    title: "ext-control-robust — OFC and PFC against boiling, a wind change mid-run and a mis-identified layer",
    what: "paper's 8 m, 40×40 loop, one layer at 40 m/s, delay 2 frames, magnitude 8: K Strehl against the boiling share of the turbulence; the Strehl through a 90° wind change and the time PFC takes to find the new wind; PFC given the true and the reversed velocity, with and without its replay guard",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        INT,
        OFC,
        PFC,
        "change integrator",
        "change ofc",
        "change pfc",
        "change pfc 1024",
        "given true",
        "given true, no guard",
        "given reversed",
        "given reversed, no guard",
        OPEN,
        SPECTRUM,
    ],
    images: &["ext-control-robust.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-control-robust")?, dir),
    claims,
    notes,
};

fn beta(s: &PointSummary) -> f64 {
    s.first.config.atmosphere.boiling_fraction
}

fn best_at<'a>(r: &'a ExperimentResult, case: &str, b: f64) -> Option<&'a PointSummary> {
    scan::best_at(r, case, beta, b)
}

/// The only (or best) point of a case without a sweep of its own.
fn point<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    best_at(r, case, 0.0)
}

/// The wind change of the run: `(frame of the change, new velocity m/s)`.
fn change(x: &JobRecord) -> Option<(f64, (f64, f64))> {
    let c = x.config.atmosphere.layers[0].wind_change?;
    Some((c.at_s / x.config.loop_.frame_s(), c.velocity_m_per_s()))
}

/// Seconds from the wind change to the first estimate with a layer within [`FOUND_M_PER_S`] of
/// the new wind (`None`: not found before the run ended).
fn reidentified_s(x: &JobRecord) -> Option<f64> {
    let (at, v) = change(x)?;
    let history = &x.output.control.as_ref()?.layer_history;
    history
        .iter()
        .filter(|(frame, _)| *frame as f64 > at)
        .find(|(_, layers)| {
            layers
                .iter()
                .any(|l| (l.0 - v.0).abs() < FOUND_M_PER_S && (l.1 - v.1).abs() < FOUND_M_PER_S)
        })
        .map(|(frame, _)| (*frame as f64 - at) * x.config.loop_.frame_s())
}

/// The seed-mean K Strehl series of a point, running mean of [`SMOOTH_FRAMES`], against time (s).
fn strehl_series(r: &ExperimentResult, p: &PointSummary) -> Vec<(f64, f64)> {
    let recs = r.records_of(p.point);
    let Some(n) = recs.iter().map(|x| x.output.strehl.len()).min() else {
        return Vec::new();
    };
    let frame_s = p.first.config.loop_.frame_s();
    let mean: Vec<f64> = (0..n)
        .map(|i| recs.iter().map(|x| x.output.strehl[i]).sum::<f64>() / recs.len() as f64)
        .collect();
    mean.chunks(SMOOTH_FRAMES)
        .enumerate()
        .map(|(k, c)| {
            let t = (k * SMOOTH_FRAMES) as f64 + c.len() as f64 / 2.0;
            (t * frame_s, c.iter().sum::<f64>() / c.len() as f64)
        })
        .collect()
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut boiling = Panel {
        title: format!("boiling: 40 m/s, delay 2 ({})", seeds_note(r)),
        x_label: "boiling share β of the turbulence".into(),
        y_label: "long-exposure K Strehl".into(),
        ..Panel::default()
    };
    boiling.curves = scan::controller_curves(r, [INT, OFC, PFC], beta);
    let mut series = Panel {
        title: "wind turns 30° → 120° at 2.5 s (seed mean, 50-frame means)".into(),
        x_label: "time [s]".into(),
        y_label: "K Strehl".into(),
        x_range: Some((1.5, 5.0)),
        ..Panel::default()
    };
    for (k, (case, label)) in CHANGE.into_iter().enumerate() {
        let Some(p) = point(r, case) else { continue };
        let mut c = Curve::new(label, PALETTE[k]);
        c.points = strehl_series(r, p)
            .into_iter()
            .filter(|q| q.0 >= 1.5)
            .collect();
        c.markers = false;
        series.curves.push(c);
    }
    series.vlines.push(("wind change".into(), 2.5));
    line_figure(
        &dir.join("ext-control-robust"),
        "Control in the Fourier domain off its model (8 m, 40×40, 40 m/s, delay 2)",
        &[boiling, series],
        (640, 560),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let betas = values(r, INT, beta);
    let gains: Vec<(f64, Stat)> = betas
        .iter()
        .filter_map(|&b| Some((b, gap(r, best_at(r, PFC, b)?, best_at(r, INT, b)?)?)))
        .collect();
    if let (Some(first), Some(last)) = (gains.first(), gains.last()) {
        out.push((
            "fourier-control.md §3 failure modes: boiling broadens the modes' peaks and PFC's advantage over the integrator's best gain shrinks as the boiling share grows.".into(),
            gains
                .iter()
                .map(|(b, g)| format!("β {b:.1}: {} points", signed_points(g)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(last.1.mean < first.1.mean),
        ));
    }
    let ofc: Vec<(f64, Stat)> = betas
        .iter()
        .filter_map(|&b| Some((b, gap(r, best_at(r, OFC, b)?, best_at(r, INT, b)?)?)))
        .collect();
    if !ofc.is_empty() {
        out.push((
            "fourier-control.md §2: OFC needs no model of the flow: it stays within the 95 % CI of the integrator's best gain, or above it, at every boiling share.".into(),
            ofc.iter()
                .map(|(b, g)| format!("β {b:.1}: {} points", signed_points(g)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(ofc.iter().all(|(_, g)| g.hi() >= 0.0)),
        ));
    }
    for case in ["change pfc", "change pfc 1024"] {
        let Some(p) = point(r, case) else { continue };
        let times: Vec<Option<f64>> = r
            .records_of(p.point)
            .iter()
            .map(|x| reidentified_s(x))
            .collect();
        out.push((
            format!("fourier-control.md §3 (Poyneer et al. 2009: velocities stable to 0.5 m/s over 10 s, so re-identifying every ~10 s suffices): after a 90° wind change PFC ({case}) finds the new wind within 1 m/s well inside 10 s, in every seed."),
            times
                .iter()
                .map(|t| t.map_or("not found".into(), |t| format!("{t:.2} s")))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(times.iter().all(|t| t.is_some_and(|t| t < 10.0))),
        ));
    }
    if let (Some(open), Some(closed), Some(i)) =
        (point(r, OPEN), best_at(r, PFC, 0.0), best_at(r, INT, 0.0))
        && let (Some(form), Some(open_gain)) = (gap(r, closed, open), gap(r, open, i))
    {
        out.push((
            "PFC's closed-loop form (the predictor fed this frame's error plus the command that made its correction) beats its open-loop form (fed the telemetry's pseudo-open loop), which leaves every error of the reconstruct-and-apply path uncorrected.".into(),
            format!(
                "closed − open-loop form {} points; open-loop form − best integrator {} points",
                signed_points(&form),
                signed_points(&open_gain)
            ),
            judge.verdict(form.lo() > 0.0),
        ));
    }
    if let (Some(spectrum), Some(slopes), Some(i)) = (
        point(r, SPECTRUM),
        best_at(r, PFC, 0.0),
        best_at(r, INT, 0.0),
    ) && let (Some(form), Some(gain)) = (gap(r, spectrum, slopes), gap(r, spectrum, i))
    {
        out.push((
            "fourier-control.md §1 (the telemetry as a real-time computer records it): PFC fed telemetry formed on the spectrum, e + u(t − d) — no second reconstruction per frame — keeps its gain over the integrator's best gain (its 95 % CI above 0).".into(),
            format!(
                "spectrum − slope-space telemetry {} points; spectrum telemetry − best integrator {} points",
                signed_points(&form),
                signed_points(&gain)
            ),
            judge.verdict(gain.lo() > 0.0),
        ));
    }
    if let (Some(rev), Some(rev_ng), Some(o), Some(i)) = (
        point(r, "given reversed"),
        point(r, "given reversed, no guard"),
        best_at(r, OFC, 0.0),
        best_at(r, INT, 0.0),
    ) && let (Some(guarded), Some(unguarded)) = (gap(r, rev, o), gap(r, rev_ng, i))
    {
        out.push((
            "fourier-control.md §3 (Nagashima & Agrawal 2011): a layer given with the wrong sign makes the predictor turn the phase the wrong way — worse than the integrator without the replay guard; with it, no worse than OFC (within the 95 % CI).".into(),
            format!(
                "reversed without guard − best integrator {} points; reversed with guard − OFC {} points",
                signed_points(&unguarded),
                signed_points(&guarded)
            ),
            judge.verdict(unguarded.hi() < 0.0 && guarded.hi() >= 0.0),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | β | gain | K Strehl [%] | residual [nm] | predicted modes (seed 0) | layers found (seed 0) [m/s] | re-identified after [s] |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut cases = vec![INT, OFC, PFC];
    cases.extend(CHANGE.iter().map(|c| c.0));
    cases.extend(GIVEN);
    cases.extend([OPEN, SPECTRUM]);
    for case in cases {
        for p in sorted_points(r, case, beta) {
            let c = p.first.output.control.as_ref();
            let layers = c.map_or("—".to_string(), |c| {
                c.layers
                    .iter()
                    .map(|l| format!("({:.1}, {:.1})", l.0, l.1))
                    .collect::<Vec<_>>()
                    .join(" ")
            });
            let found = r
                .records_of(p.point)
                .iter()
                .filter(|x| change(x).is_some() && x.output.control.is_some())
                .map(|x| reidentified_s(x).map_or("—".into(), |t| format!("{t:.2}")))
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(
                s,
                "| {case} | {:.1} | {} | {} | {:.1} ± {:.1} | {} | {layers} | {} |",
                beta(p),
                gain_cell(p, case == INT || case == "change integrator"),
                pct(&p.long_strehl),
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95,
                c.map_or("—".into(), |c| c.predicted_modes.to_string()),
                if found.is_empty() {
                    "—".into()
                } else {
                    found
                }
            );
        }
    }
    s.push_str(
        "\nThe simulated layer moves at (34.6, 20.0) m/s, after the change at (−20.0, 34.6) m/s. \
         Boiling: a static screen of share β whose modes decorrelate in 0.2 s (`a` = 0.995 per frame), below twice the lenslets' Nyquist frequency. The wind-change \
         runs expose 2.2–5 s, so their K Strehl mixes the time before and after the change.\n",
    );
    s
}
