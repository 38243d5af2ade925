//! Beyond the paper (issue 12, first part of E5): the paper's closed loop with a Gaussian-
//! influence deformable mirror fitted by least squares (`experiments/ext-dm.toml`) against its
//! ideal (no-DM) corrector on the same seeds, versus the coupling.

use super::common::{
    mean_band_curve, paired_difference, seeds_note, signed_points, strehl_by_seed,
};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::atmosphere::PhaseScreen;
use crate::correct::dm::{Dm, DmFit, ValidActuators, fitting_residual_variance, transfer};
use crate::experiment::JobRecord;
use crate::experiment::build::pupil_and_lenslets;
use crate::experiment::spec::CorrectorSpec;
use crate::experiment_file;
use crate::random::stream_rng;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;
use std::sync::OnceLock;

const FILE: (&str, &str) = experiment_file!("ext-dm");

const RECONSTRUCTORS: [&str; 2] = ["gerchberg 2", "hudgin"];
/// The projections (§3.5 of the reference) as the case labels name them, with their legend.
const PROJECTIONS: [(&str, &str); 3] = [
    ("DM", "(d) least-squares fit of the pupil estimate"),
    (
        "DM fourier-ls",
        "(c) least-squares fit in the Fourier domain",
    ),
    ("DM deconvolution", "(b) deconvolution by Hd(f)"),
];
const CASES: [&str; 8] = [
    "gerchberg 2 | no DM",
    "gerchberg 2 | DM",
    "gerchberg 2 | DM deconvolution",
    "gerchberg 2 | DM fourier-ls",
    "hudgin | no DM",
    "hudgin | DM",
    "hudgin | DM deconvolution",
    "hudgin | DM fourier-ls",
];

pub const FIGURE: Figure = Figure {
    id: "ext-dm",
    title: "ext-dm — the closed loop with a deformable mirror, against the paper's ideal corrector",
    what: "closed-loop K Strehl with a Gaussian-influence DM (projections (b), (c), (d)) vs coupling, Gerchberg 2 it and Hudgin, against the no-DM loop",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-dm.png", "ext-dm-psd.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "ext-dm")?;
        draw(r, &dir.join("ext-dm"))?;
        draw_psd(r, &dir.join("ext-dm-psd"))
    },
    claims,
    notes,
};

/// The DM coupling of a point (`None` without a DM).
pub(super) fn coupling(s: &PointSummary) -> Option<f64> {
    match s.first.config.corrector {
        CorrectorSpec::Dm { coupling, .. } => Some(coupling),
        _ => None,
    }
}

/// The DM points of a reconstructor and projection by coupling.
fn dm_points<'a>(
    r: &'a ExperimentResult,
    recon: &str,
    projection: &str,
) -> Vec<(f64, &'a PointSummary)> {
    let mut v: Vec<(f64, &PointSummary)> = r
        .select(&format!("{recon} | {projection}"), None, None)
        .into_iter()
        .filter_map(|s| Some((coupling(s)?, s)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn no_dm<'a>(r: &'a ExperimentResult, recon: &str) -> Option<&'a PointSummary> {
    r.select(&format!("{recon} | no DM"), None, None)
        .into_iter()
        .next()
}

/// DM − no DM, K Strehl per seed (paired: the same turbulence and noise draws).
fn gain(r: &ExperimentResult, dm: &PointSummary, ideal: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, dm), &strehl_by_seed(r, ideal))
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for recon in RECONSTRUCTORS {
        let mut p = Panel {
            title: format!("{recon}, window 3 + periodic condition ({})", seeds_note(r)),
            x_label: "DM coupling c (influence at one pitch)".into(),
            y_label: "K-band Strehl (long exposure)".into(),
            ..Panel::default()
        };
        for (k, (projection, legend)) in PROJECTIONS.iter().enumerate() {
            let mut c = Curve::new(*legend, PALETTE[k]);
            for (x, s) in dm_points(r, recon, projection) {
                c.points.push((x, s.long_strehl.mean));
                c.band.push((x, s.long_strehl.lo(), s.long_strehl.hi()));
            }
            p.curves.push(c);
        }
        if let Some(s) = no_dm(r, recon) {
            let st = s.long_strehl;
            let mut flat = Curve::new(
                format!("no DM — the paper's loop ({:.3} ± {:.3})", st.mean, st.ci95),
                PALETTE[6],
            );
            flat.points = vec![(0.1, st.mean), (0.55, st.mean)];
            flat.band = vec![(0.1, st.lo(), st.hi()), (0.55, st.lo(), st.hi())];
            flat.dashed = true;
            flat.markers = false;
            p.curves.push(flat);
        }
        // Zoom on the converged loops; a diverging one leaves the axis.
        let lo = p
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|q| q.1))
            .filter(|v| *v > 0.85)
            .fold(1.0f64, f64::min);
        p.y_range = Some(((lo - 0.01).max(0.0), 0.965));
        p.x_range = Some((0.1, 0.55));
        panels.push(p);
    }
    line_figure(
        stem,
        "A Gaussian-influence DM in the paper's closed loop (1345 actuators), three projections",
        &panels,
        (760, 560),
    )
}

