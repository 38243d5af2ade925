//! Beyond the paper (issue 14): the closed-loop residual of Fig. 7's cases split into error terms,
//! each measured by running the loop with one effect removed, on the same seeds (the variants of
//! `experiments/ext-budget.toml`), so every term is a paired difference of residual variances:
//!
//! - fitting = the uncontrollable band of the turbulence alone, uncorrected;
//! - aliasing = full − controllable band − fitting (what the band outside `1/(2d)` costs beyond
//!   its own variance: its aliases in the slopes);
//! - reconstruction = the floor run (controllable band, static, noise-free geometric SH): what the
//!   reconstructor and its extension leave on a phase it could represent, with exact slopes;
//! - non-linearity = full − geometric SH with the same noise variance (spots, optical gain);
//! - temporal (delay) = full − the loop without delay (the camera sees the correction of the
//!   current frame's measurement): the servo lag the one-frame delay adds, `1 − (1 − g)²` of the
//!   integrator's servo lag;
//! - beside the stack, frozen = full − static turbulence (wind × 0 on the same screens): all the
//!   temporal error if the loop has no mode it cannot see; with such modes (no extension, Hudgin,
//!   edge) a frozen drive integrates into them and the static run is worse than the moving one;
//! - noise = full − noise off.
//!
//! The terms are removed one at a time from the full run, so their sum equals the full residual
//! only if the effects add; the closure (Σ − full, paired by seed) measures how well they do.

use super::common::sensor_aliasing;
use super::plot::{PALETTE, Painter, category_chart, category_legend, err, save};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment_file;
use crate::io::write_atomic;
use crate::results::{ExperimentResult, Stat};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write;

const FILE: (&str, &str) = experiment_file!("ext-budget");

/// The reconstructors of the budget (case labels are `"<reconstructor> | <variant>"`).
pub const RECONSTRUCTORS: [&str; 6] = [
    "none + periodic",
    "hudgin",
    "edge",
    "gerchberg 1",
    "gerchberg 2",
    "zero padding",
];

/// The runs of each reconstructor: the full loop, then one effect removed per variant.
pub const VARIANTS: [&str; 7] = [
    "full",
    "no noise",
    "geometric",
    "current frame",
    "controllable",
    "floor",
    "static",
];

/// The reconstructor whose loop diverges in some seeds (kept in the table, left out of the claims).
const DIVERGING: &str = "none + periodic";

/// The case of the fitting run (shared by the reconstructors: it has no correction).
pub const FITTING_CASE: &str = "fitting";

/// The error terms, in the order of the stacked bars (bottom first).
pub const TERMS: [&str; 6] = [
    "fitting",
    "aliasing",
    "reconstruction",
    "non-linearity",
    "temporal (delay)",
    "noise",
];

/// Every case the figure reads.
const CASES: [&str; 46] = [
    "none + periodic | full",
    "none + periodic | no noise",
    "none + periodic | geometric",
    "none + periodic | current frame",
    "none + periodic | controllable",
    "none + periodic | floor",
    "none + periodic | static",
    "hudgin | full",
    "hudgin | no noise",
    "hudgin | geometric",
    "hudgin | current frame",
    "hudgin | controllable",
    "hudgin | floor",
    "hudgin | static",
    "edge | full",
    "edge | no noise",
    "edge | geometric",
    "edge | current frame",
    "edge | controllable",
    "edge | floor",
    "edge | static",
    "gerchberg 1 | full",
    "gerchberg 1 | no noise",
    "gerchberg 1 | geometric",
    "gerchberg 1 | current frame",
    "gerchberg 1 | controllable",
    "gerchberg 1 | floor",
    "gerchberg 1 | static",
    "gerchberg 2 | full",
    "gerchberg 2 | no noise",
    "gerchberg 2 | geometric",
    "gerchberg 2 | current frame",
    "gerchberg 2 | controllable",
    "gerchberg 2 | floor",
    "gerchberg 2 | static",
    "zero padding | full",
    "zero padding | no noise",
    "zero padding | geometric",
    "zero padding | current frame",
    "zero padding | controllable",
    "zero padding | floor",
    "zero padding | static",
    FITTING_CASE,
    "open loop | full",
    "open loop | controllable",
    "open loop | fitting",
];

