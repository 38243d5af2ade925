//! The paper's figures and tables and the studies beyond it: one file per figure, each declaring
//! its id, its experiment file, the case labels it reads, its plot, the paper's quoted numbers (as
//! data) and its claims with their verdicts; [`REGISTRY`] lists them in the order `reproduce all`
//! runs them. Figures draw from the results of their own run only ([`Outcome`]).
//!
//! Adding a figure: one file here, one line in [`REGISTRY`], one experiment file.

pub mod budget;
pub mod cl_noise;
pub mod cl_psf;
pub mod cl_stability;
pub mod cl_strehl;
pub mod common;
pub mod control_budget;
pub mod control_contrast;
pub mod control_magnitude;
pub mod control_robust;
pub mod control_wind;
pub mod conventions;
pub mod dm;
pub mod dm_hex;
pub mod dm_peer;
pub mod dm_pupils;
pub mod dm_stability;
pub mod elt;
pub mod elt_m4;
pub mod extended_slopes;
pub mod ol_noise;
pub mod ol_psd;
pub mod ol_strehl;
pub mod ops;
pub mod petals;
pub mod plot;
pub mod pupils;
pub mod pyramid_cl;
pub mod pyramid_og;
pub mod pyramid_og_loop;
pub mod pyramid_ol;
pub mod pyramid_peer;
pub mod pyramid_pupils;
pub mod pyramid_tf;
pub mod run;
pub mod scan;
pub mod table1;

use crate::experiment::Plan;
use crate::probe::{ProbeFn, ProbeResult};
use crate::results::{BenchRow, ExperimentResult, ParameterRows, PointSummary, Stat};
use std::path::Path;

/// In the order `reproduce all` runs them.
pub const REGISTRY: &[&Figure] = &[
    &table1::FIGURE,
    &extended_slopes::FIGURE,
    &ops::FIGURE,
    &ol_strehl::FIGURE,
    &ol_psd::FIGURE,
    &ol_noise::FIGURE,
    &cl_strehl::FIGURE,
    &cl_noise::FIGURE,
    &cl_stability::FIGURE,
    &cl_psf::FIGURE,
    &budget::FIGURE,
    &conventions::FIGURE,
    &pupils::FIGURE,
    &elt::FIGURE,
    &petals::FIGURE,
    &dm::FIGURE,
    &dm_stability::FIGURE,
    &dm_peer::FIGURE,
    &dm_pupils::FIGURE,
    &dm_hex::FIGURE,
    &elt_m4::FIGURE,
    &pyramid_peer::FIGURE,
    &pyramid_tf::FIGURE,
    &pyramid_ol::FIGURE,
    &pyramid_og::FIGURE,
    &pyramid_og_loop::FIGURE,
    &pyramid_cl::FIGURE,
    &pyramid_pupils::FIGURE,
    &control_wind::FIGURE,
    &control_magnitude::FIGURE,
    &control_contrast::FIGURE,
    &control_robust::FIGURE,
    &control_budget::FIGURE,
];

/// The figure of an id.
pub fn find(id: &str) -> Option<&'static Figure> {
    REGISTRY.iter().copied().find(|f| f.id == id)
}

/// How the pipeline turns a figure's file into its [`Outcome`].
#[derive(Clone, Copy)]
pub enum Source {
    /// An experiment file: plan, run, tables.
    Experiment,
    /// The timing benchmark (`experiments/fig-ops.toml`).
    Bench,
    /// The resolved parameters of an experiment file's first point (Table 1).
    Parameters,
    /// The figure's own measurement of an instrument ([`crate::probe`]).
    Probe(ProbeFn),
}

impl Source {
    /// A simulation plan (points × seeds → jobs) stands behind it.
    pub fn is_experiment(&self) -> bool {
        matches!(self, Source::Experiment)
    }
}

/// What a figure's run produced.
pub enum Outcome {
    Experiment(ExperimentResult),
    Bench(Vec<BenchRow>),
    Parameters(ParameterRows),
    Probe(ProbeResult),
}

impl Outcome {
    pub fn experiment(&self) -> Option<&ExperimentResult> {
        match self {
            Outcome::Experiment(r) => Some(r),
            _ => None,
        }
    }

    pub fn bench(&self) -> Option<&[BenchRow]> {
        match self {
            Outcome::Bench(r) => Some(r),
            _ => None,
        }
    }

