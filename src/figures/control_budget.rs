//! Beyond the paper (issue 36): the error budget's servo-lag and noise terms per controller,
//! measured as `ext-budget` measures them — one effect removed at a time on the same seeds
//! (`experiments/ext-control-budget.toml`).

use super::common::{by_seed, paired_difference, seeds_note};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::scan::values;
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-control-budget");

const CONTROLLERS: [(&str, &str); 3] = [
    ("integrator", "integrator, g 0.5"),
    ("ofc", "OFC"),
    ("pfc", "PFC"),
];
/// The terms: `(label, variant removing the effect)`.
const TERMS: [(&str, &str); 2] = [("temporal", "slow"), ("noise", "no noise")];

pub const FIGURE: Figure = Figure {
    id: "ext-control-budget",
    title: "ext-control-budget — the error budget's servo-lag and noise terms per controller",
    what: "paper's 8 m, 40×40 loop, one layer at 40 m/s, delay 2 frames, magnitude 8 and 10: temporal = full − slow (the same screens at 5 m/s) and noise = full − no noise (residual variance, paired by seed) for the integrator, OFC and PFC",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        "integrator | full",
        "integrator | no noise",
        "integrator | slow",
        "ofc | full",
        "ofc | no noise",
        "ofc | slow",
        "pfc | full",
        "pfc | no noise",
        "pfc | slow",
    ],
    images: &["ext-control-budget.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-control-budget")?, dir),
    claims,
    notes,
};

fn magnitude(s: &PointSummary) -> f64 {
    s.first.config.source.magnitude
}

fn point<'a>(r: &'a ExperimentResult, case: &str, m: f64) -> Option<&'a PointSummary> {
    r.summary
        .iter()
        .find(|s| s.case == case && (magnitude(s) - m).abs() < 1e-9)
}

/// Residual variance per seed over the exposure, nm² (the mean of each frame's rms²).
fn variance_nm2(r: &ExperimentResult, p: &PointSummary) -> BTreeMap<u64, f64> {
    by_seed(r, p, |x| {
        let rms = &x.output.residual_rms_nm;
        let exposure = &rms[rms.len().saturating_sub(x.config.loop_.exposure_frames)..];
        (!exposure.is_empty())
            .then(|| exposure.iter().map(|v| v * v).sum::<f64>() / exposure.len() as f64)
    })
}

/// A controller's term at magnitude `m`: `full − variant` in nm², paired by seed.
fn term(r: &ExperimentResult, controller: &str, variant: &str, m: f64) -> Option<Stat> {
    let full = point(r, &format!("{controller} | full"), m)?;
    let without = point(r, &format!("{controller} | {variant}"), m)?;
    paired_difference(&variance_nm2(r, full), &variance_nm2(r, without))
}

/// `√v` keeping the sign (a term can come out negative within its noise).
fn signed_sqrt(v: f64) -> f64 {
    v.signum() * v.abs().sqrt()
}

fn magnitudes(r: &ExperimentResult) -> Vec<f64> {
    values(r, "integrator | full", magnitude)
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for (name, variant) in TERMS {
        let mut p = Panel {
            title: format!("{name} = √(σ² full − σ² {variant})"),
            x_label: "guide-star magnitude".into(),
            y_label: format!("{name} term [nm rms]"),
            legend_upper_left: true,
            ..Panel::default()
        };
        for (k, (c, label)) in CONTROLLERS.into_iter().enumerate() {
            let mut curve = Curve::new(label, PALETTE[k]);
            for m in magnitudes(r) {
                if let Some(s) = term(r, c, variant, m) {
                    curve.points.push((m, signed_sqrt(s.mean)));
                    curve
                        .band
                        .push((m, signed_sqrt(s.lo()), signed_sqrt(s.hi())));
                }
            }
            p.curves.push(curve);
        }
        panels.push(p);
    }
    line_figure(
        &dir.join("ext-control-budget"),
        &format!(
            "Servo-lag and noise terms per controller (8 m, 40×40, 40 m/s, delay 2; {})",
            seeds_note(r)
        ),
        &panels,
        (600, 520),
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let ms = magnitudes(r);
    let cut = |c: &str, variant: &str| -> Vec<(f64, f64, f64)> {
        ms.iter()
            .filter_map(|&m| {
                Some((
                    m,
                    term(r, "integrator", variant, m)?.mean,
                    term(r, c, variant, m)?.mean,
                ))
            })
            .collect()
    };
    let pfc = cut("pfc", "slow");
    if !pfc.is_empty() {
        out.push((
            "fourier-control.md §3: prediction attacks the servo lag — PFC's temporal term is below the integrator's at every magnitude.".into(),
            pfc.iter()
                .map(|(m, i, p)| format!("magnitude {m:.0}: {:.0} nm against {:.0} nm", signed_sqrt(*p), signed_sqrt(*i)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(pfc.iter().all(|(_, i, p)| p < i)),
        ));
    }
    let ofc = cut("ofc", "no noise");
    if !ofc.is_empty() {
        out.push((
            "fourier-control.md §2: OFC trades servo lag for noise mode by mode — at the fainter star its noise term is below the integrator's.".into(),
            ofc.iter()
                .map(|(m, i, o)| format!("magnitude {m:.0}: {:.0} nm against {:.0} nm", signed_sqrt(*o), signed_sqrt(*i)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(ofc.last().is_some_and(|(_, i, o)| o < i)),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| controller | magnitude | K Strehl, full [%] | residual, full [nm] | temporal [nm] | noise [nm] |\n|---|---|---|---|---|---|\n",
    );
    for (c, label) in CONTROLLERS {
        for m in magnitudes(r) {
            let Some(full) = point(r, &format!("{c} | full"), m) else {
                continue;
            };
            let cell = |variant| {
                term(r, c, variant, m).map_or("—".into(), |t| {
                    format!(
                        "{:.0} [{:.0}, {:.0}]",
                        signed_sqrt(t.mean),
                        signed_sqrt(t.lo()),
                        signed_sqrt(t.hi())
                    )
                })
            };
            let _ = writeln!(
                s,
                "| {label} | {m:.0} | {} | {:.1} ± {:.1} | {} | {} |",
                pct(&full.long_strehl),
                full.residual_rms_nm.mean,
                full.residual_rms_nm.ci95,
                cell("slow"),
                cell("no noise"),
            );
        }
    }
    s.push_str(
        "\nTerms are √ of the paired mean difference of residual variance (brackets: its 95 % CI, \
         signed). The slow runs move the same screens at 5 m/s: their difference is the temporal \
         error the 40 m/s wind adds. The terms do not add to the full residual: the loop's \
         error terms interact (a lower gain lowers the noise and raises the lag).\n",
    );
    s
}
