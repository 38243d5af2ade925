//! Beyond the paper (issue 14): the paper's three closed-loop numbers under each convention it
//! leaves open (`experiments/ext-conventions.toml`), with two Strehl estimators — ours (the mean
//! of the instantaneous on-axis Strehl over the exposure) and OOMAO imager's `Σ|OTF|/Σ|OTF_DL|`
//! of the long-exposure PSF.

use super::cl_strehl::NUMBERS;
use super::plot::{PALETTE, Painter, category_chart, category_legend, err, save};
use super::{Claim, Figure, Judge, Outcome, PaperNumber, Source, expect_experiment};
use crate::experiment_file;
use crate::results::{ExperimentResult, Stat};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write;

const FILE: (&str, &str) = experiment_file!("ext-conventions");

/// The reconstructors of the paper's three closed-loop numbers, with the quantity of each.
pub const RECONSTRUCTORS: [(&str, &str); 3] = [
    ("hudgin", "cl_hudgin"),
    ("gerchberg 2", "cl_gerchberg"),
    ("zero padding", "cl_zeropad_large"),
];

/// The conventions, in the order of the figure (labels are `"<reconstructor> | <convention>"`).
pub const CONVENTIONS: [&str; 10] = [
    "baseline",
    "psf pad 4",
    "warm-up 0",
    "exposure 1000",
    "delay 2",
    "gain 0.3",
    "wind 10 m per s",
    "fov 4 lambda per d",
    "threshold 6 e",
    "no read noise",
];

const CASES: [&str; 30] = [
    "hudgin | baseline",
    "gerchberg 2 | baseline",
    "zero padding | baseline",
    "hudgin | psf pad 4",
    "gerchberg 2 | psf pad 4",
    "zero padding | psf pad 4",
    "hudgin | warm-up 0",
    "gerchberg 2 | warm-up 0",
    "zero padding | warm-up 0",
    "hudgin | exposure 1000",
    "gerchberg 2 | exposure 1000",
    "zero padding | exposure 1000",
    "hudgin | delay 2",
    "gerchberg 2 | delay 2",
    "zero padding | delay 2",
    "hudgin | gain 0.3",
    "gerchberg 2 | gain 0.3",
    "zero padding | gain 0.3",
    "hudgin | wind 10 m per s",
    "gerchberg 2 | wind 10 m per s",
    "zero padding | wind 10 m per s",
    "hudgin | fov 4 lambda per d",
    "gerchberg 2 | fov 4 lambda per d",
    "zero padding | fov 4 lambda per d",
    "hudgin | threshold 6 e",
    "gerchberg 2 | threshold 6 e",
    "zero padding | threshold 6 e",
    "hudgin | no read noise",
    "gerchberg 2 | no read noise",
    "zero padding | no read noise",
];

/// Our on-axis and the OTF-based long-exposure Strehl of one reconstructor under one convention.
fn strehls(r: &ExperimentResult, recon: &str, convention: &str) -> Option<(Stat, Option<Stat>)> {
    let label = format!("{recon} | {convention}");
    r.summary
        .iter()
        .find(|s| s.case == label)
        .map(|s| (s.long_strehl, s.long_strehl_otf))
}

fn paper(quantity: &str) -> &'static PaperNumber {
    PaperNumber::find(NUMBERS, quantity).expect("the closed-loop numbers")
}

/// Whether all three numbers reproduce the paper under `convention` with estimator `pick`.
fn reproduces(
    r: &ExperimentResult,
    convention: &str,
    pick: impl Fn((Stat, Option<Stat>)) -> Option<Stat>,
) -> Option<bool> {
    RECONSTRUCTORS
        .iter()
        .map(|(recon, q)| {
            strehls(r, recon, convention)
                .and_then(&pick)
                .map(|s| paper(q).within(&s))
        })
        .collect::<Option<Vec<bool>>>()
        .map(|v| v.iter().all(|&b| b))
}

fn pct(s: &Stat) -> String {
    format!("{:.1} ± {:.1}", 100.0 * s.mean, 100.0 * s.ci95)
}

struct Dots<'a> {
    r: &'a ExperimentResult,
}