    pub fn parameters(&self) -> Option<&ParameterRows> {
        match self {
            Outcome::Parameters(r) => Some(r),
            _ => None,
        }
    }

    pub fn probe(&self) -> Option<&ProbeResult> {
        match self {
            Outcome::Probe(r) => Some(r),
            _ => None,
        }
    }
}

/// A number the paper quotes, and where our run has it: the point of `case` at the given window,
/// periodic condition and iterations (`None` matches any).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperNumber {
    pub quantity: &'static str,
    /// The paper's value (a Strehl ratio).
    pub paper: f64,
    /// How far ours may be (beyond its 95 % CI) and still reproduce it.
    pub tolerance: f64,
    pub case: &'static str,
    pub window: Option<usize>,
    pub periodic: Option<bool>,
    pub iterations: Option<usize>,
}

impl PaperNumber {
    /// Our long-exposure K Strehl at this number's point.
    pub fn ours(&self, r: &ExperimentResult) -> Option<Stat> {
        self.point(r).map(|s| s.long_strehl)
    }

    /// The sweep point this number is read at.
    pub fn point<'a>(&self, r: &'a ExperimentResult) -> Option<&'a PointSummary> {
        r.pick(self.case, self.window, self.periodic, self.iterations)
    }

    /// The number named `quantity` among `numbers`.
    pub fn find<'a>(numbers: &'a [PaperNumber], quantity: &str) -> Option<&'a PaperNumber> {
        numbers.iter().find(|n| n.quantity == quantity)
    }

    /// The paper's value of `quantity` among `numbers`.
    pub fn value(numbers: &[PaperNumber], quantity: &str) -> f64 {
        Self::find(numbers, quantity).map_or(f64::NAN, |n| n.paper)
    }

    pub fn within(&self, s: &Stat) -> bool {
        (s.mean - self.paper).abs() <= self.tolerance + s.ci95
    }
}

/// One claim of the paper: its text, our numbers, the verdict.
pub type Claim = (String, String, String);

/// Verdicts of one run: a full run says "reproduced" or "differs", a quick run only "indicative"
/// (its few seeds and frames support no verdict).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Judge {
    pub quick: bool,
}

impl Judge {
    /// `**reproduced**` / `**differs**` (or `indicative` in a quick run).
    pub fn verdict(&self, reproduced: bool) -> String {
        if self.quick {
            "indicative (quick run)".into()
        } else if reproduced {
            "**reproduced**".into()
        } else {
            "**differs**".into()
        }
    }

    /// The verdict on a quoted number.
    pub fn number(&self, n: &PaperNumber, s: &Stat) -> String {
        if self.quick {
            "indicative (quick run)".into()
        } else if n.within(s) {
            format!("reproduced (within {} + CI)", n.tolerance)
        } else {
            format!("differs ({:+.3})", s.mean - n.paper)
        }
    }
}

/// A figure: what it runs, reads, draws and claims.
pub struct Figure {
    pub id: &'static str,
    /// Section title in `paper_figures/README.md`.
    pub title: &'static str,
    /// One line for `fourier-ao list`.
    pub what: &'static str,
    /// Its experiment file, relative to the repository, and the file's text (embedded, so the
    /// binary is self-contained).
    pub file: &'static str,
    pub text: &'static str,
    pub source: Source,
    /// Case labels of the experiment it reads (checked when the plan loads).
    pub cases: &'static [&'static str],
    /// Files it writes into the figures folder and the README shows (first one first).
    pub images: &'static [&'static str],
    /// The paper's quoted numbers this figure checks.
    pub numbers: &'static [PaperNumber],
    pub draw: fn(&Outcome, &Path) -> anyhow::Result<()>,
    pub claims: fn(&Outcome, &Judge) -> Vec<Claim>,
    /// Extra markdown under the figure (measured tables, analytic references).
    pub notes: fn(&Outcome) -> String,
}

/// The experiment file of `id`: `(path, text)` embedded at compile time.
#[macro_export]
macro_rules! experiment_file {
    ($id:literal) => {
        (
            concat!("experiments/", $id, ".toml"),
            include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/experiments/",
                $id,
                ".toml"
            )),
        )
    };
}

/// A bad figure definition against its plan: a case the figure reads is missing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: figure {id} reads case '{case}', which the file does not define (cases: {known})")]
pub struct MissingCase {
    pub file: String,
    pub id: &'static str,
    pub case: String,
    pub known: String,
}

