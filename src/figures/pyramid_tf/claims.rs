//! ext-pyramid-tf's claims (reference `pyramid.md` §2.2–2.3) and its measured table.

use super::{col, radii, rows};
use crate::figures::{Claim, Judge, Outcome};
use crate::probe::ProbeResult;
use std::fmt::Write;

/// How far (λ/D) from a kink of the closed form — `|ν| = R`, `|ν_x| = R`, `|ν_y| = R` — diffraction
/// rounds it (reference §2.3).
const KINK_MARGIN: f64 = 1.0;

/// Whether `ν` is at least [`KINK_MARGIN`] from every kink of radius `r`.
fn away_from_kinks(nu_x: f64, nu_y: f64, r: f64) -> bool {
    let norm = nu_x.hypot(nu_y);
    [norm, nu_x.abs(), nu_y.abs()]
        .iter()
        .all(|v| (v - r).abs() >= KINK_MARGIN)
}

/// `measured / model − 1` over the rows `idx`.
fn deviations(p: &ProbeResult, idx: &[usize], model: &str) -> Vec<f64> {
    let (m, c) = (col(p, "tf_x"), col(p, model));
    idx.iter().map(|&i| m[i] / c[i] - 1.0).collect()
}

fn all_rows(p: &ProbeResult) -> Vec<usize> {
    (0..p.len()).collect()
}

pub fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(p) = o.probe() else {
        return Vec::new();
    };
    let (r, nx, ny) = (
        col(p, "modulation_lambda_over_d"),
        col(p, "nu_x"),
        col(p, "nu_y"),
    );
    let mut out = Vec::new();
    // 1. The closed form away from the kinks, R ≥ 3.
    let far: Vec<usize> = all_rows(p)
        .into_iter()
        .filter(|&i| r[i] >= 3.0 && away_from_kinks(nx[i], ny[i], r[i]))
        .collect();
    let dev = deviations(p, &far, "closed_form_x");
    if let Some(worst) = dev
        .iter()
        .copied()
        .reduce(|a, b| if b.abs() > a.abs() { b } else { a })
    {
        let mean = dev.iter().map(|d| d.abs()).sum::<f64>() / dev.len() as f64;
        out.push((
            "pyramid.md §2.3: for R ≥ 3 the 2-D closed form /η (pixel sinc included) is within 5 % of the diffractive pyramid's |TF_x| on the axis, the diagonal and ν_y = 6, except within 1 λ/D of its kinks (|ν| = R, |ν_x| = R, |ν_y| = R).".into(),
            format!(
                "{} frequencies: mean |measured/closed form − 1| {:.1} %, worst {:+.1} %",
                dev.len(),
                100.0 * mean,
                100.0 * worst
            ),
            judge.verdict(worst.abs() <= 0.05),
        ));
    }
    // 2. OOMAO's separable filter off the axis.
    let diag: Vec<usize> = all_rows(p)
        .into_iter()
        .filter(|&i| r[i] >= 3.0 && nx[i] == ny[i] && nx[i].hypot(ny[i]) >= r[i] + KINK_MARGIN)
        .collect();
    if !diag.is_empty() {
        let (m, o1) = (col(p, "tf_x"), col(p, "oomao_1d_x"));
        let ratios: Vec<f64> = diag.iter().map(|&i| o1[i] / m[i]).collect();
        let (lo, hi) = ratios
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        out.push((
            "pyramid.md §2.3: OOMAO's separable filter is 2× too high off the axes — on the diagonal beyond |ν| = R the pyramid gives half of the axis response, W = 1/2.".into(),
            format!(
                "OOMAO 1-D / measured on the diagonal, R ≥ 3, |ν| ≥ R + 1: {lo:.2}–{hi:.2} ({} frequencies)",
                ratios.len()
            ),
            judge.verdict(lo >= 1.7 && hi <= 2.3),
        ));
    }
    // 3. The gradient approximation above R.
    let above: Vec<usize> = all_rows(p)
        .into_iter()
        .filter(|&i| r[i] >= 1.0 && ny[i] == 0.0 && nx[i] >= 2.0 * r[i] && nx[i] <= 3.0 * r[i])
        .collect();
    if !above.is_empty() {
        let (m, g) = (col(p, "tf_x"), col(p, "gradient_x"));
        let ratios: Vec<f64> = above.iter().map(|&i| g[i] / m[i]).collect();
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        out.push((
            "pyramid.md §2.2: the pyramid is a gradient sensor only for ν ≪ R — above R its response saturates, so on the axis at 2R–3R the gradient approximation overestimates it by (2/π)·ν/R (4/π = 1.27 at 2R, 1.9 at 3R).".into(),
            format!(
                "gradient / measured on the axis at 2R ≤ ν_x ≤ 3R: at least {lo:.2} ({} frequencies)",
                ratios.len()
            ),
            judge.verdict(lo >= 1.2),
        ));
    }
    // 4. The unmodulated pyramid's cross.
    let unmod = |line: &str| -> Vec<usize> {
        rows(p, 0.0, line)
            .into_iter()
            .filter(|&i| nx[i] >= 2.0)
            .collect()
    };
    let (axis, diag0) = (unmod("axis"), unmod("diagonal"));
    if !axis.is_empty() && !diag0.is_empty() {
        let mean = |idx: &[usize], c: &str| {
            idx.iter().map(|&i| col(p, c)[i]).sum::<f64>() / idx.len() as f64
        };
        let ratio = mean(&diag0, "tf_x") / mean(&axis, "tf_x");
        out.push((
            "pyramid.md §2.2–2.3: unmodulated, the pyramid's response is a cross — off the axis about half of its response on the axis (measured ratio ≈ 0.56, model 0.5).".into(),
            format!(
                "R = 0, ν_x ≥ 2: mean |TF_x| {:.3} on the axis, {:.3} on the diagonal, ratio {ratio:.2}; the closed form's level 1/η (global η) is {:.3} on the axis, {:.0} % above the measured one",
                mean(&axis, "tf_x"),
                mean(&diag0, "tf_x"),
                mean(&axis, "closed_form_x"),
                100.0 * (mean(&axis, "closed_form_x") / mean(&axis, "tf_x") - 1.0)
            ),
            judge.verdict((0.45..=0.65).contains(&ratio)),
        ));
    }
    // 5. No real part.
    let ph = col(p, "phase_x_deg");
    let tf = col(p, "tf_x");
    let worst = (0..p.len())
        .filter(|&i| tf[i] > 0.05)
        .map(|i| (ph[i].abs() - 90.0).abs())
        .fold(0.0, f64::max);
    out.push((
        "pyramid.md §2.1: the linear response is purely imaginary (±90°) — the convolutive model's G = (i/η)·W.".into(),
        format!("largest |phase| − 90° where |TF_x| > 0.05: {worst:.2}°"),
        judge.verdict(worst <= 2.0),
    ));
    out
}

