//! Beyond the paper (issue 11, E3): segmented ELT-like pupils (`experiments/ext-elt.toml`) — the
//! paper's §5 expectation that Gerchberg extends the slopes "between the segments", on ELT-mini
//! (the ELT geometry at 8 m, 40×40) with spiders of 0, 0.1 and 0.2 m and on the 39 m ELT at
//! 80×80; the residual's petal pistons over the loop, and the shadow-filling maps.

use super::common::{
    by_seed, flat_curve, paired_difference, seeds_note, stat_curve, strehl_by_seed,
};
use super::plot::{Curve, Heat, PALETTE, Panel, heat_figure, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment::build::pupil_and_lenslets;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat, exposure_petal_rms_nm};
use ndarray::Array2;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-elt");

const CASES: [&str; 17] = [
    "elt-mini 0.0 | closed | gerchberg",
    "elt-mini 0.0 | closed | hudgin",
    "elt-mini 0.0 | closed | edge",
    "elt-mini 0.0 | open | gerchberg",
    "elt-mini 0.0 | open | hudgin",
    "elt-mini 0.0 | open | edge",
    "elt-mini 0.1 | closed | gerchberg",
    "elt-mini 0.1 | closed | hudgin",
    "elt-mini 0.1 | closed | edge",
    "elt-mini 0.2 | closed | gerchberg",
    "elt-mini 0.2 | closed | hudgin",
    "elt-mini 0.2 | closed | edge",
    "elt-mini 0.2 | open | gerchberg",
    "elt-mini 0.2 | open | hudgin",
    "elt-mini 0.2 | open | edge",
    "elt 0.0 | closed | gerchberg",
    "elt 0.4 | closed | gerchberg",
];

/// ELT-mini spider widths, m, as written in the case labels.
const MINI_WIDTHS: [&str; 3] = ["0.0", "0.1", "0.2"];
/// ELT spider widths, m.
const ELT_WIDTHS: [&str; 2] = ["0.0", "0.4"];

/// A K-Strehl loss below this many points counts as "small" in the claims (our threshold: the
/// size of the paper's own gains between methods, 1–1.5 points).
const SMALL_LOSS_POINTS: f64 = 1.0;

pub const FIGURE: Figure = Figure {
    id: "ext-elt",
    title: "ext-elt — segmented ELT-like pupils: ELT-mini and the 39 m ELT",
    what: "ELT-mini (8 m, spiders 0/0.1/0.2 m) and the 39 m ELT at 80×80: K Strehl vs Gerchberg iterations, petal drift, filled spider shadows",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-elt.png", "ext-elt-slopes.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "ext-elt")?;
        draw_strehl(r, &dir.join("ext-elt"))?;
        draw_slopes(r, &dir.join("ext-elt-slopes"))
    },
    claims,
    notes,
};

fn label(pupil: &str, width: &str, mode: &str, method: &str) -> String {
    format!("{pupil} {width} | {mode} | {method}")
}

fn gerchberg<'a>(
    r: &'a ExperimentResult,
    case: &str,
    iterations: usize,
) -> Option<&'a PointSummary> {
    r.pick(case, Some(3), Some(true), Some(iterations))
}

fn single<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    r.select(case, None, None).into_iter().next()
}

/// Mean over seeds of a point's per-frame petal rms (nm), frames of the whole run.
pub(super) fn petal_series(r: &ExperimentResult, p: &PointSummary) -> Vec<(f64, f64)> {
    let recs = r.records_of(p.point);
    let n = recs
        .iter()
        .map(|x| x.output.petal_rms_nm.len())
        .min()
        .unwrap_or(0);
    (0..n)
        .map(|k| {
            let m = recs.iter().map(|x| x.output.petal_rms_nm[k]).sum::<f64>() / recs.len() as f64;
            (k as f64, m)
        })
        .collect()
}