/// The reference's least-squares fitting error `a_F` of a DM of coupling c (its §3.5 table: true
/// von Kármán phase, LS fit (d), 480-px pupil, r0 0.15 m, L0 30 m).
const REFERENCE_A_F: [(f64, f64); 4] = [(0.15, 0.284), (0.2, 0.248), (0.35, 0.233), (0.5, 0.227)];
/// Phase screens the fitting error is measured on (each four times the pupil, low orders in).
const FITTING_SCREENS: u64 = 4;

/// `a_F = σ²_fit/(d/r0)^{5/3}` measured on this experiment's pupil and DM (corner rule) for each
/// coupling of the reference's table: the LS fit of von Kármán screens (r0 and L0 of the run),
/// the pupil the centre of each. Computed once per process (a few seconds).
fn fitting_errors(r: &ExperimentResult) -> &'static [(f64, f64, f64)] {
    static MEMO: OnceLock<Vec<(f64, f64, f64)>> = OnceLock::new();
    MEMO.get_or_init(|| {
        let p = &r.plan.points[0];
        let Ok((pupil, lenslets)) = pupil_and_lenslets(p) else {
            return Vec::new();
        };
        let (npx, d) = (pupil.nrows(), p.resolved.pitch_m);
        let atm = &p.config.atmosphere;
        let (r0, l0) = (atm.r0_m, atm.outer_scale_m);
        let screens: Vec<_> = (0..FITTING_SCREENS)
            .map(|seed| {
                let mut rng = stream_rng("ext-dm", "fitting-error", seed);
                let s =
                    PhaseScreen::von_karman(4 * npx, p.resolved.pixel_m, r0, l0, false, &mut rng);
                let o = 3 * npx / 2;
                s.phase_rad
                    .slice(ndarray::s![o..o + npx, o..o + npx])
                    .to_owned()
            })
            .collect();
        REFERENCE_A_F
            .iter()
            .filter_map(|&(c, reference)| {
                let dm = Dm::fried(
                    &lenslets.valid,
                    lenslets.samples_per_lenslet,
                    d,
                    c,
                    ValidActuators::Corners,
                )
                .ok()?;
                let fit = DmFit::new(&dm, &pupil, 1e-6).ok()?;
                let var: f64 = screens
                    .iter()
                    .map(|ph| fitting_residual_variance(&dm, &fit, &pupil, ph))
                    .sum::<f64>()
                    / screens.len() as f64;
                Some((c, var / (d / r0).powf(5.0 / 3.0), reference))
            })
            .collect()
    })
}

