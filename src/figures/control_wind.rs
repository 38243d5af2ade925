//! Beyond the paper (issue 36, fourier-control.md §6 E1): the paper's integrator at its best
//! single gain, optimized-gain Fourier control and predictive Fourier control against the wind,
//! for one and two frames of loop delay (`experiments/ext-control-wind.toml`).

use super::common::{by_seed, seeds_note, signed_points};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::scan::{self, best_curve, gain_cell, gap, sorted_points, values, wind_speed as wind};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-control-wind");

/// The cases of each delay: (integrator scan, OFC, PFC).
const CASES: [(usize, &str, &str, &str); 2] = [
    (1, "integrator d1", "ofc d1", "pfc d1"),
    (2, "integrator d2", "ofc d2", "pfc d2"),
];

pub const FIGURE: Figure = Figure {
    id: "ext-control-wind",
    title: "ext-control-wind — control in the Fourier domain against the wind: the best integrator gain, OFC and PFC",
    what: "paper's 8 m, 40×40 loop (geometric SH with the diffractive SH's noise, magnitude 8), one frozen layer at 5–40 m/s, delay 1 and 2 frames: K Strehl and residual of the integrator's best gain, OFC and PFC",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        "integrator d1",
        "ofc d1",
        "pfc d1",
        "integrator d2",
        "ofc d2",
        "pfc d2",
    ],
    images: &["ext-control-wind.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-control-wind")?, dir),
    claims,
    notes,
};

/// The simulated layer's velocity `(v_x, v_y)`, m/s.
fn velocity(s: &PointSummary) -> (f64, f64) {
    let l = &s.first.config.atmosphere.layers[0];
    let (v, th) = (wind(s), l.wind_direction_deg.to_radians());
    (v * th.cos(), v * th.sin())
}

fn winds(r: &ExperimentResult, case: &str) -> Vec<f64> {
    values(r, case, wind)
}

/// The case's point at wind `v` with the highest mean K Strehl (the scan's best gain).
fn best_at<'a>(r: &'a ExperimentResult, case: &str, v: f64) -> Option<&'a PointSummary> {
    scan::best_at(r, case, wind, v)
}

fn curve(
    r: &ExperimentResult,
    label: &str,
    color: plotters::style::RGBColor,
    case: &str,
    y: impl Fn(&PointSummary) -> Stat,
) -> Curve {
    best_curve(r, label, color, case, wind, y)
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for (d, int, ofc, pfc) in CASES {
        let mut p = Panel {
            title: format!("K Strehl, delay {d} frame(s) ({})", seeds_note(r)),
            x_label: "wind speed [m/s]".into(),
            y_label: "long-exposure K Strehl".into(),
            y_range: Some((0.6, 1.0)),
            ..Panel::default()
        };
        let strehl = |s: &PointSummary| s.long_strehl;
        let mut c = curve(
            r,
            "integrator, best gain of the scan",
            PALETTE[0],
            int,
            strehl,
        );
        c.dashed = true;
        p.curves.push(c);
        p.curves.push(curve(r, "OFC", PALETTE[1], ofc, strehl));
        p.curves.push(curve(r, "PFC", PALETTE[2], pfc, strehl));
        panels.push(p);
    }
    let mut gains = Panel {
        title: "gain over the integrator's best gain, paired by seed".into(),
        x_label: "wind speed [m/s]".into(),
        y_label: "K Strehl difference [points] (delay 1 dashed, 2 solid)".into(),
        legend_upper_left: true,
        ..Panel::default()
    };
    for (d, int, ofc, pfc) in CASES {
        for (k, (label, case)) in [("OFC", ofc), ("PFC", pfc)].into_iter().enumerate() {
            let mut c = Curve::new(format!("{label}, delay {d}"), PALETTE[k + 1]);
            for v in winds(r, case) {
                if let (Some(a), Some(b)) = (best_at(r, case, v), best_at(r, int, v))
                    && let Some(g) = gap(r, a, b)
                {
                    c.points.push((v, 100.0 * g.mean));
                    c.band.push((v, 100.0 * g.lo(), 100.0 * g.hi()));
                }
            }
            c.dashed = d == 1;
            gains.curves.push(c);
        }
    }
    gains.hlines.push(("no gain".into(), 0.0, PALETTE[0]));
    panels.push(gains);
    line_figure(
        &dir.join("ext-control-wind"),
        "Control in the Fourier domain against the wind (8 m, 40×40, magnitude 8, one frozen layer)",
        &panels,
        (600, 560),
    )
}

