//! Paper Fig. 5: turbulent and residual phase PSDs in open loop — no extension, Hudgin, Gerchberg
//! 3 iterations, Gerchberg 3 iterations + periodic condition (window 3 for the extensions).

use super::common::{mean_band, mean_band_curve, seeds_note};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, no_notes};
use crate::experiment_file;
use crate::results::ExperimentResult;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("fig-ol-psd");

/// The band around the waffle frequency `1/2d` (m⁻¹) where the paper sees the periodic
/// condition's error (`d` = 0.2 m: 2.5 m⁻¹).
const WAFFLE_BAND_PER_M: (f64, f64) = (2.2, 2.6);

pub const FIGURE: Figure = Figure {
    id: "fig-ol-psd",
    title: "Fig. 5 — open-loop PSDs",
    what: "open-loop turbulent and residual PSDs",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["none", "hudgin", "gerchberg 3", "gerchberg 3 + periodic"],
    images: &["fig-ol-psd.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "fig-ol-psd")?, dir),
    claims,
    notes: no_notes,
};

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let d = r.plan.points[0].resolved.pitch_m;
    let mut p = Panel {
        title: format!("window n = 3 for the extensions ({})", seeds_note(r)),
        x_label: "spatial frequency [m⁻¹]".into(),
        y_label: format!(
            "PSD [rad² m² at {:.2} µm]",
            r.plan.points[0].resolved.wfs_wavelength_m() * 1e6
        ),
        log_x: true,
        log_y: true,
        ..Panel::default()
    };
    let turb: Vec<&Vec<(f64, f64)>> = r
        .records
        .iter()
        .filter(|x| x.point == 0)
        .map(|x| &x.output.psd_turbulence)
        .collect();
    let (pts, _) = mean_band(&turb);
    let mut c = Curve::new("turbulence", PALETTE[6]);
    c.points = pts;
    c.markers = false;
    p.curves.push(c);
    for (i, s) in r.summary.iter().enumerate() {
        let recs: Vec<&Vec<(f64, f64)>> = r
            .records_of(s.point)
            .iter()
            .map(|x| &x.output.psd_residual)
            .collect();
        p.curves.push(mean_band_curve(
            format!("residual: {} (SR {:.3})", s.case, s.long_strehl.mean),
            PALETTE[i % 6],
            &recs,
        ));
    }
    p.vlines.push((
        format!("waffle frequency 1/2d = {:.1} m⁻¹", 0.5 / d),
        0.5 / d,
    ));
    line_figure(
        &dir.join("fig-ol-psd"),
        "Open loop: turbulent and residual phase PSDs",
        &[p],
        (1100, 700),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let band = |case: &str| -> Option<f64> {
        let s = r.summary.iter().find(|s| s.case == case)?;
        let recs = r.records_of(s.point);
        let v: Vec<f64> = recs
            .iter()
            .map(|x| {
                x.output
                    .psd_residual
                    .iter()
                    .filter(|(f, _)| (WAFFLE_BAND_PER_M.0..=WAFFLE_BAND_PER_M.1).contains(f))
                    .map(|(_, w)| w)
                    .sum::<f64>()
            })
            .collect();
        Some(v.iter().sum::<f64>() / v.len() as f64)
    };
    let (Some(p), Some(np)) = (band("gerchberg 3 + periodic"), band("gerchberg 3")) else {
        return Vec::new();
    };
    let d = r.plan.points[0].resolved.pitch_m;
    let verdict = if judge.quick || p > 1.05 * np {
        judge.verdict(true)
    } else if p > np {
        "**marginal** (< 5 % excess)".to_string()
    } else {
        judge.verdict(false)
    };
    vec![(
        format!(
            "The periodic condition adds error near the waffle frequency 1/2d = {:.1} m⁻¹.",
            0.5 / d
        ),
        format!(
            "residual PSD summed over {}–{} m⁻¹: Gerchberg 3 + periodic / Gerchberg 3 = {:.3}",
            WAFFLE_BAND_PER_M.0,
            WAFFLE_BAND_PER_M.1,
            p / np
        ),
        verdict,
    )]
}