/// Mean over seeds of a point's radially averaged PSD (`f` of the record's series).
fn psd_curve(
    r: &ExperimentResult,
    s: &PointSummary,
    label: String,
    color: plotters::style::RGBColor,
    f: fn(&JobRecord) -> &Vec<(f64, f64)>,
) -> Option<Curve> {
    let recs: Vec<&Vec<(f64, f64)>> = r
        .records_of(s.point)
        .into_iter()
        .map(f)
        .filter(|v| !v.is_empty())
        .collect();
    (!recs.is_empty()).then(|| mean_band_curve(label, color, &recs))
}

fn residual(x: &JobRecord) -> &Vec<(f64, f64)> {
    &x.output.psd_residual
}

/// Residual PSDs of each reconstructor: the LS DM vs coupling, and the three projections at
/// c = 0.35, against the no-DM loop and the turbulence.
fn draw_psd(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let d = r.plan.points[0].resolved.pitch_m;
    let lambda_um = r.plan.points[0].resolved.wfs_wavelength_m() * 1e6;
    let panel = |title: String| Panel {
        title,
        x_label: "spatial frequency [m⁻¹]".into(),
        y_label: format!("closed-loop residual PSD [rad² m² at {lambda_um:.2} µm]"),
        log_x: true,
        log_y: true,
        vlines: vec![(format!("1/2d = {:.1} m⁻¹", 0.5 / d), 0.5 / d)],
        // Headroom above the turbulence for the legend, clear of the curves' tails.
        y_range: Some((1e-5, 1e6)),
        legend_upper_left: true,
        ..Panel::default()
    };
    let mut panels = Vec::new();
    for recon in RECONSTRUCTORS {
        let mut by_c = panel(format!("{recon}: (d) least-squares DM vs coupling"));
        let mut by_p = panel(format!("{recon}, c = 0.35: the projections"));
        if let Some(ideal) = no_dm(r, recon) {
            let turb = psd_curve(r, ideal, "turbulence".into(), PALETTE[7], |x| {
                &x.output.psd_turbulence
            });
            let none = psd_curve(
                r,
                ideal,
                "no DM (the paper's loop)".into(),
                PALETTE[6],
                residual,
            )
            .map(|mut c| {
                c.dashed = true;
                c
            });
            for p in [&mut by_c, &mut by_p] {
                p.curves.extend(turb.clone());
                p.curves.extend(none.clone());
            }
        }
        for (k, (c, s)) in dm_points(r, recon, PROJECTIONS[0].0)
            .into_iter()
            .enumerate()
        {
            by_c.curves
                .extend(psd_curve(r, s, format!("DM c = {c}"), PALETTE[k], residual));
        }
        for (k, (projection, legend)) in PROJECTIONS.iter().enumerate() {
            if let Some((_, s)) = dm_points(r, recon, projection)
                .into_iter()
                .find(|(c, _)| *c == 0.35)
            {
                by_p.curves
                    .extend(psd_curve(r, s, (*legend).into(), PALETTE[k], residual));
            }
        }
        panels.extend([by_c, by_p]);
    }
    line_figure(
        stem,
        &format!(
            "Closed-loop residual PSDs with a DM (window 3 + periodic condition; {})",
            seeds_note(r)
        ),
        &panels,
        (640, 540),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut text = Vec::new();
    let mut any_better = false;
    for recon in RECONSTRUCTORS {
        let Some(ideal) = no_dm(r, recon) else {
            continue;
        };
        for (projection, _) in PROJECTIONS {
            let gains: Vec<String> = dm_points(r, recon, projection)
                .iter()
                .filter_map(|(c, s)| {
                    let g = gain(r, s, ideal)?;
                    any_better |= g.lo() > 0.0;
                    Some(format!("c = {c}: {}", signed_points(&g)))
                })
                .collect();
            text.push(format!("{recon}, {projection}: {}", gains.join(", ")));
        }
    }
    out.push((
        "Paper §4.1 (open loop): \"the DM will provide some additional correction at these high frequencies\" — a smooth DM filters the reconstruction's errors near the band edge, so a DM loop may beat the ideal no-DM corrector despite its fitting error (reference §3.5 expects about −0.2 K-Strehl point from the least-squares DM's own fitting at c = 0.35).".into(),
        format!("K Strehl, DM − no DM, points, paired by seed: {}", text.join("; ")),
        judge.verdict(any_better),
    ));
    let fits = fitting_errors(r);
    if !fits.is_empty() {
        let within = fits
            .iter()
            .all(|(_, a, reference)| (a / reference - 1.0).abs() <= 0.10);
        out.push((
            "Reference §3.5: the least-squares fitting error of a Gaussian-influence DM is a_F (d/r0)^{5/3} with a_F = 0.284 / 0.248 / 0.233 / 0.227 at c = 0.15 / 0.2 / 0.35 / 0.5 (480-px pupil); ours within 10 %.".into(),
            format!(
                "a_F measured on this run's 240-px pupil and DM ({FITTING_SCREENS} von Kármán screens): {}",
                fits.iter()
                    .map(|(c, a, reference)| format!("c = {c}: {a:.3} ({:+.0} %)", 100.0 * (a / reference - 1.0)))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            judge.verdict(within),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let fits = fitting_errors(r);
    if !fits.is_empty() {
        let _ = writeln!(
            s,
            "\nThe least-squares fitting error `a_F = σ²_fit/(d/r0)^{{5/3}}` of the DM alone (LS fit (d) of {FITTING_SCREENS} von Kármán screens, r0 and L0 of the run, on this 240-px pupil), against the reference's §3.5 table (480 px; this grid lacks the content above 15 m⁻¹, ≈ 0.004 of a_F):\n\n| c | a_F ours | a_F reference | ours − reference |\n|---|---|---|---|"
        );
        for (c, a, reference) in fits {
            let _ = writeln!(
                s,
                "| {c} | {a:.3} | {reference:.3} | {:+.1} % |",
                100.0 * (a / reference - 1.0)
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "\nLong-exposure K Strehl and residual rms, mean ± 95 % CI over {} seeds; the DM's transfer at DC and at the waffle frequency, `Hd(0)` and `Hd(1/2d, 1/2d)` (reference §3.2). Residual PSDs: `ext-dm-psd.png` — the DM removes the no-DM loop's excess just below 1/2d (the reconstruction's band-edge error), and a narrow influence function (c = 0.15) adds error at low frequencies:\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| reconstructor | corrector | Hd(0) | Hd(waffle) | K Strehl [%] | residual rms [nm] | DM − no DM [points] |\n|---|---|---|---|---|---|---|"
    );
    for recon in RECONSTRUCTORS {
        let ideal = no_dm(r, recon);
        if let Some(i) = ideal {
            let _ = writeln!(
                s,
                "| {recon} | none (ideal) | — | — | {:.2} ± {:.2} | {:.1} ± {:.1} | — |",
                100.0 * i.long_strehl.mean,
                100.0 * i.long_strehl.ci95,
                i.residual_rms_nm.mean,
                i.residual_rms_nm.ci95
            );
        }
        for (projection, (c, p)) in PROJECTIONS.iter().flat_map(|(proj, _)| {
            dm_points(r, recon, proj)
                .into_iter()
                .map(move |x| (*proj, x))
        }) {
            let g = ideal
                .and_then(|i| gain(r, p, i))
                .map_or("—".into(), |g| signed_points(&g));
            let _ = writeln!(
                s,
                "| {recon} | {projection}, c = {c} | {:.3} | {:.4} | {:.2} ± {:.2} | {:.1} ± {:.1} | {g} |",
                transfer(0.0, 0.0, c),
                transfer(0.5, 0.5, c),
                100.0 * p.long_strehl.mean,
                100.0 * p.long_strehl.ci95,
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95
            );
        }
    }
    s
}
