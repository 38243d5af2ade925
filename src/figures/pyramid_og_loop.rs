//! Beyond the paper (issue 35, P5; reference `pyramid.md` §4): the pyramid's closed loop with and
//! without optical-gain compensation from the modulation camera, over the integrator gain
//! (`experiments/ext-pyramid-og-loop.toml`).

use super::common::{paired_difference, seeds_note, signed_points, strehl_by_seed};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-og-loop");

const PLAIN: &str = "gain";
const OG: &str = "gain og";
const PLAIN_12: &str = "gain magnitude 12";
const OG_12: &str = "gain og magnitude 12";
/// The paper's loop gain, where the compensation is judged.
const PAPER_GAIN: f64 = 0.5;

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-og-loop",
    title: "ext-pyramid-og-loop — the pyramid's optical gains in closed loop: compensation from the modulation camera against a gain scan",
    what: "paper's closed loop with a 40×40 pyramid (R 3), magnitude 8 and 12: K Strehl over the loop gain with and without the final filter divided by the modulation camera's optical gains",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[PLAIN, OG, PLAIN_12, OG_12],
    images: &["ext-pyramid-og-loop.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-pyramid-og-loop")?, dir),
    claims,
    notes,
};

fn gain(s: &PointSummary) -> f64 {
    s.first.config.loop_.gain
}

/// The case's points by loop gain.
fn points<'a>(r: &'a ExperimentResult, case: &str) -> Vec<&'a PointSummary> {
    let mut v: Vec<_> = r.summary.iter().filter(|s| s.case == case).collect();
    v.sort_by(|a, b| gain(a).total_cmp(&gain(b)));
    v
}

fn at<'a>(r: &'a ExperimentResult, case: &str, g: f64) -> Option<&'a PointSummary> {
    points(r, case)
        .into_iter()
        .find(|s| (gain(s) - g).abs() < 1e-9)
}

/// The point of the case with the highest mean K Strehl.
fn best<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    points(r, case)
        .into_iter()
        .max_by(|a, b| a.long_strehl.mean.total_cmp(&b.long_strehl.mean))
}

fn strehl_curve(label: &str, color: plotters::style::RGBColor, pts: &[&PointSummary]) -> Curve {
    let mut c = Curve::new(label, color);
    for s in pts {
        let st = s.long_strehl;
        c.points.push((gain(s), st.mean));
        c.band.push((gain(s), st.lo(), st.hi()));
    }
    c
}

/// The seeds' mean optical-gain profile along `ν_x` of a point, and `e^{−σ²}` of its mean residual
/// variance at the WFS wavelength.
fn og_profile(r: &ExperimentResult, p: &PointSummary) -> (Vec<(f64, f64)>, f64) {
    let recs: Vec<_> = r
        .records
        .iter()
        .filter(|x| x.point == p.point && !x.output.optical_gains.is_empty())
        .collect();
    let mut mean: Vec<(f64, f64)> = Vec::new();
    for x in &recs {
        for (i, &(nu, og)) in x.output.optical_gains.iter().enumerate() {
            if i == mean.len() {
                mean.push((nu, 0.0));
            }
            mean[i].1 += og / recs.len() as f64;
        }
    }
    let var = recs
        .iter()
        .map(|x| x.output.residual_var_wfs_rad2)
        .sum::<f64>()
        / recs.len().max(1) as f64;
    (mean, (-var).exp())
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let strehl_panel = |magnitude: u32, plain: &str, og: &str| {
        let mut p = Panel {
            title: format!("magnitude {magnitude} ({})", seeds_note(r)),
            x_label: "integrator gain g (nominal)".into(),
            y_label: "long-exposure K Strehl".into(),
            legend_upper_left: magnitude > 8,
            ..Panel::default()
        };
        let mut c = strehl_curve("calibration filter", PALETTE[0], &points(r, plain));
        c.dashed = true;
        p.curves.push(c);
        p.curves.push(strehl_curve(
            "÷ OG (modulation camera)",
            PALETTE[1],
            &points(r, og),
        ));
        p
    };
    let left = strehl_panel(8, PLAIN, OG);
    let middle = strehl_panel(12, PLAIN_12, OG_12);
    let mut right = Panel {
        title: format!("optical gains at g = {PAPER_GAIN} (ν_y = 0)"),
        x_label: "ν_x [cycles per pupil]".into(),
        y_label: "optical gain (last estimate of the run)".into(),
        ..Panel::default()
    };
    for (i, (case, label)) in [(OG, "magnitude 8"), (OG_12, "magnitude 12")]
        .into_iter()
        .enumerate()
    {
        if let Some(p) = at(r, case, PAPER_GAIN) {
            let (profile, marechal) = og_profile(r, p);
            let mut c = Curve::new(label, PALETTE[i + 2]);
            c.points = profile.into_iter().filter(|&(nu, _)| nu > 0.0).collect();
            right.curves.push(c);
            right.hlines.push((
                format!("{label}: e^(−σ²) = {marechal:.3}"),
                marechal,
                PALETTE[i + 2],
            ));
        }
    }
    line_figure(
        &dir.join("ext-pyramid-og-loop"),
        "The pyramid's optical gains in the paper's closed loop (40×40, R 3, Gerchberg 2)",
        &[left, middle, right],
        (600, 560),
    )
}

