//! Beyond the paper (issue 12, E7): an OOPAO SPHERE-like configuration
//! (`experiments/ext-dm-peer.toml`) in which the calibrated MVM (push–pull interaction matrix,
//! truncated SVD) and the Fourier reconstructor (Gerchberg 2 iterations, Fourier least-squares
//! projection) drive the same DM, on the same turbulence and noise draws.

use super::common::{
    mean_band_curve, paired_difference, seeds_note, signed_points, strehl_by_seed,
};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-dm-peer");
pub(super) const MVM: &str = "calibrated MVM";
pub(super) const FOURIER: &str = "fourier gerchberg 2";
pub(super) const CASES: [&str; 2] = [MVM, FOURIER];

pub const FIGURE: Figure = Figure {
    id: "ext-dm-peer",
    title: "ext-dm-peer — an OOPAO SPHERE-like setup: the calibrated MVM and the Fourier reconstructor on one DM",
    what: "OOPAO-like SH (λ/d pixels, 1 % threshold), DM on the radius rule: calibrated MVM vs Fourier Gerchberg 2 with projection (c), K Strehl, residual and time per frame",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-dm-peer.png"],
    numbers: &[],
    draw: |o, dir| {
        draw(
            expect_experiment(o, "ext-dm-peer")?,
            &dir.join("ext-dm-peer"),
        )
    },
    claims,
    notes,
};

pub(super) fn point<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    r.select(case, None, None).into_iter().next()
}

/// Mean ± band over seeds of a per-frame series of a point, against the frame number (`None`
/// when no record has the series).
fn series_curve(
    r: &ExperimentResult,
    s: &PointSummary,
    label: &str,
    color: plotters::style::RGBColor,
    f: impl Fn(&crate::experiment::JobRecord) -> &Vec<f64>,
) -> Option<Curve> {
    let series: Vec<Vec<(f64, f64)>> = r
        .records_of(s.point)
        .into_iter()
        .map(|x| {
            f(x).iter()
                .enumerate()
                .map(|(k, v)| (k as f64, *v))
                .collect()
        })
        .collect();
    let refs: Vec<&Vec<(f64, f64)>> = series.iter().filter(|v| !v.is_empty()).collect();
    (!refs.is_empty()).then(|| mean_band_curve(label, color, &refs))
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    draw_loops(
        r,
        stem,
        "OOPAO SPHERE-like: 40×40 SH (λ/d pixels), DM c = 0.35 (1353 actuators), g = 0.4",
        (0.94, 0.975),
    )
}

/// The short-exposure K Strehl and residual rms of the MVM and Fourier cases against the frame
/// (mean and band over the seeds), the Strehl's axis `strehl_range`.
pub(super) fn draw_loops(
    r: &ExperimentResult,
    stem: &Path,
    title: &str,
    strehl_range: (f64, f64),
) -> anyhow::Result<()> {
    let warmup = r.plan.points[0].config.loop_.warmup_frames as f64;
    let mut strehl = Panel {
        title: format!("short-exposure K Strehl ({})", seeds_note(r)),
        x_label: "frame".into(),
        y_label: "K-band Strehl (instantaneous)".into(),
        vlines: vec![("exposure starts".into(), warmup)],
        y_range: Some(strehl_range),
        ..Panel::default()
    };
    let mut rms = Panel {
        title: "residual rms over the pupil".into(),
        x_label: "frame".into(),
        y_label: "residual rms [nm]".into(),
        vlines: vec![("exposure starts".into(), warmup)],
        log_y: true,
        // The converged residual above the legend.
        y_range: Some((20.0, 2000.0)),
        ..Panel::default()
    };
    for (k, case) in CASES.iter().enumerate() {
        let Some(s) = point(r, case) else { continue };
        let label = format!(
            "{case} ({:.3} ± {:.3} long exposure)",
            s.long_strehl.mean, s.long_strehl.ci95
        );
        strehl
            .curves
            .extend(series_curve(r, s, &label, PALETTE[k], |x| &x.output.strehl));
        rms.curves.extend(series_curve(r, s, case, PALETTE[k], |x| {
            &x.output.residual_rms_nm
        }));
    }
    line_figure(stem, title, &[strehl, rms], (760, 560))
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let (Some(m), Some(f)) = (point(r, MVM), point(r, FOURIER)) else {
        return Vec::new();
    };
    let Some(d) = paired_difference(&strehl_by_seed(r, f), &strehl_by_seed(r, m)) else {
        return Vec::new();
    };
    vec![(
        "Paper §1/§3.3 (reference E7): the Fourier reconstructor, at N log N operations, reaches the Strehl of the calibrated MVM that real systems and peer simulators run, within about 1 point.".into(),
        format!(
            "K Strehl: MVM {:.2} ± {:.2} %, Fourier {:.2} ± {:.2} %; Fourier − MVM {} points, paired by seed",
            100.0 * m.long_strehl.mean,
            100.0 * m.long_strehl.ci95,
            100.0 * f.long_strehl.mean,
            100.0 * f.long_strehl.ci95,
            signed_points(&d)
        ),
        judge.verdict(d.mean.abs() + d.ci95 <= 0.01),
    )]
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nLong-exposure K Strehl and residual rms, mean ± 95 % CI over {} seeds (the time per frame of each reconstruction stage, slopes → DM commands, is this machine's: `fourier-ao bench` times both loops on one core, `results/tables/bench_e2e.csv`). The MVM's interaction matrix is measured once by push–pull on the noise-free SH and cached under `results/cache/calibration/`:\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| reconstructor | K Strehl [%] | residual rms [nm] |\n|---|---|---|"
    );
    s.push_str(&case_rows(r, ""));
    let _ = writeln!(
        s,
        "\nOOPAO 1.0.0 run on the same configuration (its own screens and noise: `tools/versus-oopao/run.sh`, measured values in `results/tables/versus_oopao.csv`) is set beside these in the top README's \"Deformable mirror and calibrated MVM\" section."
    );
    s
}

/// `| <prefix><case> | K Strehl [%] | residual rms [nm] |` of the MVM and Fourier cases, mean ± 95 %
/// CI, one line each.
pub(super) fn case_rows(r: &ExperimentResult, prefix: &str) -> String {
    let mut s = String::new();
    for case in CASES {
        if let Some(p) = point(r, case) {
            let _ = writeln!(
                s,
                "| {prefix}{case} | {:.2} ± {:.2} | {:.1} ± {:.1} |",
                100.0 * p.long_strehl.mean,
                100.0 * p.long_strehl.ci95,
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95,
            );
        }
    }
    s
}