/// The measured budget of one reconstructor, rad² at the WFS wavelength.
#[derive(Debug, Clone)]
pub struct CaseBudget {
    pub reconstructor: &'static str,
    /// The full run's residual variance.
    pub full: Stat,
    /// Measured terms, in the order of [`TERMS`] (paired differences across seeds).
    pub terms: [Stat; 6],
    /// Σ terms − full, paired by seed (0 if the effects add).
    pub closure: Stat,
    /// Full − static turbulence, and its analytic value (the integrator's whole servo lag).
    pub frozen: Stat,
    pub frozen_analytic: f64,
    /// Analytic values in the order of [`TERMS`] (NaN where there is none): fitting
    /// `0.23 (d/r0)^{5/3}`, aliasing of the least-squares reconstructor on this sensor's slope
    /// model ([`sensor_aliasing`]), the delay's servo lag, noise `η σ² g/(2 − g)` with the
    /// reconstructor's η.
    pub analytic: [f64; 6],
    /// The figures' reference aliasing line, `0.073 (d/r0)^{5/3}` (a full-lenslet average
    /// gradient).
    pub aliasing_line: f64,
    pub seeds: usize,
}

/// Residual variance (rad² at the WFS wavelength) of each seed of the case labelled `label`.
fn residual_by_seed(r: &ExperimentResult, label: &str) -> BTreeMap<u64, f64> {
    r.records
        .iter()
        .filter(|j| j.case == label)
        .map(|j| (j.seed, j.output.residual_var_wfs_rad2))
        .collect()
}

/// Per seed, the terms `[fitting, aliasing, reconstruction, non-linearity, temporal (delay),
/// noise]` from the residual variances of the variants `[full, no noise, geometric, current frame,
/// controllable, floor]` and of the fitting run.
pub fn terms_of(variants: [f64; 6], fitting: f64) -> [f64; 6] {
    let [full, no_noise, geometric, current, controllable, floor] = variants;
    [
        fitting,
        full - controllable - fitting,
        floor,
        full - geometric,
        full - current,
        full - no_noise,
    ]
}

/// The measured budget of `reconstructor` over the seeds every one of its runs has.
pub fn case_budget(r: &ExperimentResult, reconstructor: &'static str) -> Option<CaseBudget> {
    let runs: Vec<BTreeMap<u64, f64>> = VARIANTS
        .iter()
        .map(|v| residual_by_seed(r, &format!("{reconstructor} | {v}")))
        .collect();
    let fitting = residual_by_seed(r, FITTING_CASE);
    let seeds: Vec<u64> = runs[0]
        .keys()
        .copied()
        .filter(|s| fitting.contains_key(s) && runs.iter().all(|m| m.contains_key(s)))
        .collect();
    if seeds.is_empty() {
        return None;
    }
    let per_seed: Vec<([f64; 6], f64, f64)> = seeds
        .iter()
        .map(|s| {
            let v: [f64; 6] = std::array::from_fn(|i| runs[i][s]);
            (terms_of(v, fitting[s]), v[0], v[0] - runs[6][s])
        })
        .collect();
    let terms =
        std::array::from_fn(|k| Stat::of(&per_seed.iter().map(|p| p.0[k]).collect::<Vec<_>>()));
    let closure = Stat::of(
        &per_seed
            .iter()
            .map(|(t, full, _)| t.iter().sum::<f64>() - full)
            .collect::<Vec<_>>(),
    );
    let full = Stat::of(&per_seed.iter().map(|p| p.1).collect::<Vec<_>>());
    let frozen = Stat::of(&per_seed.iter().map(|p| p.2).collect::<Vec<_>>());
    let point = r
        .summary
        .iter()
        .find(|s| s.case == format!("{reconstructor} | full"))?;
    let gain = point.first.config.loop_.gain;
    // The delay's share of the servo lag: delay 1 minus no delay, `1 − (1 − g)²` of it.
    let delay_share = 1.0 - (1.0 - gain).powi(2);
    let aliasing_model = sensor_aliasing(r, point.point);
    let analytic = point.budget.map_or([f64::NAN; 6], |b| {
        [
            b.fitting,
            aliasing_model,
            f64::NAN,
            f64::NAN,
            b.servo * delay_share,
            b.noise,
        ]
    });
    let frozen_analytic = point.budget.map_or(f64::NAN, |b| b.servo);
    let aliasing_line = point.budget.map_or(f64::NAN, |b| b.aliasing);
    Some(CaseBudget {
        reconstructor,
        full,
        terms,
        closure,
        frozen,
        frozen_analytic,
        aliasing_line,
        analytic,
        seeds: seeds.len(),
    })
}

