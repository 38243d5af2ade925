//! Drawing pieces the figures share: curves with 95 % bands from point summaries, flat reference
//! curves, seed-mean series, and the Strehl- and noise-versus-iteration layouts of the paper's
//! Figs. 4, 6, 7 and 8.

use super::plot::{Curve, PALETTE, Panel, line_figure};
use crate::experiment::JobRecord;
use crate::metrics::budget::{Budget, ls_aliasing_variance};
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::collections::BTreeMap;
use std::path::Path;

/// A quantity of each seed of a point (seeds where `f` gives none are left out).
pub fn by_seed(
    r: &ExperimentResult,
    p: &PointSummary,
    f: impl Fn(&JobRecord) -> Option<f64>,
) -> BTreeMap<u64, f64> {
    r.records_of(p.point)
        .into_iter()
        .filter_map(|x| f(x).map(|v| (x.seed, v)))
        .collect()
}

/// Long-exposure K Strehl of each seed of a point.
pub fn strehl_by_seed(r: &ExperimentResult, p: &PointSummary) -> BTreeMap<u64, f64> {
    by_seed(r, p, |x| Some(x.output.long_strehl))
}

/// `a − b` over the seeds both have (paired: points of one stream share each seed's draws).
pub fn paired_difference(a: &BTreeMap<u64, f64>, b: &BTreeMap<u64, f64>) -> Option<Stat> {
    let v: Vec<f64> = a
        .iter()
        .filter_map(|(k, x)| b.get(k).map(|y| x - y))
        .collect();
    (!v.is_empty()).then(|| Stat::of(&v))
}

/// A Strehl difference in signed points with its 95 % CI, `+0.19 ± 0.09`.
pub fn signed_points(s: &Stat) -> String {
    format!("{:+.2} ± {:.2}", 100.0 * s.mean, 100.0 * s.ci95)
}

/// A curve over Gerchberg iterations from summaries and a statistic of each.
pub fn stat_curve(
    label: &str,
    color: plotters::style::RGBColor,
    pts: &[&PointSummary],
    f: impl Fn(&PointSummary) -> Option<Stat>,
) -> Curve {
    let mut c = Curve::new(label, color);
    for s in pts {
        if let Some(st) = f(s) {
            let x = s.iterations() as f64;
            c.points.push((x, st.mean));
            c.band.push((x, st.lo(), st.hi()));
        }
    }
    c
}

/// A flat reference curve (method without iterations) across `0..=max_it`.
pub fn flat_curve(label: &str, color: plotters::style::RGBColor, st: Stat, max_it: f64) -> Curve {
    let mut c = Curve::new(format!("{label} ({:.3} ± {:.3})", st.mean, st.ci95), color);
    c.points = vec![(0.0, st.mean), (max_it, st.mean)];
    c.band = vec![(0.0, st.lo(), st.hi()), (max_it, st.lo(), st.hi())];
    c.dashed = true;
    c.markers = false;
    c
}

/// `K Strehl [%] | residual rms [nm]` cells of a table row, mean ± 95 % CI.
pub fn strehl_rms_cells(p: &PointSummary) -> String {
    format!(
        "{:.2} ± {:.2} | {:.1} ± {:.1}",
        100.0 * p.long_strehl.mean,
        100.0 * p.long_strehl.ci95,
        p.residual_rms_nm.mean,
        p.residual_rms_nm.ci95
    )
}

/// `"6 of 10 runs not converged"` for a point whose closed loops did not all converge
/// ([`crate::health::health`]); `None` when they did.
pub fn unconverged_note(p: &PointSummary) -> Option<String> {
    (p.unconverged > 0).then(|| {
        format!(
            "{} of {} runs not converged",
            p.unconverged, p.long_strehl.n
        )
    })
}

pub fn seeds_note(r: &ExperimentResult) -> String {
    format!("mean of {} seeds, 95 % CI", r.n_seeds())
}

/// The analytic reference of a Strehl figure at `window`: the budget of the Gerchberg 2
/// iterations point without the periodic condition (its η enters the closed-loop noise term; the
/// open-loop budget is the same at every point).
pub fn reference_budget(r: &ExperimentResult, window: usize) -> Option<Budget> {
    let gn = r.select("gerchberg", Some(window), Some(false));
    gn.iter()
        .find(|s| s.iterations() == 2)
        .or(gn.first())
        .and_then(|s| s.budget)
}

