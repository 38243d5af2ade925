//! Beyond the paper (issue 36, fourier-control.md §6 E5): raw contrast behind a perfect
//! coronagraph with the integrator's best gain, OFC and PFC; the servo-lag halo along the wind
//! (`experiments/ext-control-contrast.toml`).

use super::common::{by_seed, paired_difference, seeds_note};
use super::plot::{Curve, Heat, PALETTE, Panel, heat_figure, line_figure};
use super::scan::{self, gain_cell, sorted_points, values, wind_speed as speed};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, pct};
use crate::experiment::JobRecord;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use crate::science::wedge_profile;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-control-contrast");

const INT: &str = "integrator";
const OFC: &str = "ofc";
const PFC: &str = "pfc";
const CASES: [(&str, &str); 3] = [(INT, "integrator, best gain"), (OFC, "OFC"), (PFC, "PFC")];
/// Half width of the wedges along and across the wind, degrees.
const WEDGE_DEG: f64 = 20.0;
/// The separations of the anchors (Keck, van Kooten et al. 2022: ×2 at 3 λ/D, ×3 over 3–7).
const BAND: (f64, f64) = (3.0, 7.0);

pub const FIGURE: Figure = Figure {
    id: "ext-control-contrast",
    title: "ext-control-contrast — raw contrast behind a perfect coronagraph with the best integrator gain, OFC and PFC",
    what: "paper's 8 m, 40×40 loop, one layer along +x at 20 and 40 m/s, delay 2 frames, magnitude 8, perfect coronagraph in K: raw contrast along and across the wind out to the control radius, and the coronagraphic images",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[INT, OFC, PFC],
    images: &["ext-control-contrast.png", "ext-control-contrast-maps.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-control-contrast")?, dir),
    claims,
    notes,
};

fn wind_deg(r: &ExperimentResult) -> f64 {
    r.records[0].config.atmosphere.layers[0].wind_direction_deg
}

fn best_at<'a>(r: &'a ExperimentResult, case: &str, v: f64) -> Option<&'a PointSummary> {
    scan::best_at(r, case, speed, v)
}

/// The control radius `D/(2d)` in λ/D.
fn control_radius(r: &ExperimentResult) -> f64 {
    r.records[0].config.wfs.n_lenslets as f64 / 2.0
}

/// Profile of a point's seed-mean image along (`across = false`) or across the wind.
fn profile(r: &ExperimentResult, p: &PointSummary, across: bool) -> Vec<(f64, f64)> {
    let pad = p.first.config.science.psf_pad;
    let axis = wind_deg(r) + if across { 90.0 } else { 0.0 };
    r.mean_psf(p.point).map_or(Vec::new(), |img| {
        wedge_profile(&img, pad, control_radius(r), axis, WEDGE_DEG)
    })
}