impl Painter for Dots<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let n = CONVENTIONS.len() as f64;
        let low = RECONSTRUCTORS
            .iter()
            .flat_map(|(recon, _)| CONVENTIONS.iter().filter_map(|c| strehls(self.r, recon, c)))
            .map(|(a, _)| a.lo())
            .filter(|v| v.is_finite())
            .fold(0.94f64, f64::min);
        // A diverging loop (Hudgin over 1000 frames) would flatten the rest: the axis stops at
        // 0.89 and such a point is written at the bottom with its value.
        let y0 = (((low - 0.005) * 100.0).floor() / 100.0).max(0.89);
        let mut chart = category_chart(
            root,
            "The paper's closed-loop K Strehl under each open convention (filled: on-axis, ours; open: Σ|OTF| estimator, OOMAO's)",
            &CONVENTIONS,
            y0..0.99,
            "long-exposure K Strehl",
        )?;
        for (k, (recon, q)) in RECONSTRUCTORS.iter().enumerate() {
            let color = PALETTE[k];
            let p = paper(q).paper;
            chart
                .draw_series(DashedLineSeries::new(
                    [(-0.5, p), (n - 0.5, p)],
                    6,
                    4,
                    color.stroke_width(1),
                ))
                .map_err(err)?
                .label(format!("{recon}: paper {:.1} % (dashed)", 100.0 * p))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2))
                });
            let dx = (k as f64 - 1.0) * 0.22;
            let pts: Vec<(f64, Stat, Option<Stat>)> = CONVENTIONS
                .iter()
                .enumerate()
                .filter_map(|(i, c)| strehls(self.r, recon, c).map(|(a, o)| (i as f64 + dx, a, o)))
                .collect();
            let (on, off): (Vec<_>, Vec<_>) = pts.iter().partition(|(_, a, _)| a.mean >= y0);
            chart
                .draw_series(on.iter().map(|(x, a, _)| {
                    let (lo, hi) = (a.lo().max(y0), a.hi().max(y0));
                    ErrorBar::new_vertical(*x - 0.04, lo, a.mean, hi, color.filled(), 6)
                }))
                .map_err(err)?;
            chart
                .draw_series(
                    on.iter()
                        .map(|(x, a, _)| Circle::new((*x - 0.04, a.mean), 4, color.filled())),
                )
                .map_err(err)?;
            chart
                .draw_series(on.iter().filter_map(|(x, _, o)| {
                    o.filter(|o| o.mean >= y0)
                        .map(|o| TriangleMarker::new((*x + 0.04, o.mean), 5, color.stroke_width(2)))
                }))
                .map_err(err)?;
            chart
                .draw_series(off.iter().map(|(x, a, _)| {
                    Text::new(
                        format!("↓ {:.1} %", 100.0 * a.mean),
                        (*x - 0.2, y0 + 0.002),
                        ("sans-serif", 14).into_font().color(&color),
                    )
                }))
                .map_err(err)?;
        }
        category_legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}

fn draw(o: &Outcome, dir: &std::path::Path) -> anyhow::Result<()> {
    let r = expect_experiment(o, "ext-conventions")?;
    save(&dir.join("ext-conventions"), (1400, 700), &Dots { r })
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for c in CONVENTIONS {
        let ours: Vec<String> = RECONSTRUCTORS
            .iter()
            .filter_map(|(recon, _)| {
                strehls(r, recon, c).map(|(a, o)| {
                    format!(
                        "{recon} {} % (Σ|OTF| {})",
                        pct(&a),
                        o.map_or("—".into(), |o| format!("{} %", pct(&o)))
                    )
                })
            })
            .collect();
        if ours.is_empty() {
            continue;
        }
        let on_axis = reproduces(r, c, |(a, _)| Some(a)).unwrap_or(false);
        let otf = reproduces(r, c, |(_, o)| o).unwrap_or(false);
        out.push((
            format!("Under \"{c}\", the paper's three closed-loop numbers (Hudgin 95.4 %, Gerchberg 96.9 %, zero padding 96.5 %; within 0.01 + CI)."),
            ours.join("; "),
            format!(
                "on-axis: {}; Σ|OTF|: {}",
                judge.verdict(on_axis),
                judge.verdict(otf)
            ),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut md = String::from(
        "\nThe conventions table (K Strehl %, mean ± 95 % CI; on-axis (ours) / Σ|OTF| (OOMAO imager); Δ: on-axis change from the baseline, points):\n\n| convention | Hudgin (paper 95.4) | Gerchberg 2 it (paper 96.9) | zero padding n = 16 (paper 96.5) |\n|---|---|---|---|\n",
    );
    for c in CONVENTIONS {
        let _ = write!(md, "| {c} |");
        for (recon, _) in RECONSTRUCTORS {
            let cell = strehls(r, recon, c).map_or("—".into(), |(a, o)| {
                let base = strehls(r, recon, "baseline").map(|b| b.0.mean);
                format!(
                    "{} / {}{}",
                    pct(&a),
                    o.map_or("—".into(), |o| pct(&o)),
                    base.map_or(String::new(), |b| format!(
                        " (Δ {:+.1})",
                        100.0 * (a.mean - b)
                    ))
                )
            });
            let _ = write!(md, " {cell} |");
        }
        md.push('\n');
    }
    md
}

pub const FIGURE: Figure = Figure {
    id: "ext-conventions",
    title: "ext-conventions — the paper's closed-loop numbers under each open convention",
    what: "the three closed-loop numbers under each convention the paper leaves open, two Strehl estimators",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-conventions.png"],
    numbers: &[],
    draw,
    claims,
    notes,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The declared cases are every (convention, reconstructor) pair the figure reads.
    #[test]
    fn the_declared_cases_are_the_convention_reconstructor_pairs() {
        let expected: Vec<String> = CONVENTIONS
            .iter()
            .flat_map(|c| {
                RECONSTRUCTORS
                    .iter()
                    .map(move |(r, _)| format!("{r} | {c}"))
            })
            .collect();
        assert_eq!(CASES.to_vec(), expected);
    }
}