/// Maréchal K Strehl of a budget at the run's wavelengths.
pub fn budget_strehl(r: &ExperimentResult, b: &Budget) -> f64 {
    let c = &r.plan.points[0].resolved;
    b.strehl(c.wfs_wavelength_m(), c.science_wavelength_m())
}

/// The Gerchberg points of window `w` with and without the periodic condition, and the largest
/// iteration count among them (the x extent of the flat reference lines; 10 if there are none).
fn gerchberg_series(
    r: &ExperimentResult,
    w: usize,
) -> (Vec<&PointSummary>, Vec<&PointSummary>, f64) {
    let gp = r.select("gerchberg", Some(w), Some(true));
    let gn = r.select("gerchberg", Some(w), Some(false));
    let max_it = gp
        .iter()
        .chain(&gn)
        .map(|s| s.iterations())
        .max()
        .unwrap_or(10) as f64;
    (gp, gn, max_it)
}

/// Strehl-vs-iteration figure (open or closed loop), one panel per window.
pub fn strehl_vs_iteration(r: &ExperimentResult, stem: &Path, title: &str) -> anyhow::Result<()> {
    let none = r.select("none", None, None).first().copied();
    let none_p = r.select("none + periodic", None, None).first().copied();
    let what = if r.closed_loop() {
        "fitting+aliasing+servo+noise"
    } else {
        "fitting+aliasing"
    };
    let mut panels = Vec::new();
    for w in [3usize, 6] {
        let (gp, gn, max_it) = gerchberg_series(r, w);
        let mut p = Panel {
            title: format!("window n = {w} ({})", seeds_note(r)),
            x_label: "Gerchberg iterations".into(),
            y_label: "K-band Strehl (long exposure)".into(),
            ..Panel::default()
        };
        p.curves
            .push(stat_curve("Gerchberg + periodic", PALETTE[0], &gp, |s| {
                Some(s.long_strehl)
            }));
        p.curves
            .push(stat_curve("Gerchberg, no periodic", PALETTE[1], &gn, |s| {
                Some(s.long_strehl)
            }));
        if let Some(h) = r.select("hudgin", Some(w), None).first() {
            p.curves.push(flat_curve(
                "Hudgin extension",
                PALETTE[2],
                h.long_strehl,
                max_it,
            ));
        }
        for (s, name, color) in [
            (none, "no extension, no window", PALETTE[3]),
            (none_p, "no window, periodic condition", PALETTE[4]),
        ] {
            if let Some(s) = s {
                let health = unconverged_note(s).map_or(String::new(), |n| format!(", {n}"));
                let label = format!("{name}{health}");
                p.curves
                    .push(flat_curve(&label, color, s.long_strehl, max_it));
            }
        }
        // Zoom on the extensions; the no-extension reference is off-scale when far below (its value is in the legend).
        let lo = p
            .curves
            .iter()
            .take(3)
            .flat_map(|c| c.points.iter().map(|q| q.1))
            .fold(1.0f64, f64::min);
        let y0 = (lo - 0.03).max(0.0);
        p.y_range = Some((y0, 1.0));
        for c in p.curves.iter_mut().skip(3) {
            if c.points.iter().all(|q| q.1 < y0) {
                c.points.clear();
                c.band.clear();
                c.label.push_str(" — below the axis");
            }
        }
        if let Some(b) = reference_budget(r, w) {
            let sr = budget_strehl(r, &b);
            p.hlines
                .push((format!("Maréchal, {what}: {sr:.3}"), sr, PALETTE[6]));
        }
        panels.push(p);
    }
    line_figure(stem, title, &panels, (760, 560))
}

/// The least-squares aliasing sum ([`ls_aliasing_variance`]) of the sensor and system of `point`.
pub fn sensor_aliasing(r: &ExperimentResult, point: usize) -> f64 {
    let p = &r.plan.points[point];
    ls_aliasing_variance(
        p.config.wfs.kind.forward_model(&p.config.wfs).as_ref(),
        &p.config.atmosphere,
        p.resolved.pitch_m,
        p.config.wfs.n_lenslets,
        p.resolved.wfs_wavelength_m(),
        p.config.wfs.pixels_per_lenslet,
    )
}