/// Measured against the closed form at the reference's frequencies, every radius.
pub fn notes(o: &Outcome) -> String {
    let Some(p) = o.probe() else {
        return String::new();
    };
    let (r, nx, ny) = (
        col(p, "modulation_lambda_over_d"),
        col(p, "nu_x"),
        col(p, "nu_y"),
    );
    let mut s = String::from(
        "\nMeasured |TF_x| / 2-D closed form / OOMAO 1-D (pixel sinc included; interior pixels), at some of the frequencies of pyramid.md §2.3:\n\n| R | η | ν | measured | closed form | OOMAO 1-D | gradient |\n|---|---|---|---|---|---|---|\n",
    );
    let shown = [
        (0.5, 0.0),
        (1.0, 0.0),
        (3.0, 0.0),
        (5.0, 0.0),
        (10.0, 0.0),
        (19.0, 0.0),
        (2.0, 2.0),
        (3.0, 3.0),
        (10.0, 10.0),
        (0.5, 6.0),
        (1.0, 6.0),
    ];
    for rr in radii(p) {
        for i in 0..p.len() {
            if r[i] == rr && shown.contains(&(nx[i], ny[i])) {
                let _ = writeln!(
                    s,
                    "| {rr} | {:.3} | ({}, {}) | {:.3} | {:.3} | {:.3} | {:.3} |",
                    col(p, "eta")[i],
                    nx[i],
                    ny[i],
                    col(p, "tf_x")[i],
                    col(p, "closed_form_x")[i],
                    col(p, "oomao_1d_x")[i],
                    col(p, "gradient_x")[i]
                );
            }
        }
    }
    s.push_str("\nThe convolutive model of §2.1 is not computed here (the closed form is its point-PSF limit); the full table is `results/tables/ext-pyramid-tf.csv`.\n");
    s
}
