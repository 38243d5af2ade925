//! Paper Fig. 1: the x slopes of one open-loop frame — original (zero padded), Hudgin-extended and
//! Gerchberg-extended (3 iterations), before the periodic condition.

use super::plot::{Heat, heat_figure};
use super::{Figure, Source, expect_experiment, no_claims, no_notes};
use crate::experiment_file;
use crate::results::ExperimentResult;
use ndarray::Array2;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("fig-extended-slopes");

pub const FIGURE: Figure = Figure {
    id: "fig-extended-slopes",
    title: "Fig. 1 — extended slopes",
    what: "original x slopes, Hudgin-extended, Gerchberg 3 iterations",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["original", "hudgin", "gerchberg"],
    images: &["fig-extended-slopes.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "fig-extended-slopes")?, dir),
    claims: no_claims,
    notes: no_notes,
};

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut maps = Vec::new();
    let mut lim = 0.0f64;
    let mut window = 0;
    for s in &r.summary {
        let rec = r.records_of(s.point)[0];
        let snap = rec
            .output
            .snapshot
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("no slope snapshot in {}", s.label))?;
        let n = snap.grid_n;
        let d = r.plan.points[s.point].resolved.pitch_m;
        window = s.window();
        let img = Array2::from_shape_vec((n, n), snap.extended_x_rad.clone())?;
        lim = lim.max(
            snap.measured_x_rad
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs())),
        );
        let half = n as f64 * d / 2.0;
        let title = match s.case.as_str() {
            "original" => "original x slopes (zero padded)".to_string(),
            "hudgin" => "Hudgin extension".to_string(),
            _ => format!("Gerchberg, {} iterations", s.iterations()),
        };
        maps.push(Heat {
            title,
            image: img,
            extent: (-half, half, -half, half),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
        });
    }
    heat_figure(
        &dir.join("fig-extended-slopes"),
        &format!(
            "x slopes before/without the periodic condition (window n = {window}, one open-loop frame)"
        ),
        &maps,
        -lim,
        lim,
        "x slope [rad across d]",
        520,
    )
}
