//! Beyond the paper (issue 35, P3; paper §5): the Fourier reconstructor's open-loop error on
//! pyramid signals by band of spatial frequency, every extension and response model
//! (`experiments/ext-pyramid-ol.toml`, [`crate::probe::pyramid_ol`]).

mod claims;

use super::plot::{Curve, PALETTE, Panel, save};
use super::pyramid_tf::Grid;
use super::{Figure, Outcome, Source};
use crate::experiment_file;
use crate::probe::ProbeResult;
use crate::probe::pyramid_ol::run;
use plotters::style::RGBColor;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-ol");

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-ol",
    title: "ext-pyramid-ol — the paper's §5 claim: Gerchberg on pyramid signals, open loop",
    what: "40×40 pyramid R 0, 1, 3 and 10, noise-free open loop: relative error by band for every extension with the 2-D closed form, OOMAO's 1-D filter, the gradient and (R ≤ 1) the filter measured by pokes",
    file: FILE.0,
    text: FILE.1,
    source: Source::Probe(run),
    cases: &[],
    images: &["ext-pyramid-ol.png"],
    numbers: &[],
    draw,
    claims: claims::claims,
    notes: claims::notes,
};

/// The probe's value of `column` at `(R, band, model, variant)`.
pub(crate) fn value(
    p: &ProbeResult,
    column: &str,
    r: f64,
    band: &str,
    model: &str,
    variant: &str,
) -> Option<f64> {
    let (rs, b, m, v) = (
        p.numbers("modulation_lambda_over_d")?,
        p.texts("band")?,
        p.texts("model")?,
        p.texts("variant")?,
    );
    let i =
        (0..p.len()).find(|&i| rs[i] == r && b[i] == band && m[i] == model && v[i] == variant)?;
    p.numbers(column).map(|c| c[i])
}

/// The white bands `(label, lo, hi)`.
pub(crate) fn white_bands(p: &ProbeResult) -> Vec<(String, f64, f64)> {
    p.distinct_texts("band")
        .into_iter()
        .filter_map(|b| {
            let (lo, hi) = b.split_once('–')?;
            Some((b.clone(), lo.parse().ok()?, hi.parse().ok()?))
        })
        .collect()
}

fn curve(p: &ProbeResult, label: String, color: RGBColor, key: (&str, f64, &str, &str)) -> Curve {
    let mut c = Curve::new(label, color);
    c.points = white_bands(p)
        .iter()
        .filter_map(|(b, lo, hi)| {
            value(p, key.0, key.1, b, key.2, key.3).map(|e| (0.5 * (lo + hi), 100.0 * e))
        })
        .collect();
    c
}

/// A log-error panel; the legend goes where `y_range` leaves room.
fn base(title: String, y_range: (f64, f64), legend_upper_left: bool) -> Panel {
    Panel {
        title,
        x_label: "band centre [cycles/pupil]".into(),
        y_label: "relative rms error [%]".into(),
        log_y: true,
        y_range: Some(y_range),
        legend_upper_left,
        ..Panel::default()
    }
}

/// A variant's colour and dash: by method, dashed for Gerchberg without the periodic condition.
fn style(variant: &str) -> (RGBColor, bool) {
    let pc = variant.ends_with("+ PC");
    let c = match variant.split(" +").next().unwrap_or(variant) {
        "none" => 6,
        "zero padding" => 1,
        "hudgin" => 2,
        "edge" => 3,
        "gerchberg 1" => 5,
        "gerchberg 3" => 4,
        _ => 0,
    };
    (PALETTE[c], variant.starts_with("gerchberg") && !pc)
}

fn draw(o: &Outcome, dir: &Path) -> anyhow::Result<()> {
    let p = o
        .probe()
        .ok_or_else(|| anyhow::anyhow!("ext-pyramid-ol needs its probe's result"))?;
    let variants = p.distinct_texts("variant");
    let radii = p.distinct_numbers("modulation_lambda_over_d");
    let mut panels = Vec::new();
    for &r in &radii {
        let mut a = base(
            format!("R = {r} λ/D: extensions, 2-D closed form (dashed: Gerchberg without PC)"),
            (0.5, 150.0),
            false,
        );
        for v in &variants {
            let (color, dashed) = style(v);
            let mut c = curve(p, v.clone(), color, ("relative_error", r, "closed-form", v));
            c.dashed = dashed;
            a.curves.push(c);
        }
        a.vlines.push(("ν = R".into(), r));
        let mut b = base(
            format!("R = {r} λ/D: response models (dashed: interior r < 0.7)"),
            (0.3, 400.0),
            true,
        );
        for (i, (m, v)) in [
            ("closed-form", "gerchberg 10 + PC"),
            ("oomao-1d", "gerchberg 10 + PC"),
            ("gradient", "gerchberg 10 + PC"),
            ("closed-form", "hudgin + PC"),
            ("gradient", "hudgin + PC"),
            ("measured", "gerchberg 10 + PC"),
        ]
        .into_iter()
        .enumerate()
        {
            let bands = white_bands(p);
            if bands
                .first()
                .is_none_or(|(band, _, _)| value(p, "relative_error", r, band, m, v).is_none())
            {
                continue;
            }
            b.curves.push(curve(
                p,
                format!("{m}, {v}"),
                PALETTE[i],
                ("relative_error", r, m, v),
            ));
            if i == 0 {
                let mut c = curve(
                    p,
                    format!("{m}, {v}, interior"),
                    PALETTE[i],
                    ("interior_relative_error", r, m, v),
                );
                c.dashed = true;
                b.curves.push(c);
            }
        }
        b.vlines.push(("ν = R".into(), r));
        panels.push(a);
        panels.push(b);
    }
    save(
        &dir.join("ext-pyramid-ol"),
        (2 * 800, radii.len() as u32 * 600 + 40),
        &Grid(
            "Pyramid, open loop, noise-free: reconstruction error of white-band test phases (40×40, window 3)",
            &panels,
            2,
        ),
    )
}