fn draw_strehl(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let y_label = "K-band Strehl (long exposure)";
    let strehl_panel = |title: String| Panel {
        title,
        x_label: "Gerchberg iterations".into(),
        y_label: y_label.into(),
        ..Panel::default()
    };
    let mut panels = Vec::new();
    for mode in ["closed", "open"] {
        let mut p = strehl_panel(format!("ELT-mini (8 m, 40×40), {mode} loop"));
        for (k, w) in MINI_WIDTHS.iter().enumerate() {
            let case = label("elt-mini", w, mode, "gerchberg");
            let pts = r.select(&case, Some(3), Some(true));
            if !pts.is_empty() {
                p.curves.push(stat_curve(
                    &format!("Gerchberg + periodic, spiders {w} m"),
                    PALETTE[k],
                    &pts,
                    |s| Some(s.long_strehl),
                ));
            }
        }
        for (k, method) in ["hudgin", "edge"].iter().enumerate() {
            for (j, w) in ["0.0", "0.2"].iter().enumerate() {
                if let Some(s) = single(r, &label("elt-mini", w, mode, method)) {
                    let mut c = flat_curve(
                        &format!("{method}, spiders {w} m"),
                        PALETTE[3 + 2 * k + j],
                        s.long_strehl,
                        10.0,
                    );
                    c.band.clear();
                    p.curves.push(c);
                }
            }
        }
        let lo = p
            .curves
            .iter()
            .flat_map(|c| c.points.iter().filter(|q| q.0 >= 2.0).map(|q| q.1))
            .fold(1.0f64, f64::min);
        // Room below the curves for the legend.
        let span = 0.97 - lo;
        p.y_range = Some(((lo - 0.6 * span).max(0.0), 0.97));
        panels.push(p);
    }
    let mut p = strehl_panel("ELT (39 m, 80×80), closed loop".into());
    for (k, w) in ELT_WIDTHS.iter().enumerate() {
        let pts = r.select(&label("elt", w, "closed", "gerchberg"), Some(3), Some(true));
        p.curves.push(stat_curve(
            &format!("Gerchberg + periodic, spiders {w} m"),
            PALETTE[k],
            &pts,
            |s| Some(s.long_strehl),
        ));
    }
    p.x_range = Some((0.0, 11.0));
    p.legend_upper_left = false;
    panels.push(p);
    let mut p = Panel {
        title: "Petal piston rms, closed loop, Gerchberg 2 it".into(),
        x_label: "frame".into(),
        y_label: "rms_k P_k [nm]".into(),
        legend_upper_left: true,
        ..Panel::default()
    };
    let series = MINI_WIDTHS
        .iter()
        .map(|w| ("elt-mini", *w))
        .chain(ELT_WIDTHS.iter().map(|w| ("elt", *w)));
    for (k, (pupil, w)) in series.enumerate() {
        if let Some(s) = gerchberg(r, &label(pupil, w, "closed", "gerchberg"), 2) {
            let mut c = Curve::new(format!("{pupil}, spiders {w} m"), PALETTE[k]);
            c.points = petal_series(r, s);
            c.markers = false;
            c.dashed = pupil == "elt";
            p.curves.push(c);
        }
    }
    // The warm-up's first frames (the uncorrected turbulence) would flatten the converged loop.
    let top = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().filter(|q| q.0 >= 10.0).map(|q| q.1))
        .fold(0.0f64, f64::max);
    p.y_range = Some((0.0, 1.5 * top.max(1.0)));
    panels.push(p);
    line_figure(
        stem,
        &format!(
            "Segmented pupils: K Strehl vs Gerchberg iterations and the residual's petal pistons ({})",
            seeds_note(r)
        ),
        &panels,
        (560, 520),
    )
}

/// The first exposed frame's x slopes on ELT-mini with 0.2 m spiders (open loop): measured (zero
/// in the spider shadows and the central hole), and extended by each method.
fn draw_slopes(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let mut maps = Vec::new();
    let mut lim = 0.0f64;
    let picks: [(&str, Option<usize>, &str); 4] = [
        ("gerchberg", Some(0), "measured (zero padded)"),
        ("hudgin", None, "Hudgin extension"),
        ("edge", None, "edge correction"),
        ("gerchberg", Some(10), "Gerchberg, 10 iterations"),
    ];
    for (method, its, title) in picks {
        let case = label("elt-mini", "0.2", "open", method);
        let s = match its {
            Some(i) => gerchberg(r, &case, i),
            None => single(r, &case),
        };
        let Some(s) = s else { continue };
        let Some(snap) = r.records_of(s.point)[0].output.snapshot.as_ref() else {
            continue;
        };
        let n = snap.grid_n;
        let img = if its == Some(0) {
            // The measured slopes in the grid (the 0-iteration extension adds nothing but the
            // periodic condition's last row and column, which the map would show as an edge).
            let (nl, w) = (snap.n_lenslets, (n - snap.n_lenslets) / 2);
            let mut a = Array2::zeros((n, n));
            for m in 0..nl {
                for q in 0..nl {
                    a[[m + w, q + w]] = snap.measured_x_rad[m * nl + q];
                }
            }
            a
        } else {
            Array2::from_shape_vec((n, n), snap.extended_x_rad.clone())?
        };
        lim = lim.max(
            snap.measured_x_rad
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs())),
        );
        let half = n as f64 * r.plan.points[s.point].resolved.pitch_m / 2.0;
        maps.push(Heat {
            title: title.into(),
            image: img,
            extent: (-half, half, -half, half),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
        });
    }
    if maps.is_empty() {
        anyhow::bail!("ext-elt: no slope snapshots in the open-loop ELT-mini cases");
    }
    heat_figure(
        stem,
        "ELT-mini, 0.2 m spiders: x slopes of one open-loop frame, measured and extended (window n = 3, periodic condition)",
        &maps,
        -lim,
        lim,
        "x slope [rad across d]",
        440,
    )
}

