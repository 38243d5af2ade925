//! Paper Fig. 10: closed-loop long-exposure K PSFs (Hudgin extension vs Gerchberg 2 iterations)
//! over the corrected region, and their azimuthal contrast profiles.

use super::common::{mean_band_curve, seeds_note};
use super::plot::{Heat, PALETTE, Panel, heat_figure, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, no_notes};
use crate::experiment_file;
use crate::results::ExperimentResult;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("fig-cl-psf");

/// The separations (λ/D) where the paper sees Gerchberg's better contrast.
const CONTRAST_BAND: (f64, f64) = (10.0, 20.0);

pub const FIGURE: Figure = Figure {
    id: "fig-cl-psf",
    title: "Fig. 10 — closed-loop PSFs and contrast",
    what: "long-exposure PSFs and contrast profiles",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["hudgin", "gerchberg 2"],
    images: &["fig-cl-psf.png", "fig-cl-psf-profile.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "fig-cl-psf")?, dir),
    claims,
    notes: no_notes,
};

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let pad = r.records[0].config.science.psf_pad;
    let nl = r.records[0].config.wfs.n_lenslets as f64;
    let ctrl = nl / 2.0; // control radius λ/(2d) = (D/2d) λ/D
    let mut maps = Vec::new();
    let mut prof = Panel {
        title: seeds_note(r),
        x_label: "angular separation [λ/D]".into(),
        y_label: "azimuthal mean intensity / diffraction-limited peak".into(),
        log_y: true,
        ..Panel::default()
    };
    for (i, s) in r.summary.iter().enumerate() {
        let Some(psf) = r.mean_psf(s.point) else {
            continue;
        };
        let n = psf.nrows();
        let half = (ctrl * pad as f64).round() as usize;
        let c = n / 2;
        let crop = psf
            .slice(ndarray::s![c - half..c + half, c - half..c + half])
            .mapv(|v| v.max(1e-7).log10());
        let e = 0.5 / pad as f64;
        maps.push(Heat {
            title: format!(
                "{} (SR {:.3} ± {:.3})",
                s.case, s.long_strehl.mean, s.long_strehl.ci95
            ),
            image: crop,
            extent: (-ctrl - e, ctrl - e, -ctrl - e, ctrl - e),
            x_label: "x [λ/D]".into(),
            y_label: "y [λ/D]".into(),
        });
        let per_seed = r.contrast_profiles(s.point, CONTRAST_BAND.1);
        let refs: Vec<&Vec<(f64, f64)>> = per_seed.iter().collect();
        prof.curves
            .push(mean_band_curve(s.case.clone(), PALETTE[i % 6], &refs));
    }
    heat_figure(
        &dir.join("fig-cl-psf"),
        "Closed loop: long-exposure K PSFs, corrected region (log10, same scale)",
        &maps,
        -6.0,
        0.0,
        "log10 I / I_DL peak",
        620,
    )?;
    line_figure(
        &dir.join("fig-cl-psf-profile"),
        "Closed loop: azimuthal contrast profiles",
        &[prof],
        (1000, 640),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let band = |case: &str| -> Option<f64> {
        let s = r.summary.iter().find(|s| s.case == case)?;
        let p = r.contrast_profile(s.point, CONTRAST_BAND.1)?;
        let v: Vec<f64> = p
            .iter()
            .filter(|(x, _)| (CONTRAST_BAND.0..=CONTRAST_BAND.1).contains(x))
            .map(|x| x.1)
            .collect();
        Some(v.iter().sum::<f64>() / v.len() as f64)
    };
    let (Some(h), Some(g)) = (band("hudgin"), band("gerchberg 2")) else {
        return Vec::new();
    };
    let (a, b) = CONTRAST_BAND;
    vec![(
        format!("Gerchberg gives better contrast at {a}–{b} λ/D."),
        format!(
            "mean intensity over {a}–{b} λ/D (DL peak = 1): Hudgin {h:.2e}, Gerchberg {g:.2e} (ratio {:.2})",
            g / h
        ),
        judge.verdict(g < h),
    )]
}
