//! Beyond the paper (issue 35, item 4): the pyramid's optical gains around residual phases,
//! measured by pokes and predicted from the modulation camera (`experiments/ext-pyramid-og.toml`,
//! [`crate::probe::pyramid_og`]), beside reference `pyramid.md` §4's table.

use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source};
use crate::experiment_file;
use crate::probe::ProbeResult;
use crate::probe::pyramid_og::{CLOSED_LOOP_LABEL, run};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-og");

/// pyramid.md §4 (OOPAO-equivalent pyramid, 40×40, R 3, four screens): measured OG_x per residual
/// at (0.5,0), (3,0), (5,0), (10,0), (15,0), (5,5), (10,10).
const REFERENCE_NU: [(f64, f64); 7] = [
    (0.5, 0.0),
    (3.0, 0.0),
    (5.0, 0.0),
    (10.0, 0.0),
    (15.0, 0.0),
    (5.0, 5.0),
    (10.0, 10.0),
];
const REFERENCE: [(&str, [f64; 7]); 5] = [
    ("0.3 fit", [0.918, 0.916, 0.919, 0.928, 0.935, 0.929, 0.947]),
    (
        "0.44 fit",
        [0.836, 0.831, 0.838, 0.856, 0.870, 0.859, 0.895],
    ),
    (
        "0.44 fit + 0.35 in-band",
        [0.758, 0.750, 0.763, 0.805, 0.844, 0.799, 0.861],
    ),
    ("0.8 fit", [0.561, 0.550, 0.566, 0.612, 0.650, 0.616, 0.700]),
    (
        "0.8 fit + 0.6 in-band",
        [0.434, 0.417, 0.443, 0.525, 0.604, 0.511, 0.638],
    ),
];

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-og",
    title: "ext-pyramid-og — the pyramid's optical gains around residual phases: measured, predicted, and the reference's table",
    what: "40×40 pyramid R 3: OG(ν) by push–pull pokes around five residuals vs the convolutive prediction from the modulation camera",
    file: FILE.0,
    text: FILE.1,
    source: Source::Probe(run),
    cases: &[],
    images: &["ext-pyramid-og.png"],
    numbers: &[],
    draw,
    claims,
    notes,
};

/// One row of the probe: `(residual, σ, ν, measured, convolutive)`.
type OgRow = (String, f64, (f64, f64), f64, f64);

fn rows(p: &ProbeResult) -> Vec<OgRow> {
    let (Some(l), Some(s), Some(x), Some(y), Some(m), Some(c)) = (
        p.texts("residual"),
        p.numbers("sigma_rad"),
        p.numbers("nu_x"),
        p.numbers("nu_y"),
        p.numbers("og_measured"),
        p.numbers("og_convolutive"),
    ) else {
        return Vec::new();
    };
    (0..p.len())
        .map(|i| (l[i].clone(), s[i], (x[i], y[i]), m[i], c[i]))
        .collect()
}