/// Mean raw contrast of one record's image over `BAND`, along (or across) the wind.
fn band_contrast(x: &JobRecord, axis_deg: f64) -> Option<f64> {
    let img = x.psf.as_ref()?;
    let prof = wedge_profile(img, x.config.science.psf_pad, BAND.1, axis_deg, WEDGE_DEG);
    let v: Vec<f64> = prof
        .iter()
        .filter(|p| p.0 >= BAND.0 && p.0 <= BAND.1)
        .map(|p| p.1)
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// log10 of the band contrast per seed, along (or across) the wind.
fn log_band(
    r: &ExperimentResult,
    p: &PointSummary,
    across: bool,
) -> std::collections::BTreeMap<u64, f64> {
    let axis = wind_deg(r) + if across { 90.0 } else { 0.0 };
    by_seed(r, p, |x| band_contrast(x, axis).map(f64::log10))
}

/// `b / a` of the band contrast along the wind, paired by seed: the gain of `a` over `b`, as the
/// mean of the per-seed log ratios with its 95 % CI.
fn gain_over(r: &ExperimentResult, a: &PointSummary, b: &PointSummary) -> Option<Stat> {
    paired_difference(&log_band(r, b, false), &log_band(r, a, false))
}

fn draw(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let ctrl = control_radius(r);
    let mut panels = Vec::new();
    for v in values(r, INT, speed) {
        let mut p = Panel {
            title: format!("{v:.0} m/s along +x: solid along the wind, dashed across"),
            x_label: "angular separation [λ/D]".into(),
            y_label: "raw contrast (perfect coronagraph)".into(),
            log_y: true,
            x_range: Some((0.0, ctrl)),
            ..Panel::default()
        };
        for (k, (case, label)) in CASES.into_iter().enumerate() {
            let Some(s) = best_at(r, case, v) else {
                continue;
            };
            for across in [false, true] {
                let side = if across { "across" } else { "along" };
                let mut c = Curve::new(format!("{label}, {side}"), PALETTE[k]);
                c.points = profile(r, s, across);
                c.dashed = across;
                c.markers = false;
                p.curves.push(c);
            }
        }
        panels.push(p);
    }
    line_figure(
        &dir.join("ext-control-contrast"),
        &format!(
            "Raw contrast behind a perfect coronagraph, delay 2 (8 m, 40×40, K band; {})",
            seeds_note(r)
        ),
        &panels,
        (620, 560),
    )?;
    let fastest = values(r, INT, speed).into_iter().fold(0.0, f64::max);
    let mut maps = Vec::new();
    for (case, label) in CASES {
        let Some(s) = best_at(r, case, fastest) else {
            continue;
        };
        let Some(img) = r.mean_psf(s.point) else {
            continue;
        };
        let pad = s.first.config.science.psf_pad as f64;
        let (n, half) = (img.nrows(), (ctrl * pad).round() as usize);
        let c = n / 2;
        let crop = img
            .slice(ndarray::s![c - half..c + half, c - half..c + half])
            .mapv(|v| v.max(1e-8).log10());
        let e = 0.5 / pad;
        maps.push(Heat {
            title: format!("{label} (K SR {:.3})", s.long_strehl.mean),
            image: crop,
            extent: (-ctrl - e, ctrl - e, -ctrl - e, ctrl - e),
            x_label: "x [λ/D]".into(),
            y_label: "y [λ/D]".into(),
        });
    }
    heat_figure(
        &dir.join("ext-control-contrast-maps"),
        &format!(
            "log10 raw contrast at {fastest:.0} m/s along +x, delay 2 ({})",
            seeds_note(r)
        ),
        &maps,
        -6.0,
        -2.0,
        "log10 contrast",
        420,
    )
}

/// `10^x` of a log-ratio statistic, as `×2.1 [1.6, 2.8]`.
fn factor(s: &Stat) -> String {
    format!(
        "×{:.2} [{:.2}, {:.2}]",
        10f64.powf(s.mean),
        10f64.powf(s.lo()),
        10f64.powf(s.hi())
    )
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let speeds = values(r, INT, speed);
    let mut out = Vec::new();
    // the butterfly: the integrator's halo along the wind over the halo across it
    let lobes: Vec<(f64, Stat)> = speeds
        .iter()
        .filter_map(|&v| {
            let p = best_at(r, INT, v)?;
            Some((
                v,
                paired_difference(&log_band(r, p, false), &log_band(r, p, true))?,
            ))
        })
        .collect();
    if !lobes.is_empty() {
        out.push((
            format!("fourier-control.md §6 E5: the servo-lag halo lies along the wind — the best integrator's raw contrast over {}–{} λ/D is higher along the wind than across it.", BAND.0, BAND.1),
            lobes
                .iter()
                .map(|(v, s)| format!("{v:.0} m/s: along / across {}", factor(s)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(lobes.iter().all(|(_, s)| s.lo() > 0.0)),
        ));
    }
    for case in [PFC, OFC] {
        let gains: Vec<(f64, Stat)> = speeds
            .iter()
            .filter_map(|&v| Some((v, gain_over(r, best_at(r, case, v)?, best_at(r, INT, v)?)?)))
            .collect();
        if gains.is_empty() {
            continue;
        }
        let claim = if case == PFC {
            format!(
                "fourier-control.md §3 anchors (Keck predictive control, van Kooten et al. 2022: ×2 at 3 λ/D, up to ×3 over 3–7 λ/D): PFC deepens the raw contrast along the wind over {}–{} λ/D against the integrator's best gain.",
                BAND.0, BAND.1
            )
        } else {
            format!(
                "fourier-control.md §2: OFC's raw contrast along the wind over {}–{} λ/D is at least the integrator's best gain's (within the 95 % CI).",
                BAND.0, BAND.1
            )
        };
        let ok = if case == PFC {
            gains.iter().all(|(_, s)| s.lo() > 0.0)
        } else {
            gains.iter().all(|(_, s)| s.hi() >= 0.0)
        };
        out.push((
            claim,
            gains
                .iter()
                .map(|(v, s)| format!("{v:.0} m/s: {} deeper", factor(s)))
                .collect::<Vec<_>>()
                .join(", "),
            judge.verdict(ok),
        ));
    }
    out
}

/// The seed-mean profile's value at the ring nearest `sep` λ/D.
fn at(profile: &[(f64, f64)], sep: f64) -> f64 {
    profile
        .iter()
        .min_by(|a, b| (a.0 - sep).abs().total_cmp(&(b.0 - sep).abs()))
        .map_or(f64::NAN, |p| p.1)
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::from(
        "\n| case | wind [m/s] | gain | K Strehl [%] | raw contrast along the wind at 3 / 5 / 10 λ/D | across at 3 / 5 / 10 λ/D |\n|---|---|---|---|---|---|\n",
    );
    for case in [INT, OFC, PFC] {
        for p in sorted_points(r, case, speed) {
            let (along, across) = (profile(r, p, false), profile(r, p, true));
            let row = |pr: &[(f64, f64)]| {
                [3.0, 5.0, 10.0]
                    .map(|x| format!("{:.1e}", at(pr, x)))
                    .join(" / ")
            };
            let _ = writeln!(
                s,
                "| {case} | {:.0} | {} | {} | {} | {} |",
                speed(p),
                gain_cell(p, case == INT),
                pct(&p.long_strehl),
                row(&along),
                row(&across)
            );
        }
    }
    let _ = write!(
        s,
        "\nWedges of ±{WEDGE_DEG:.0}° about the wind (+x) and across it (+y), rings of ½ λ/D, \
         seed-mean images of 800 frames (0.8 s) each. The raw contrast is the coronagraphic \
         image over the non-coronagraphic diffraction-limited peak; the best integrator gain is \
         the scan's best K Strehl.\n"
    );
    s
}