/// The largest distance (m/s, per axis) between an identified layer and the simulated one over
/// the PFC runs of `case`, and the runs without a layer.
fn identification(r: &ExperimentResult, case: &str) -> (f64, usize, usize) {
    let (mut worst, mut missing, mut runs) = (0.0f64, 0, 0);
    for s in r.summary.iter().filter(|s| s.case == case) {
        let (vx, vy) = velocity(s);
        for x in r.records_of(s.point) {
            runs += 1;
            let layers = x
                .output
                .control
                .as_ref()
                .map(|c| c.layers.as_slice())
                .unwrap_or(&[]);
            match layers.first() {
                Some(l) => worst = worst.max((l.0 - vx).abs().max((l.1 - vy).abs())),
                None => missing += 1,
            }
        }
    }
    (worst, missing, runs)
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (d, int, ofc, pfc) in CASES {
        let vs = winds(r, pfc);
        let gaps: Vec<(f64, Stat)> = vs
            .iter()
            .filter_map(|&v| {
                let (b, p) = (best_at(r, int, v)?, best_at(r, pfc, v)?);
                Some((v, gap(r, p, b)?))
            })
            .collect();
        if let (Some(first), Some(last)) = (gaps.first(), gaps.last()) {
            out.push((
                format!("fourier-control.md §6 E1, delay {d}: PFC's gain over the integrator's best single gain rises with the wind speed and is positive at the fastest wind."),
                gaps.iter()
                    .map(|(v, g)| format!("{v:.0} m/s {} points", signed_points(g)))
                    .collect::<Vec<_>>()
                    .join(", "),
                judge.verdict(last.1.mean > last.1.ci95 && last.1.mean > first.1.mean),
            ));
        }
        let ofc_gaps: Vec<(f64, Stat)> = winds(r, ofc)
            .iter()
            .filter_map(|&v| Some((v, gap(r, best_at(r, ofc, v)?, best_at(r, int, v)?)?)))
            .collect();
        if !ofc_gaps.is_empty() {
            out.push((
                format!("fourier-control.md §2, delay {d}: OFC does at least as well as the best single integrator gain of the scan (within the 95 % CI)."),
                ofc_gaps
                    .iter()
                    .map(|(v, g)| format!("{v:.0} m/s {} points", signed_points(g)))
                    .collect::<Vec<_>>()
                    .join(", "),
                judge.verdict(ofc_gaps.iter().all(|(_, g)| g.mean + g.ci95 >= 0.0)),
            ));
        }
        let (worst, missing, runs) = identification(r, pfc);
        out.push((
            format!("fourier-control.md §3, delay {d}: PFC's identification recovers the simulated layer's velocity within 0.5 m/s in every run (sign included)."),
            format!("{runs} runs: worst per-axis error {worst:.2} m/s, {missing} without a layer"),
            judge.verdict(missing == 0 && worst <= 0.5),
        ));
    }
    let fastest = winds(r, "pfc d2").last().copied();
    if let Some((b, p)) =
        fastest.and_then(|v| Some((best_at(r, "integrator d2", v)?, best_at(r, "pfc d2", v)?)))
    {
        // per seed: the residual variance of the integrator's best gain over PFC's
        let var = |s: &PointSummary| by_seed(r, s, |x| Some(x.output.residual_var_wfs_rad2));
        let (vb, vp) = (var(b), var(p));
        let ratios: Vec<f64> = vb
            .iter()
            .filter_map(|(k, x)| vp.get(k).map(|y| x / y))
            .collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
        out.push((
            "fourier-control.md §3 anchors: predictive control divides the residual variance by 2.3–3.5 (Nousiainen et al. 2024, SH XAO simulation) — here at the fastest wind, delay 2, seed by seed.".into(),
            format!(
                "{:.0} m/s, integrator at its best gain {:.2}: variance ÷ {} (mean {mean:.2})",
                wind(b),
                b.first.config.loop_.gain,
                ratios.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ")
            ),
            judge.verdict(!ratios.is_empty() && ratios.iter().all(|x| (2.3..=3.5).contains(x))),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | wind [m/s] | gain | K Strehl [%] | residual [nm] | layer found [m/s] | predicted modes | diverged runs |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (_, int, ofc, pfc) in CASES {
        for case in [int, ofc, pfc] {
            for p in sorted_points(r, case, wind) {
                let control = p.first.output.control.as_ref();
                let layer = control
                    .and_then(|c| c.layers.first())
                    .map_or("—".to_string(), |l| format!("({:.1}, {:.1})", l.0, l.1));
                let modes = control.map_or("—".to_string(), |c| {
                    format!("{} of {}", c.predicted_modes, c.controlled_modes)
                });
                let gain = gain_cell(p, case == int);
                let _ = writeln!(
                    s,
                    "| {case} | {:.0} | {gain} | {} | {:.1} ± {:.1} | {layer} | {modes} | {} |",
                    wind(p),
                    pct(&p.long_strehl),
                    p.residual_rms_nm.mean,
                    p.residual_rms_nm.ci95,
                    p.unconverged
                );
            }
        }
    }
    s.push_str(
        "\nThe layer found and the predicted modes are seed 0's. The residual includes the fitting \
         and aliasing errors of 40×40 lenslets (about 70 nm here), which no controller reduces: \
         the anchors' variance ratios are of systems and residuals where the temporal error \
         dominates (an extreme-AO simulation, a laboratory bench), so ours are smaller. The \
         controllers see the phase on the extended grid: a frozen layer seen through the pupil \
         is a rotation of each Fourier mode only approximately (the aperture mixes neighbouring \
         modes), and PFC keeps a predictor only in the modes where it beats OFC's integrator on \
         the telemetry.\n",
    );
    s
}