fn draw(o: &Outcome, dir: &Path) -> anyhow::Result<()> {
    let p = o
        .probe()
        .ok_or_else(|| anyhow::anyhow!("ext-pyramid-og needs its probe's result"))?;
    let rows = rows(p);
    // Each residual with its σ, in the probe's order.
    let labels: Vec<(String, f64)> = p
        .distinct_texts("residual")
        .into_iter()
        .filter_map(|l| rows.iter().find(|r| r.0 == l).map(|r| (l.clone(), r.1)))
        .collect();
    let closed = |l: &str| l.starts_with(CLOSED_LOOP_LABEL);
    let panel = |diagonal: bool, loop_residuals: bool| {
        let mut panel = Panel {
            title: format!(
                "{}{}",
                if loop_residuals {
                    "the closed loop's residuals, "
                } else {
                    "synthetic residuals, "
                },
                if diagonal {
                    "diagonal ν_x = ν_y"
                } else {
                    "axis ν_y = 0"
                }
            ),
            x_label: if diagonal {
                "ν_x = ν_y [cycles/pupil]"
            } else {
                "ν_x [cycles/pupil]"
            }
            .into(),
            y_label: "optical gain |TF_sky| / |TF_calib|".into(),
            y_range: Some((0.0, 1.05)),
            ..Panel::default()
        };
        for (k, (label, sigma)) in labels
            .iter()
            .filter(|(l, _)| closed(l) == loop_residuals)
            .enumerate()
        {
            let color = PALETTE[(k + if loop_residuals { 5 } else { 0 }) % PALETTE.len()];
            let pick: Vec<_> = rows
                .iter()
                .filter(|r| r.0 == *label && (r.2.1 > 0.0) == diagonal)
                .collect();
            let mut m = Curve::new(format!("σ {sigma:.2} rad ({label})"), color);
            m.points = pick.iter().map(|r| (r.2.0, r.3)).collect();
            let mut c = Curve::new(String::new(), color);
            c.points = pick.iter().map(|r| (r.2.0, r.4)).collect();
            c.dashed = true;
            c.markers = false;
            panel.curves.push(m);
            panel.curves.push(c);
            panel
                .hlines
                .push((String::new(), (-sigma * sigma).exp(), color));
        }
        panel
    };
    line_figure(
        &dir.join("ext-pyramid-og"),
        "Pyramid optical gains (40×40, R 3 λ/D) around residuals of rms σ — solid: measured by pokes; dashed: modulation camera; thin: e^(−σ²)",
        &[panel(false, false), panel(true, false), panel(false, true)],
        (760, 640),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(p) = o.probe() else {
        return Vec::new();
    };
    let rows = rows(p);
    let mut out = Vec::new();
    // The fit-only rows are defined alike here and in the reference; its in-band part's spectrum
    // is not stated, so those rows are shown, not judged.
    let mut devs = Vec::new();
    let mut in_band = Vec::new();
    for (label, values) in REFERENCE {
        for (nu, want) in REFERENCE_NU.iter().zip(values) {
            for r in rows
                .iter()
                .filter(|r| r.2 == *nu && r.0.replace("white ", "") == label)
            {
                if label.contains("in-band") {
                    in_band.push(format!(
                        "{} at ({}, {}): {:.3} vs {want:.3}",
                        r.0, nu.0, nu.1, r.3
                    ));
                } else {
                    devs.push(r.3 / want - 1.0);
                }
            }
        }
    }
    if !devs.is_empty() {
        let worst = devs
            .iter()
            .copied()
            .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
        let mean = devs.iter().sum::<f64>() / devs.len() as f64;
        out.push((
            "Issue 35 item 4: pyramid.md §4's optical-gain table (OOPAO-equivalent pyramid, pokes around residual screens) reproduced within ~5 % — its fitting-error residuals (0.30, 0.44, 0.80 rad).".into(),
            format!("{} entries: mean ours/reference − 1 {:+.1} %, worst {:+.1} % (our own screens)", devs.len(), 100.0 * mean, 100.0 * worst),
            judge.verdict(worst.abs() <= 0.05),
        ));
    }
    if let Some(first) = in_band.first() {
        let low: Vec<&String> = in_band.iter().filter(|t| t.contains("(0.5, 0)")).collect();
        out.push((
            "pyramid.md §4's residuals with an in-band part: their gains depend on that part's spectrum, which the reference does not state.".into(),
            format!(
                "at (0.5, 0): {}",
                if low.is_empty() { first.clone() } else { low.iter().map(|t| t.as_str()).collect::<Vec<_>>().join("; ") }
            ),
            "not judged (spectrum open)".into(),
        ));
    }
    let ratio: Vec<f64> = rows.iter().map(|r| r.4 / r.3 - 1.0).collect();
    if !ratio.is_empty() {
        let (lo, hi) = ratio
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        out.push((
            "pyramid.md §4: the convolutive model (the modulation camera's image, OOPAO GainSensingCamera's principle) predicts the measured gains, 1–3 % high.".into(),
            format!("convolutive / measured − 1 over {} rows: {:+.1} % to {:+.1} %", ratio.len(), 100.0 * lo, 100.0 * hi),
            judge.verdict(lo >= -0.05 && hi <= 0.05),
        ));
    }
    let in_loop: Vec<&OgRow> = rows
        .iter()
        .filter(|r| r.0.starts_with(CLOSED_LOOP_LABEL))
        .collect();
    if !in_loop.is_empty() {
        let ratio: Vec<f64> = in_loop.iter().map(|r| r.4 / r.3 - 1.0).collect();
        let (lo, hi) = ratio
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let low: Vec<String> = in_loop
            .iter()
            .filter(|r| r.2 == (0.5, 0.0))
            .map(|r| {
                format!(
                    "{} (σ {:.2} rad): {:.3} measured, {:.3} predicted",
                    r.0, r.1, r.3, r.4
                )
            })
            .collect();
        out.push((
            "Issue 35 item 4 in closed loop: around the loop's own residuals (ext-pyramid-og-loop, g 0.5, magnitude 8 and 12) the pokes measure the optical gains the modulation camera predicts, within 5 %.".into(),
            format!(
                "convolutive / measured − 1 over {} rows: {:+.1} % to {:+.1} %; at (0.5, 0): {}",
                ratio.len(),
                100.0 * lo,
                100.0 * hi,
                low.join("; ")
            ),
            judge.verdict(lo >= -0.05 && hi <= 0.05),
        ));
    }
    let low: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.2 == (0.5, 0.0))
        .map(|r| (r.1, r.3 - (-r.1 * r.1).exp()))
        .collect();
    if !low.is_empty() {
        let text = low
            .iter()
            .map(|(s, d)| format!("σ {s:.2}: {d:+.3}"))
            .collect::<Vec<_>>()
            .join(", ");
        out.push((
            "pyramid.md §4 rule of thumb: at low ν, OG ≈ e^(−σ²) + 0.01…0.06 (halo light adds to the normaliser but gives no signal).".into(),
            format!("OG(0.5, 0) − e^(−σ²): {text}"),
            judge.verdict(low.iter().all(|(_, d)| (0.0..=0.08).contains(d))),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(p) = o.probe() else {
        return String::new();
    };
    let mut s = String::from(
        "\nMeasured OG_x (convolutive prediction; pyramid.md §4's measurement) per residual:\n\n| residual | σ [rad] | e^(−σ²) | ν | measured | convolutive | reference |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows(p) {
        let reference = REFERENCE
            .iter()
            .find(|(l, _)| *l == r.0)
            .and_then(|(_, v)| {
                REFERENCE_NU
                    .iter()
                    .position(|nu| *nu == r.2)
                    .map(|i| format!("{:.3}", v[i]))
            })
            .unwrap_or_else(|| "—".into());
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.3} | ({}, {}) | {:.3} | {:.3} | {reference} |",
            r.0,
            r.1,
            (-r.1 * r.1).exp(),
            r.2.0,
            r.2.1,
            r.3,
            r.4
        );
    }
    s
}