fn pts(s: &Stat) -> String {
    format!("{:.2} ± {:.2}", 100.0 * s.mean, 100.0 * s.ci95)
}

/// Strehl lost to the spiders (no spiders − spiders), points per seed, at one Gerchberg point.
fn spider_loss(r: &ExperimentResult, pupil: &str, w: &str, mode: &str, its: usize) -> Option<Stat> {
    let a = gerchberg(r, &label(pupil, "0.0", mode, "gerchberg"), its)?;
    let b = gerchberg(r, &label(pupil, w, mode, "gerchberg"), its)?;
    paired_difference(&strehl_by_seed(r, a), &strehl_by_seed(r, b))
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut text = Vec::new();
    let mut small = true;
    for (pupil, w, mode, its) in [
        ("elt-mini", "0.2", "open", 10),
        ("elt-mini", "0.2", "closed", 2),
        ("elt-mini", "0.1", "closed", 2),
        ("elt", "0.4", "closed", 2),
    ] {
        if let Some(l) = spider_loss(r, pupil, w, mode, its) {
            small &= 100.0 * l.hi() < SMALL_LOSS_POINTS;
            text.push(format!(
                "{pupil} {w} m, {mode} loop, {its} it: {} points",
                pts(&l)
            ));
        }
    }
    if !text.is_empty() {
        out.push((
            format!("Paper §5: Gerchberg \"extend[s] the slope data between the segments\" — for continuous turbulence the Strehl lost to the spider shadows should be small (here: the upper 95 % bound below {SMALL_LOSS_POINTS} K-Strehl point, against the same segmented pupil without spiders)."),
            format!("Strehl lost to the spiders, paired by seed: {}", text.join("; ")),
            judge.verdict(small),
        ));
    }
    // Petal drift: the residual's petal pistons with spiders against without (paired), and their
    // growth over the exposure.
    let mut text = Vec::new();
    let mut drift = true;
    for (pupil, w) in [("elt-mini", "0.2"), ("elt", "0.4")] {
        let (Some(a), Some(b)) = (
            gerchberg(r, &label(pupil, w, "closed", "gerchberg"), 2),
            gerchberg(r, &label(pupil, "0.0", "closed", "gerchberg"), 2),
        ) else {
            continue;
        };
        let Some(d) = paired_difference(
            &by_seed(r, a, exposure_petal_rms_nm),
            &by_seed(r, b, exposure_petal_rms_nm),
        ) else {
            continue;
        };
        drift &= d.lo() > 0.0;
        let series = petal_series(r, a);
        let w0 = a.first.config.loop_.warmup_frames;
        let third = (series.len().saturating_sub(w0)) / 3;
        let mean = |s: &[(f64, f64)]| s.iter().map(|p| p.1).sum::<f64>() / s.len().max(1) as f64;
        let (early, late) = (
            mean(&series[w0..w0 + third]),
            mean(&series[series.len() - third..]),
        );
        text.push(format!(
            "{pupil} {w} m: petal rms {:.1} ± {:.1} nm above the spider-free pupil; first third of the exposure {early:.0} nm, last third {late:.0} nm",
            d.mean, d.ci95
        ));
    }
    if !text.is_empty() {
        out.push((
            "Petal modes are not measured where no valid lenslet sees two petals (spiders ≥ one lenslet, reference §2.3): the integrator then accumulates the reconstructor's errors in them, so the residual's petal pistons should exceed the spider-free pupil's (reference §3.6, E8: \"drift unless filtered or slaved\").".into(),
            text.join("; "),
            judge.verdict(drift),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let mut counts = Vec::new();
    for (pupil, w) in MINI_WIDTHS
        .iter()
        .map(|w| ("elt-mini", *w))
        .chain(ELT_WIDTHS.iter().map(|w| ("elt", *w)))
    {
        let prefix = format!("{pupil} {w} |");
        if let Some(p) = r.plan.points.iter().find(|p| p.case.starts_with(&prefix))
            && let Ok((_, l)) = pupil_and_lenslets(p)
        {
            counts.push(format!("{pupil} {w} m: {}", l.n_valid()));
        }
    }
    let _ = writeln!(
        s,
        "\nValid lenslets: {}. Long-exposure K Strehl and the residual's petal-piston rms (six petals), mean ± 95 % CI over {} seeds:\n",
        counts.join(", "),
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| case | Gerchberg it | K Strehl [%] | petal rms [nm] |\n|---|---|---|---|"
    );
    for sm in &r.summary {
        let petal = sm
            .petal_rms_nm
            .map_or("—".into(), |p| format!("{:.1} ± {:.1}", p.mean, p.ci95));
        let its = if sm.first.config.reconstructor.extension.name() == "gerchberg" {
            sm.iterations().to_string()
        } else {
            "—".into()
        };
        let _ = writeln!(
            s,
            "| {} | {its} | {} | {petal} |",
            sm.case.replace(" | ", ", "),
            pts(&sm.long_strehl)
        );
    }
    s
}