/// `a − b` in K-Strehl points, paired by seed.
fn gap(r: &ExperimentResult, a: &PointSummary, b: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, a), &strehl_by_seed(r, b))
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let (Some(plain), Some(og), Some(top)) = (
        at(r, PLAIN, PAPER_GAIN),
        at(r, OG, PAPER_GAIN),
        best(r, PLAIN),
    ) && let (Some(won), Some(scan)) = (gap(r, og, plain), gap(r, top, plain))
    {
        let share = won.mean / scan.mean;
        out.push((
            "pyramid.md §6 P5: at the paper's gain 0.5 (magnitude 8), dividing the final filter by the modulation camera's optical gains recovers most (at least half) of what the best single gain of a scan gains.".into(),
            format!(
                "g 0.5: {} → {} compensated ({} points); best of the scan g {:.1}: {} ({} points); recovered {:.0} %",
                pct(&plain.long_strehl),
                pct(&og.long_strehl),
                signed_points(&won),
                gain(top),
                pct(&top.long_strehl),
                signed_points(&scan),
                100.0 * share
            ),
            judge.verdict(scan.mean > 0.0 && share >= 0.5),
        ));
    }
    for (magnitude, plain, og) in [(8, PLAIN, OG), (12, PLAIN_12, OG_12)] {
        if let (Some(top), Some(top_og)) = (best(r, plain), best(r, og))
            && let Some(d) = gap(r, top_og, top)
        {
            out.push((
                format!("pyramid.md §4 at magnitude {magnitude}: compensated, the loop's best nominal gain is lower (the optical gain no longer lowers the effective one) and its best K Strehl is at least the uncompensated scan's."),
                format!(
                    "best gain: calibration filter {:.1} ({}), compensated {:.1} ({}); difference {} points, paired by seed",
                    gain(top),
                    pct(&top.long_strehl),
                    gain(top_og),
                    pct(&top_og.long_strehl),
                    signed_points(&d)
                ),
                judge.verdict(gain(top_og) < gain(top) && d.mean + d.ci95 >= 0.0),
            ));
        }
    }
    if let Some(p) = at(r, OG, PAPER_GAIN) {
        let (profile, marechal) = og_profile(r, p);
        if let Some(&(nu, og)) = profile.iter().find(|&&(nu, _)| nu > 0.0) {
            out.push((
                "pyramid.md §4 rule of thumb in closed loop: at low ν the optical gain the modulation camera predicts is e^(−σ²) of the residual plus 0.01–0.06.".into(),
                format!(
                    "magnitude 8, g 0.5: OG({nu:.2}, 0) {og:.3}, e^(−σ²) {marechal:.3}: {:+.3}",
                    og - marechal
                ),
                judge.verdict((0.0..=0.06).contains(&(og - marechal))),
            ));
        }
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | gain | K Strehl [%] | residual [nm] | diverged runs |\n|---|---|---|---|---|\n",
    );
    for case in [PLAIN, OG, PLAIN_12, OG_12] {
        for p in points(r, case) {
            let _ = writeln!(
                s,
                "| {} | {:.1} | {} | {:.1} ± {:.1} | {} |",
                p.case,
                gain(p),
                pct(&p.long_strehl),
                p.residual_rms_nm.mean,
                p.residual_rms_nm.ci95,
                p.unconverged
            );
        }
    }
    if let (Some(plain), Some(og)) = (at(r, PLAIN_12, PAPER_GAIN), at(r, OG_12, PAPER_GAIN)) {
        let (profile, marechal) = og_profile(r, og);
        if let Some(&(nu, g)) = profile.iter().find(|&&(nu, _)| nu > 0.0) {
            let _ = write!(
                s,
                "\nAt magnitude 12 the residual is large (e^(−σ²) {marechal:.3} at the WFS \
                 wavelength) and the modulation camera gives OG({nu:.2}, 0) = {g:.3}: dividing the \
                 filter by it at g {PAPER_GAIN} takes K Strehl from {} to {}. The compensation \
                 restores the nominal effective gain, which is too high where noise dominates; a \
                 compensated loop needs its gain chosen again (per mode, issue 36's optimized \
                 gains).\n",
                pct(&plain.long_strehl),
                pct(&og.long_strehl)
            );
        }
    }
    s.push_str(
        "\nThe compensated runs start on the calibration filter; the modulation camera images the \
         residual every 5 frames and the final filter is divided by the estimate every 50 frames \
         (so from frame 50 of the 230). The optical gain of a cell is the sky response projected \
         on the calibration's over the x and y signals, clipped to [0.1, 2].\n",
    );
    s
}
