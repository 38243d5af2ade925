//! Beyond the paper (issue 36, fourier-control.md §6 E2): the integrator's best gain, OFC and PFC
//! against the guide star's magnitude, and OFC's gain per mode (`experiments/ext-control-magnitude.toml`).

use super::common::{seeds_note, signed_points};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::scan::{self, gain_cell, gap, sorted_points, values};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-control-magnitude");

const INT: &str = "integrator";
const OFC: &str = "ofc";
const PFC: &str = "pfc";

pub const FIGURE: Figure = Figure {
    id: "ext-control-magnitude",
    title: "ext-control-magnitude — control in the Fourier domain against the guide star: the best integrator gain, OFC's gain per mode and PFC",
    what: "paper's 8 m, 40×40 loop and three-layer atmosphere (geometric SH with the diffractive SH's noise), delay 2 frames, magnitude 8–14: K Strehl of the integrator's best gain, OFC and PFC, and OFC's gains against the spatial frequency",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[INT, OFC, PFC],
    images: &["ext-control-magnitude.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-control-magnitude")?, dir),
    claims,
    notes,
};

fn magnitude(s: &PointSummary) -> f64 {
    s.first.config.source.magnitude
}

fn magnitudes(r: &ExperimentResult) -> Vec<f64> {
    values(r, INT, magnitude)
}

fn best_at<'a>(r: &'a ExperimentResult, case: &str, m: f64) -> Option<&'a PointSummary> {
    scan::best_at(r, case, magnitude, m)
}

/// OFC's gain averaged over the seeds' last estimates and over rings of `|k|` (cycles per pupil of
/// the lenslet array, one per ring), piston left out.
fn gain_profile(r: &ExperimentResult, p: &PointSummary) -> Vec<(f64, f64)> {
    let mut sums: Vec<(f64, usize)> = Vec::new();
    for x in r.records_of(p.point) {
        let Some(c) = &x.output.control else { continue };
        let n = c.grid_n;
        let scale = x.config.wfs.n_lenslets as f64 / n as f64;
        for ky in 0..n {
            for kx in 0..n {
                let fy = ky.min(n - ky) as f64;
                let fx = kx.min(n - kx) as f64;
                let ring = ((fx * fx + fy * fy).sqrt() * scale).round() as usize;
                if ring == 0 {
                    continue;
                }
                if sums.len() <= ring {
                    sums.resize(ring + 1, (0.0, 0));
                }
                sums[ring].0 += c.gain_map[ky * n + kx];
                sums[ring].1 += 1;
            }
        }
    }
    sums.iter()
        .enumerate()
        .filter(|(_, s)| s.1 > 0)
        .map(|(k, s)| (k as f64, s.0 / s.1 as f64))
        .collect()
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut strehl = Panel {
        title: format!("K Strehl, delay 2 frames ({})", seeds_note(r)),
        x_label: "guide-star magnitude".into(),
        y_label: "long-exposure K Strehl".into(),
        y_range: Some((0.0, 1.0)),
        ..Panel::default()
    };
    strehl.curves = scan::controller_curves(r, [INT, OFC, PFC], magnitude);
    let mut gains = Panel {
        title: "OFC's gain per mode (mean over rings of |k| and seeds)".into(),
        x_label: "|k| [cycles per pupil]".into(),
        y_label: "integrator gain of the mode".into(),
        ..Panel::default()
    };
    for (k, m) in magnitudes(r).into_iter().enumerate() {
        if let Some(p) = best_at(r, OFC, m) {
            let mut c = Curve::new(format!("magnitude {m:.0}"), PALETTE[k % PALETTE.len()]);
            c.points = gain_profile(r, p);
            gains.curves.push(c);
        }
    }
    line_figure(
        &dir.join("ext-control-magnitude"),
        "Control in the Fourier domain against the guide star (8 m, 40×40, three layers, delay 2)",
        &[strehl, gains],
        (600, 560),
    )
}

/// The mean of a profile's gains up to ring `k_max`.
fn mean_gain(profile: &[(f64, f64)], k_max: f64) -> f64 {
    let v: Vec<f64> = profile
        .iter()
        .filter(|p| p.0 <= k_max)
        .map(|p| p.1)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let ms = magnitudes(r);
    let profiles: Vec<(f64, Vec<(f64, f64)>)> = ms
        .iter()
        .filter_map(|&m| Some((m, gain_profile(r, best_at(r, OFC, m)?))))
        .collect();
    if let (Some(bright), Some(faint)) = (profiles.first(), profiles.last()) {
        let (gb, gf) = (mean_gain(&bright.1, 10.0), mean_gain(&faint.1, 10.0));
        out.push((
            "fourier-control.md §6 E2: OFC's gains fall as the guide star gets fainter (the noise floor rises against the atmosphere's power).".into(),
            profiles
                .iter()
                .map(|(m, p)| format!("magnitude {m:.0}: mean gain {:.3} (|k| ≤ 10)", mean_gain(p, 10.0)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(gf < gb),
        ));
    }
    for (case, label) in [(OFC, "OFC"), (PFC, "PFC")] {
        let gaps: Vec<(f64, Stat)> = ms
            .iter()
            .filter_map(|&m| Some((m, gap(r, best_at(r, case, m)?, best_at(r, INT, m)?)?)))
            .collect();
        if !gaps.is_empty() {
            out.push((
                format!("fourier-control.md §2–3: {label} does at least as well as the integrator's best single gain at every magnitude (within the 95 % CI)."),
                gaps.iter()
                    .map(|(m, g)| format!("magnitude {m:.0} {} points", signed_points(g)))
                    .collect::<Vec<_>>()
                    .join(", "),
                judge.verdict(gaps.iter().all(|(_, g)| g.mean + g.ci95 >= 0.0)),
            ));
        }
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | magnitude | gain | K Strehl [%] | residual [nm] | layers found (seed 0) [m/s] | diverged runs |\n|---|---|---|---|---|---|---|\n",
    );
    for case in [INT, OFC, PFC] {
        for p in sorted_points(r, case, magnitude) {
            let layers = p
                .first
                .output
                .control
                .as_ref()
                .map_or("—".to_string(), |c| {
                    c.layers
                        .iter()
                        .map(|l| format!("({:.1}, {:.1})", l.0, l.1))
                        .collect::<Vec<_>>()
                        .join(" ")
                });
            let gain = gain_cell(p, case == INT);
            let _ = writeln!(
                s,
                "| {case} | {:.0} | {gain} | {} | {:.1} ± {:.1} | {layers} | {} |",
                magnitude(p),
                pct(&p.long_strehl),
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95,
                p.unconverged
            );
        }
    }
    s.push_str(
        "\nThe simulated layers move at (5, 0), (7.1, 7.1) and (−20, 0) m/s with 70, 25 and 5 % of \
         the turbulence. OFC's gains are the last estimate of each run (every 512 frames from \
         frame 2048).\n",
    );
    s
}