impl Figure {
    /// Checks that every case label the figure reads exists in `plan`.
    pub fn check_cases(&self, plan: &Plan) -> Result<(), MissingCase> {
        let known: Vec<&str> = {
            let mut v: Vec<&str> = plan.points.iter().map(|p| p.case.as_str()).collect();
            v.dedup();
            v
        };
        for &case in self.cases {
            if !known.contains(&case) {
                return Err(MissingCase {
                    file: plan.file.clone(),
                    id: self.id,
                    case: case.into(),
                    known: known.join(", "),
                });
            }
        }
        Ok(())
    }
}

/// No claims.
pub fn no_claims(_: &Outcome, _: &Judge) -> Vec<Claim> {
    Vec::new()
}

/// No notes.
pub fn no_notes(_: &Outcome) -> String {
    String::new()
}

/// `x %` with one decimal and its 95 % interval.
pub fn pct(s: &Stat) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}]",
        100.0 * s.mean,
        100.0 * s.lo(),
        100.0 * s.hi()
    )
}

/// The quoted numbers of a figure on its outcome: `(number, ours)`.
pub fn numbers_of(fig: &Figure, outcome: &Outcome) -> Vec<(PaperNumber, Stat)> {
    let Some(r) = outcome.experiment() else {
        return Vec::new();
    };
    fig.numbers
        .iter()
        .filter_map(|n| n.ours(r).map(|s| (*n, s)))
        .collect()
}

/// The outcome a figure needs, or an error naming the figure.
pub fn expect_experiment<'a>(o: &'a Outcome, id: &str) -> anyhow::Result<&'a ExperimentResult> {
    o.experiment()
        .ok_or_else(|| anyhow::anyhow!("figure {id} needs an experiment result"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn number(paper: f64, tolerance: f64) -> PaperNumber {
        PaperNumber {
            quantity: "q",
            paper,
            tolerance,
            case: "c",
            window: None,
            periodic: None,
            iterations: None,
        }
    }

    #[test]
    fn a_number_is_reproduced_within_its_tolerance_plus_the_interval() {
        let n = number(0.95, 0.01);
        let at = |mean: f64, ci95: f64| Stat {
            mean,
            std: 0.0,
            ci95,
            n: 10,
        };
        assert!(n.within(&at(0.95, 0.0)));
        assert!(n.within(&at(0.9395, 0.001)), "0.0105 ≤ 0.01 + 0.001");
        assert!(!n.within(&at(0.9385, 0.001)), "0.0115 > 0.011");
        assert!(n.within(&at(0.969, 0.01)));
        let full = Judge { quick: false };
        assert!(full.number(&n, &at(0.95, 0.0)).starts_with("reproduced"));
        assert_eq!(full.number(&n, &at(0.93, 0.0)), "differs (-0.020)");
        assert_eq!(full.verdict(true), "**reproduced**");
        assert_eq!(full.verdict(false), "**differs**");
        let quick = Judge { quick: true };
        assert!(quick.number(&n, &at(0.95, 0.0)).starts_with("indicative"));
        assert!(quick.verdict(true).starts_with("indicative"));
    }

    #[test]
    fn every_figure_reads_cases_its_file_defines() {
        for fig in REGISTRY {
            if !fig.source.is_experiment() {
                continue;
            }
            let plan = Plan::from_toml(fig.text, fig.file, false, Some(1)).unwrap();
            fig.check_cases(&plan).unwrap();
        }
    }

    #[test]
    fn a_renamed_case_is_an_error_naming_file_and_label() {
        let fig = &cl_psf::FIGURE;
        let text = fig
            .text
            .replace("label = \"hudgin\"", "label = \"hudgin-renamed\"");
        let plan = Plan::from_toml(&text, fig.file, false, Some(1)).unwrap();
        let e = fig.check_cases(&plan).unwrap_err().to_string();
        assert!(
            e.contains("experiments/fig-cl-psf.toml") && e.contains("'hudgin'"),
            "{e}"
        );
    }

    #[test]
    fn ids_are_unique_and_found() {
        for (i, f) in REGISTRY.iter().enumerate() {
            assert!(
                REGISTRY[..i].iter().all(|g| g.id != f.id),
                "duplicate {}",
                f.id
            );
            assert_eq!(find(f.id).map(|g| g.id), Some(f.id));
        }
        assert!(find("fig-nope").is_none());
    }
}