/// The analytic reference line of a Strehl figure, as a sentence for the README.
pub fn budget_note(r: &ExperimentResult) -> String {
    let Some(b) = reference_budget(r, 3) else {
        return String::new();
    };
    let p = &r.plan.points[0];
    let own = Budget {
        aliasing: sensor_aliasing(r, 0),
        ..b
    };
    format!(
        "\nAnalytic reference (Maréchal, window 3): fitting {:.3}, aliasing {:.3}, servo {:.3}, noise {:.3} rad² at {:.2} µm → K-band Strehl {:.3}. The aliasing line `0.073 (d/r0)^{{5/3}}` is that of a full-lenslet average gradient; with the least-squares aliasing of this sensor's own `d − d/P` slope model ({:.3} rad², see `ext-budget`) the same budget gives {:.3}.\n",
        b.fitting,
        b.aliasing,
        b.servo,
        b.noise,
        p.resolved.wfs_wavelength_m() * 1e6,
        budget_strehl(r, &b),
        own.aliasing,
        budget_strehl(r, &own)
    )
}

/// Noise-propagation-vs-iteration figure: the exact open-loop η, or the closed-loop propagation
/// measured through the loop; one panel per window.
pub fn noise_vs_iteration(r: &ExperimentResult, stem: &Path, title: &str) -> anyhow::Result<()> {
    let closed = r.closed_loop();
    let mut panels = Vec::new();
    for w in [3usize, 6] {
        let (gp, gn, max_it) = gerchberg_series(r, w);
        let exact = |s: &PointSummary| s.eta.map(Stat::exact);
        let hudgin = r.select("hudgin", Some(w), None);
        let mut p = Panel {
            x_label: "Gerchberg iterations".into(),
            ..Panel::default()
        };
        if closed {
            p.title = format!("window n = {w} ({})", seeds_note(r));
            p.y_label = "noise propagation through the loop".into();
            p.curves.push(stat_curve(
                "Gerchberg + periodic (loop)",
                PALETTE[0],
                &gp,
                |s| s.eta_loop,
            ));
            p.curves.push(stat_curve(
                "Gerchberg, no periodic (loop)",
                PALETTE[1],
                &gn,
                |s| s.eta_loop,
            ));
            if let Some(st) = hudgin.first().and_then(|h| h.eta_loop) {
                p.curves.push(flat_curve(
                    "Hudgin extension (loop)",
                    PALETTE[2],
                    st,
                    max_it,
                ));
            }
        } else {
            p.title = format!("window n = {w} (exact, impulse responses)");
            p.y_label = "noise-propagation coefficient η".into();
            p.curves
                .push(stat_curve("Gerchberg + periodic", PALETTE[0], &gp, exact));
            p.curves
                .push(stat_curve("Gerchberg, no periodic", PALETTE[1], &gn, exact));
            if let Some(st) = hudgin.first().and_then(|h| exact(h)) {
                p.curves
                    .push(flat_curve("Hudgin extension", PALETTE[2], st, max_it));
            }
        }
        panels.push(p);
    }
    line_figure(stem, title, &panels, (760, 560))
}

/// Mean points and `(x, low, high)` band of a set of series.
pub type MeanBand = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// The curve of [`mean_band`] of `series` (mean and 95 % band over seeds), without markers.
pub fn mean_band_curve(
    label: impl Into<String>,
    color: plotters::style::RGBColor,
    series: &[&Vec<(f64, f64)>],
) -> Curve {
    let mut c = Curve::new(label, color);
    (c.points, c.band) = mean_band(series);
    c.markers = false;
    c
}

/// Mean and 95 % band over seeds of a per-frequency series.
pub fn mean_band(series: &[&Vec<(f64, f64)>]) -> MeanBand {
    let n = series[0].len();
    let mut pts = Vec::with_capacity(n);
    let mut band = Vec::with_capacity(n);
    for k in 0..n {
        let v: Vec<f64> = series.iter().map(|s| s[k].1).collect();
        let st = Stat::of(&v);
        pts.push((series[0][k].0, st.mean));
        band.push((series[0][k].0, st.lo().max(st.mean * 0.05), st.hi()));
    }
    (pts, band)
}

/// The column `name` of a committed comma-separated table (a peer's measurements: header line,
/// then one row per run; blank lines skipped), one cell per row.
pub fn csv_column<'a>(text: &'a str, name: &str) -> Result<Vec<&'a str>, String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("empty file")?;
    let k = header
        .split(',')
        .position(|h| h == name)
        .ok_or(format!("no column {name}"))?;
    lines
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            l.split(',')
                .nth(k)
                .ok_or(format!("line {}: no {name}", i + 2))
        })
        .collect()
}

/// [`csv_column`] read as numbers.
pub fn csv_numbers(text: &str, name: &str) -> Result<Vec<f64>, String> {
    csv_column(text, name)?
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.parse::<f64>()
                .map_err(|_| format!("line {}: {name} {v:?} is not a number", i + 2))
        })
        .collect()
}
