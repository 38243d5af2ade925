//! Beyond the paper (issue 35, P2): the pyramid's measured transfer function
//! (`experiments/ext-pyramid-tf.toml`, [`crate::probe::pyramid_tf`]) against the reconstructor's
//! three response models — a grid of panels, one row per modulation radius, one column per line
//! of the frequency plane.

mod claims;

use super::plot::{Curve, PALETTE, Painter, Panel, draw_panel, err, save};
use super::{Figure, Outcome, Source};
use crate::experiment_file;
use crate::probe::ProbeResult;
use crate::probe::pyramid_tf::run;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-tf");

/// The lines of the frequency plane, as the probe names them, and their axis labels.
const LINES: [(&str, &str); 3] = [
    ("axis", "ν_x [cycles/pupil], ν_y = 0"),
    ("diagonal", "ν_x = ν_y [cycles/pupil]"),
    ("cross", "ν_x [cycles/pupil], ν_y = 6"),
];

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-tf",
    title: "ext-pyramid-tf — the pyramid's transfer function, measured, against its three models",
    what: "40×40 pyramid, R 0–10: |TF_x| by push–pull pokes on the axis, the diagonal and ν_y = 6 vs the 2-D closed form, OOMAO's 1-D filter and the gradient",
    file: FILE.0,
    text: FILE.1,
    source: Source::Probe(run),
    cases: &[],
    images: &["ext-pyramid-tf.png"],
    numbers: &[],
    draw,
    claims: claims::claims,
    notes: claims::notes,
};

/// Row indices of `(R, line)`, in the probe's order of frequency.
pub(crate) fn rows(p: &ProbeResult, r: f64, line: &str) -> Vec<usize> {
    let (Some(rs), Some(lines)) = (p.numbers("modulation_lambda_over_d"), p.texts("line")) else {
        return Vec::new();
    };
    (0..p.len())
        .filter(|&i| rs[i] == r && lines[i] == line)
        .collect()
}

/// The nominal radii, in the probe's order.
pub(crate) fn radii(p: &ProbeResult) -> Vec<f64> {
    p.distinct_numbers("modulation_lambda_over_d")
}

/// Column `name` of the probe (empty if absent).
pub(crate) fn col<'a>(p: &'a ProbeResult, name: &str) -> &'a [f64] {
    p.numbers(name).unwrap_or(&[])
}

fn panel(p: &ProbeResult, r: f64, line: (&str, &str)) -> Panel {
    let idx = rows(p, r, line.0);
    let x = col(p, "nu_x");
    let curve = |label: &str, color, column: &str, dashed: bool, markers: bool| {
        let mut c = Curve::new(label, color);
        c.points = idx.iter().map(|&i| (x[i], col(p, column)[i])).collect();
        c.dashed = dashed;
        c.markers = markers;
        c
    };
    let eta = idx.first().map_or(f64::NAN, |&i| col(p, "eta")[i]);
    let mut panel = Panel {
        title: format!("R = {r} λ/D, {} (η {eta:.3})", line.0),
        x_label: line.1.into(),
        y_label: "|TF_x| [signal per rad]".into(),
        y_range: Some((0.0, 1.7)),
        ..Panel::default()
    };
    panel
        .curves
        .push(curve("measured (pokes)", PALETTE[0], "tf_x", false, true));
    panel.curves.push(curve(
        "2-D closed form",
        PALETTE[1],
        "closed_form_x",
        false,
        false,
    ));
    panel
        .curves
        .push(curve("OOMAO 1-D", PALETTE[2], "oomao_1d_x", true, false));
    if r > 0.0 {
        let mut g = curve("gradient", PALETTE[3], "gradient_x", true, false);
        g.points.retain(|q| q.1 <= 1.7);
        panel.curves.push(g);
        let x_max = idx.last().map_or(0.0, |&i| x[i]);
        // The closed form's kinks on this line: ν_x = R, and |ν| = R off the axis.
        if r < x_max {
            panel.vlines.push(("ν_x = R".into(), r));
        }
        let ny = idx.first().map_or(0.0, |&i| col(p, "nu_y")[i]);
        let circle = match line.0 {
            "diagonal" => Some(r / 2f64.sqrt()),
            "cross" if r > ny => Some((r * r - ny * ny).sqrt()),
            _ => None,
        };
        if let Some(c) = circle.filter(|c| *c < x_max) {
            panel.vlines.push(("|ν| = R".into(), c));
        }
    }
    panel
}

/// Panels in a grid of `columns`.
pub(crate) struct Grid<'a>(pub(crate) &'a str, pub(crate) &'a [Panel], pub(crate) usize);

impl Painter for Grid<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.0, ("sans-serif", 26)).map_err(err)?;
        let rows = self.1.len().div_ceil(self.2);
        for (a, p) in root.split_evenly((rows, self.2)).iter().zip(self.1) {
            draw_panel(a, p)?;
        }
        Ok(())
    }
}

fn draw(o: &Outcome, dir: &Path) -> anyhow::Result<()> {
    let p = o
        .probe()
        .ok_or_else(|| anyhow::anyhow!("ext-pyramid-tf needs its probe's result"))?;
    let radii = radii(p);
    let panels: Vec<Panel> = radii
        .iter()
        .flat_map(|&r| LINES.iter().map(move |&l| (r, l)))
        .map(|(r, l)| panel(p, r, l))
        .collect();
    let n = p.numbers("nu_x").map_or(0, |_| radii.len()) as u32;
    save(
        &dir.join("ext-pyramid-tf"),
        (3 * 560, n * 330 + 40),
        &Grid(
            "Pyramid transfer function |TF_x|: measured by push–pull pokes (interior pixels) vs the three models",
            &panels,
            3,
        ),
    )
}