/// Open-loop aliasing of the noise-free geometric SH alone (full − controllable − fitting, paired by
/// seed), and the least-squares aliasing sum of its slope model.
pub fn open_loop_aliasing(r: &ExperimentResult) -> Option<(Stat, f64)> {
    let [full, ctrl, fit] = ["full", "controllable", "fitting"]
        .map(|v| residual_by_seed(r, &format!("open loop | {v}")));
    let values: Vec<f64> = full
        .iter()
        .filter_map(|(s, f)| Some(f - ctrl.get(s)? - fit.get(s)?))
        .collect();
    let point = r.summary.iter().find(|s| s.case == "open loop | full")?;
    let model = sensor_aliasing(r, point.point);
    (!values.is_empty()).then(|| (Stat::of(&values), model))
}

/// The budgets of every reconstructor the result has.
pub fn budgets(r: &ExperimentResult) -> Vec<CaseBudget> {
    RECONSTRUCTORS
        .iter()
        .filter_map(|c| case_budget(r, c))
        .collect()
}

/// `(λ_WFS/λ_science)²`: rad² at the WFS wavelength → rad² at the science wavelength.
fn to_science(r: &ExperimentResult) -> f64 {
    let res = &r.plan.points[0].resolved;
    (res.wfs_wavelength_m() / res.science_wavelength_m()).powi(2)
}

fn ci(s: &Stat) -> String {
    format!("{:.4} ± {:.4}", s.mean, s.ci95)
}

/// A measured term agrees with its analytic value within its CI plus 10 % of the value.
fn agrees(s: &Stat, analytic: f64) -> bool {
    (s.mean - analytic).abs() <= s.ci95 + 0.1 * analytic.abs()
}

pub const FIGURE: Figure = Figure {
    id: "ext-budget",
    title: "ext-budget — the closed-loop error budget, measured term by term",
    what: "closed-loop residual split into fitting, aliasing, reconstruction, non-linearity, temporal, noise",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-budget.png", "ext-budget.csv"],
    numbers: &[],
    draw,
    claims,
    notes,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The case list the figure declares is every (reconstructor, variant) pair the budget reads,
    /// then the fitting run and the open-loop aliasing runs: a variant added to one list and not
    /// the other fails here.
    #[test]
    fn the_declared_cases_are_the_reconstructor_variant_pairs() {
        let mut expected: Vec<String> = RECONSTRUCTORS
            .iter()
            .flat_map(|r| VARIANTS.iter().map(move |v| format!("{r} | {v}")))
            .collect();
        expected.push(FITTING_CASE.into());
        expected.extend(["full", "controllable", "fitting"].map(|v| format!("open loop | {v}")));
        assert_eq!(CASES.to_vec(), expected);
    }
}

mod chart;
mod claims;

use chart::draw;
use claims::{claims, notes};
