//! The figure `run FILE` draws beside its tables, for any experiment: each point's long-exposure
//! K Strehl and residual rms with their 95 % intervals over the seeds (the Strehl's clipped to
//! [0, 1], the residual's at 0), one category per point, coloured by case, points whose loop did
//! not converge marked.

use super::plot::{PALETTE, Painter, category_chart, err, save};
use crate::experiment::Plan;
use crate::results::{PointSummary, Stat};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Longest category name drawn under the axis (the full labels are in the tables).
const LABEL_CHARS: usize = 28;
/// Width of one character of a category name, pixels (14 px sans-serif).
const LABEL_PX: f64 = 7.5;
/// The key of numbered categories: columns, and the height of one row in pixels.
const KEY_COLUMNS: usize = 2;
const KEY_ROW_PX: u32 = 20;

/// Writes `OUT/figures/<name>.png` and `.svg` of `plan`'s results, marking the points with a run
/// that did not converge ([`PointSummary::unconverged`]). Each point is named by the shortest
/// label that tells it apart ([`Plan::short_label`]: its case where the case has one point).
/// Returns the PNG's path.
pub fn draw(plan: &Plan, summary: &[PointSummary], out_dir: &Path) -> anyhow::Result<PathBuf> {
    let (name, description) = (&plan.name, &plan.description);
    let stem = out_dir.join("figures").join(name);
    let width = (360 + 90 * summary.len() as u32).clamp(700, 1600);
    let names: Vec<String> = summary
        .iter()
        .map(|s| short(&plan.short_label(s.point)))
        .collect();
    // Names that do not fit under their category are numbered, with a key below the charts.
    let per_category = (width as f64 - 100.0) / summary.len().max(1) as f64;
    let fits = names
        .iter()
        .all(|n| n.chars().count() as f64 * LABEL_PX <= per_category);
    let (names, key) = if fits {
        (names, Vec::new())
    } else {
        let key = summary
            .iter()
            .enumerate()
            .map(|(i, s)| format!("{}  {}", i + 1, plan.short_label(s.point)))
            .collect();
        ((1..=summary.len()).map(|i| i.to_string()).collect(), key)
    };
    let key_px = KEY_ROW_PX * key.len().div_ceil(KEY_COLUMNS) as u32;
    let fig = RunFigure {
        title: if description.is_empty() {
            name.to_string()
        } else {
            format!("{name}: {description}")
        },
        names,
        key,
        key_px,
        summary,
    };
    save(&stem, (2 * width, 620 + key_px), &fig)?;
    Ok(stem.with_extension("png"))
}

struct RunFigure<'a> {
    title: String,
    names: Vec<String>,
    /// `n  label` of each numbered category (empty when the names fit under the axis).
    key: Vec<String>,
    key_px: u32,
    summary: &'a [PointSummary],
}

/// A label cut to [`LABEL_CHARS`] characters.
fn short(label: &str) -> String {
    if label.chars().count() <= LABEL_CHARS {
        return label.to_string();
    }
    let cut: String = label.chars().take(LABEL_CHARS - 1).collect();
    format!("{cut}…")
}

impl Painter for RunFigure<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, ("sans-serif", 22)).map_err(err)?;
        let (w, h) = root.dim_in_pixel();
        let (charts, key) = root.split_vertically(h - self.key_px);
        let rows = self.key.len().div_ceil(KEY_COLUMNS).max(1);
        for (i, line) in self.key.iter().enumerate() {
            let (col, row) = (i / rows, i % rows);
            let at = (
                80 + (col as u32 * w / KEY_COLUMNS as u32) as i32,
                (row as u32 * KEY_ROW_PX) as i32,
            );
            key.draw(&Text::new(line.as_str(), at, ("sans-serif", 15)))
                .map_err(err)?;
        }
        let (left, right) = charts.split_horizontally(w / 2);
        let names: Vec<&str> = self.names.iter().map(String::as_str).collect();
        let mut cases: Vec<&str> = Vec::new();
        for s in self.summary {
            if !cases.contains(&s.case.as_str()) {
                cases.push(&s.case);
            }
        }
        let color = |s: &PointSummary| {
            let k = cases.iter().position(|c| *c == s.case).unwrap_or(0);
            PALETTE[k % PALETTE.len()]
        };
        let strehl = |s: &PointSummary| clipped(&s.long_strehl, 0.0, 1.0);
        let nm_top = self
            .summary
            .iter()
            .map(|s| clipped(&s.residual_rms_nm, 0.0, f64::INFINITY).2)
            .filter(|v| v.is_finite())
            .fold(1.0f64, f64::max);
        // Microns once a runaway loop puts the axis in the tens of thousands of nm.
        let (scale, unit) = if nm_top > 5000.0 {
            (1e-3, "µm")
        } else {
            (1.0, "nm")
        };
        let rms = |s: &PointSummary| {
            let (lo, mean, hi) = clipped(&s.residual_rms_nm, 0.0, f64::INFINITY);
            (lo * scale, mean * scale, hi * scale)
        };
        let rms_top = nm_top * scale;
        let rms_desc = format!("residual rms over the exposure [{unit}] (95 % interval)");
        for (area, pick, y, desc) in [
            (
                &left,
                &strehl as &dyn Fn(&PointSummary) -> (f64, f64, f64),
                0.0..1.0,
                "long-exposure K Strehl (95 % interval, clipped to [0, 1])",
            ),
            (&right, &rms, 0.0..rms_top * 1.1, rms_desc.as_str()),
        ] {
            let mut chart = category_chart(area, "", &names, y.clone(), desc)?;
            for (i, s) in self.summary.iter().enumerate() {
                let (lo, mean, hi) = pick(s);
                let (x, c) = (i as f64, color(s));
                chart
                    .draw_series([ErrorBar::new_vertical(
                        x,
                        lo,
                        mean,
                        hi.min(y.end),
                        c.filled(),
                        10,
                    )])
                    .map_err(err)?;
                chart
                    .draw_series([Circle::new((x, mean.min(y.end)), 5, c.filled())])
                    .map_err(err)?;
                if s.unconverged > 0 {
                    chart
                        .draw_series([Text::new(
                            "not converged",
                            (x - 0.3, y.end * 0.96),
                            ("sans-serif", 13).into_font().color(&RED),
                        )])
                        .map_err(err)?;
                }
            }
        }
        Ok(())
    }
}

/// `(low, mean, high)` of a statistic's 95 % interval, clipped to `[min, max]`.
fn clipped(s: &Stat, min: f64, max: f64) -> (f64, f64, f64) {
    let c = |v: f64| {
        if v.is_finite() {
            v.clamp(min, max)
        } else {
            min
        }
    };
    (c(s.lo()), c(s.mean), c(s.hi()))
}
