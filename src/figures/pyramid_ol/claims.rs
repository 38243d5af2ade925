//! ext-pyramid-ol's claims (paper §5; reference `pyramid.md` §3) and its table.

use super::{value, white_bands};
use crate::figures::{Claim, Judge, Outcome};
use crate::probe::ProbeResult;
use std::fmt::Write;

const CLOSED: &str = "closed-form";
const MEASURED: &str = "measured";
const GERCH: &str = "gerchberg 10 + PC";

/// The white bands entirely above `r` (their lower edge at or above it).
fn above(p: &ProbeResult, r: f64) -> Vec<String> {
    white_bands(p)
        .into_iter()
        .filter(|(_, lo, _)| *lo >= r)
        .map(|(b, _, _)| b)
        .collect()
}

fn err(p: &ProbeResult, r: f64, band: &str, model: &str, variant: &str) -> f64 {
    value(p, "relative_error", r, band, model, variant).unwrap_or(f64::NAN)
}

/// `R = 3` if run, else the first radius.
fn radius(p: &ProbeResult) -> Option<f64> {
    let rs = p.numbers("modulation_lambda_over_d")?;
    rs.iter()
        .copied()
        .find(|&r| r == 3.0)
        .or(rs.first().copied())
}

pub fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(p) = o.probe() else {
        return Vec::new();
    };
    let Some(r) = radius(p) else {
        return Vec::new();
    };
    let variants = p.distinct_texts("variant");
    let bands: Vec<String> = p.distinct_texts("band");
    let high = above(p, r);
    let mut out = Vec::new();
    // 1. The paper's claim: Gerchberg with the pyramid's model is the best extension in every band.
    let mut lines = Vec::new();
    let mut ok = true;
    for b in &bands {
        let (best, e) = variants
            .iter()
            .map(|v| (v.as_str(), err(p, r, b, CLOSED, v)))
            .fold(("", f64::INFINITY), |a, x| if x.1 < a.1 { x } else { a });
        let g = variants
            .iter()
            .filter(|v| v.starts_with("gerchberg"))
            .map(|v| err(p, r, b, CLOSED, v))
            .fold(f64::INFINITY, f64::min);
        ok &= g <= e + 1e-12;
        lines.push(format!("{b}: {best} {:.1} %", 100.0 * e));
    }
    out.push((
        format!("Paper §5: Gerchberg applies directly to the pyramid — with the pyramid's 2-D model it is the best extension in every band (R = {r}, open loop, noise-free)."),
        format!("best per band: {}", lines.join("; ")),
        judge.verdict(ok),
    ));
    // 2. The 2-D model is needed above R.
    if !high.is_empty() {
        let ratio = |m: &str| {
            high.iter()
                .map(|b| err(p, r, b, m, GERCH) / err(p, r, b, CLOSED, GERCH))
                .fold(f64::INFINITY, f64::min)
        };
        let (g, o1) = (ratio("gradient"), ratio("oomao-1d"));
        out.push((
            "pyramid.md §3: above R the pyramid's 2-D model is mandatory — with the gradient approximation or OOMAO's separable filter the error is 2–4× larger.".into(),
            format!(
                "{GERCH}, bands above R = {r}: error with the gradient ≥ {g:.2}×, with OOMAO 1-D ≥ {o1:.2}× the closed form's"
            ),
            judge.verdict(g >= 1.5 && o1 >= 1.5),
        ));
        // 3. Hudgin manufactures gradient-like data.
        let worse: Vec<String> = high
            .iter()
            .map(|b| {
                format!(
                    "{b}: {:.1} vs {:.1} %",
                    100.0 * err(p, r, b, CLOSED, "hudgin + PC"),
                    100.0 * err(p, r, b, CLOSED, "zero padding + PC")
                )
            })
            .collect();
        let all = high.iter().all(|b| {
            err(p, r, b, CLOSED, "hudgin + PC") > err(p, r, b, CLOSED, "zero padding + PC")
        });
        out.push((
            "pyramid.md §3: the Hudgin extension (copying x-slopes along their columns) assumes curl-free gradients, wrong for pyramid signals above R — worse than plain zero padding there.".into(),
            format!("closed form, Hudgin + PC vs zero padding + PC: {}", worse.join("; ")),
            judge.verdict(all),
        ));
    }
    // 4. Open loop needs the periodic condition or many iterations, as for the SH.
    if let Some(vk) = bands.iter().find(|b| b.starts_with("von")) {
        let g1 = err(p, r, vk, CLOSED, "gerchberg 1");
        let g1pc = err(p, r, vk, CLOSED, "gerchberg 1 + PC");
        let g10 = err(p, r, vk, CLOSED, "gerchberg 10");
        out.push((
            "Paper §4.1 with the pyramid: in open loop one Gerchberg iteration needs the periodic condition; ten do without it.".into(),
            format!(
                "von Kármán, closed form: Gerchberg 1 {:.1} %, 1 + PC {:.1} %, 10 {:.1} %",
                100.0 * g1,
                100.0 * g1pc,
                100.0 * g10
            ),
            judge.verdict(g1pc < 0.7 * g1 && g10 < 0.7 * g1),
        ));
    }
    // 6. Small modulation: the filter measured by pokes.
    let radii = p.distinct_numbers("modulation_lambda_over_d");
    let measured_at = |r: f64| {
        bands
            .iter()
            .all(|b| !err(p, r, b, MEASURED, GERCH).is_nan())
    };
    if let (Some(&r1), Some(&r0)) = (
        radii
            .iter()
            .find(|&&x| x > 0.0 && x <= 1.0 && measured_at(x)),
        radii.iter().find(|&&x| x == 0.0 && measured_at(x)),
    ) {
        let gap = bands
            .iter()
            .map(|b| err(p, r1, b, MEASURED, GERCH) / err(p, r1, b, CLOSED, GERCH) - 1.0)
            .fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
        let models = p.distinct_texts("model");
        let floor = bands
            .iter()
            .flat_map(|b| variants.iter().map(move |v| (b, v)))
            .flat_map(|(b, v)| models.iter().map(move |m| err(p, r0, b, m, v)))
            .filter(|e| !e.is_nan())
            .fold(f64::INFINITY, f64::min);
        let row = |r: f64, m: &str| {
            bands
                .iter()
                .map(|b| format!("{:.0}", 100.0 * err(p, r, b, m, GERCH)))
                .collect::<Vec<_>>()
                .join("/")
        };
        out.push((
            format!("Issue 35 item 3 (R ≲ 1): at R = {r1} the filter measured by pokes on the grid and the 2-D closed form reconstruct alike (within 2 %); unmodulated (R = 0) no shift-invariant filter reconstructs the pyramid's signals — every model and extension leaves more than half of the phase."),
            format!(
                "{GERCH}, R = {r1}: measured / closed form − 1 at most {:+.1} % over the bands; R = 0: lowest error of any model and extension {:.0} %, per band [%] closed form {}, measured {} (the measured filter removes the closed form's 44 % gain error, and with it the damping of the part no linear filter explains)",
                100.0 * gap,
                100.0 * floor,
                row(r0, CLOSED),
                row(r0, MEASURED)
            ),
            judge.verdict(gap.abs() <= 0.02 && floor > 0.5),
        ));
    }
    // 5. The edge ring.
    if let Some(top) = high.last() {
        let all = err(p, r, top, CLOSED, GERCH);
        let inner = value(p, "interior_relative_error", r, top, CLOSED, GERCH).unwrap_or(f64::NAN);
        out.push((
            "pyramid.md §3: at high ν the remaining error sits in the outer ring of pixels (the pyramid's non-local kernel above R), which no extension removes.".into(),
            format!(
                "band {top}, {GERCH}: {:.1} % over all valid pixels, {:.1} % inside r < 0.7",
                100.0 * all,
                100.0 * inner
            ),
            judge.verdict(inner < 0.5 * all),
        ));
    }
    out
}

/// Relative error [%] per band for every model and variant, each radius.
pub fn notes(o: &Outcome) -> String {
    let Some(p) = o.probe() else {
        return String::new();
    };
    let (variants, bands) = (p.distinct_texts("variant"), p.distinct_texts("band"));
    let radii = p.distinct_numbers("modulation_lambda_over_d");
    let mut s = String::from("\n");
    for r in radii {
        for m in p.distinct_texts("model") {
            if bands.iter().all(|b| err(p, r, b, &m, GERCH).is_nan()) {
                continue;
            }
            let _ = writeln!(
                s,
                "Relative rms error [%], R = {r} λ/D, model {m} (mean of the screens; interior r < 0.7 in brackets for Gerchberg 10 + PC):\n\n| variant | {} |\n|---|{}",
                bands.join(" | "),
                "---|".repeat(bands.len())
            );
            for v in &variants {
                let cells: Vec<String> = bands
                    .iter()
                    .map(|b| {
                        let e = 100.0 * err(p, r, b, &m, v);
                        match value(p, "interior_relative_error", r, b, &m, v) {
                            Some(i) if v == GERCH => format!("{e:.1} ({:.1})", 100.0 * i),
                            _ => format!("{e:.1}"),
                        }
                    })
                    .collect();
                let _ = writeln!(s, "| {v} | {} |", cells.join(" | "));
            }
            s.push('\n');
        }
    }
    s
}
