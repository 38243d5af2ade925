//! One function per figure of the paper (plotters, PNG + SVG into `paper_figures/`). Each reads
//! only the tables stage: the records and per-point summaries of its experiment.

pub mod plot;

use crate::bench::BenchRow;
use crate::experiment::build::{pitch_m, wfs_wavelength_m};
use crate::experiment::{JobRecord, Plan};
use crate::metrics::budget::{closed_loop_budget, open_loop_budget};
use crate::optics::photometry::band_by_name;
pub use crate::science::contrast_profile;
use crate::tables::{PointSummary, Stat};
use ndarray::Array2;
use plot::{Curve, Heat, PALETTE, Panel, heat_figure, line_figure};
use std::path::Path;

/// An experiment's results as the figures see them.
pub struct ExperimentResult {
    pub plan: Plan,
    pub records: Vec<JobRecord>,
    pub summary: Vec<PointSummary>,
}

impl ExperimentResult {
    /// Summaries of `case` (and window / periodic where given), sorted by iterations.
    pub fn select(
        &self,
        case: &str,
        window: Option<usize>,
        periodic: Option<bool>,
    ) -> Vec<&PointSummary> {
        let mut v: Vec<&PointSummary> = self
            .summary
            .iter()
            .filter(|s| s.case == case)
            .filter(|s| window.is_none_or(|w| s.first.config.reconstructor.window == w))
            .filter(|s| periodic.is_none_or(|p| s.first.config.reconstructor.periodic == p))
            .collect();
        v.sort_by_key(|s| s.first.config.reconstructor.iterations);
        v
    }

    /// Records of one point.
    pub fn records_of(&self, point: usize) -> Vec<&JobRecord> {
        self.records.iter().filter(|r| r.point == point).collect()
    }
}

fn stat_curve(
    label: &str,
    color: plotters::style::RGBColor,
    pts: &[&PointSummary],
    f: impl Fn(&PointSummary) -> Option<Stat>,
) -> Curve {
    let mut c = Curve::new(label, color);
    for s in pts {
        if let Some(st) = f(s) {
            let x = s.first.config.reconstructor.iterations as f64;
            c.points.push((x, st.mean));
            c.band.push((x, st.lo(), st.hi()));
        }
    }
    c
}

/// A flat reference curve (method without iterations) across `0..=max_it`.
fn flat_curve(label: &str, color: plotters::style::RGBColor, st: Stat, max_it: f64) -> Curve {
    let mut c = Curve::new(format!("{label} ({:.3} ± {:.3})", st.mean, st.ci95), color);
    c.points = vec![(0.0, st.mean), (max_it, st.mean)];
    c.band = vec![(0.0, st.lo(), st.hi()), (max_it, st.lo(), st.hi())];
    c.dashed = true;
    c.markers = false;
    c
}

fn seeds_note(r: &ExperimentResult) -> String {
    format!("mean of {} seeds, 95 % CI", r.plan.seeds.len())
}

/// The analytic reference of a Strehl figure: fitting + aliasing (open loop), plus servo lag and
/// noise through the integrator (closed loop) with the η of Gerchberg 2 iterations without the
/// periodic condition at `window` and the WFS's slope-noise variance.
pub fn reference_budget(
    r: &ExperimentResult,
    window: usize,
    closed: bool,
) -> crate::metrics::budget::Budget {
    let c = &r.records[0].config;
    let wfs = wfs_wavelength_m(c);
    if !closed {
        return open_loop_budget(&c.atmosphere, pitch_m(c), wfs);
    }
    let gn = r.select("gerchberg", Some(window), Some(false));
    let g2 = gn
        .iter()
        .find(|s| s.first.config.reconstructor.iterations == 2)
        .or(gn.first());
    let eta = g2.and_then(|s| s.eta).unwrap_or(1.0);
    closed_loop_budget(
        &c.atmosphere,
        pitch_m(c),
        wfs,
        1.0 / c.system.frame_rate_hz,
        c.loop_.gain,
        eta,
        r.records[0].slope_noise_var_rad2,
    )
}

/// Strehl-vs-iteration figure (open or closed loop), one panel per window.
fn strehl_vs_iteration(
    r: &ExperimentResult,
    stem: &Path,
    title: &str,
    closed: bool,
) -> anyhow::Result<()> {
    let first = &r.records[0].config;
    let wfs = wfs_wavelength_m(first);
    let sci = band_by_name(&first.system.science_band)
        .expect("validated")
        .wavelength_m;
    let none = r.select("none", None, None).first().map(|s| s.long_strehl);
    let none_p = r
        .select("none + periodic", None, None)
        .first()
        .map(|s| s.long_strehl);
    let mut panels = Vec::new();
    for w in [3usize, 6] {
        let gp = r.select("gerchberg", Some(w), Some(true));
        let gn = r.select("gerchberg", Some(w), Some(false));
        let max_it = gp
            .iter()
            .chain(&gn)
            .map(|s| s.first.config.reconstructor.iterations)
            .max()
            .unwrap_or(10) as f64;
        let mut p = Panel {
            title: format!("window n = {w} ({})", seeds_note(r)),
            x_label: "Gerchberg iterations".into(),
            y_label: "K-band Strehl (long exposure)".into(),
            ..Panel::default()
        };
        p.curves
            .push(stat_curve("Gerchberg + periodic", PALETTE[0], &gp, |s| {
                Some(s.long_strehl)
            }));
        p.curves
            .push(stat_curve("Gerchberg, no periodic", PALETTE[1], &gn, |s| {
                Some(s.long_strehl)
            }));
        if let Some(h) = r.select("hudgin", Some(w), None).first() {
            p.curves.push(flat_curve(
                "Hudgin extension",
                PALETTE[2],
                h.long_strehl,
                max_it,
            ));
        }
        if let Some(st) = none {
            p.curves.push(flat_curve(
                "no extension, no window",
                PALETTE[3],
                st,
                max_it,
            ));
        }
        if let Some(st) = none_p {
            p.curves.push(flat_curve(
                "no window, periodic condition",
                PALETTE[4],
                st,
                max_it,
            ));
        }
        let budget = reference_budget(r, w, closed);
        let what = if closed {
            "fitting+aliasing+servo+noise"
        } else {
            "fitting+aliasing"
        };
        // Zoom on the extensions; the no-extension reference is off-scale when far below (its value is in the legend).
        let lo = p
            .curves
            .iter()
            .take(3)
            .flat_map(|c| c.points.iter().map(|q| q.1))
            .fold(1.0f64, f64::min);
        let y0 = (lo - 0.03).max(0.0);
        p.y_range = Some((y0, 1.0));
        for c in p.curves.iter_mut().skip(3) {
            if c.points.iter().all(|q| q.1 < y0) {
                c.points.clear();
                c.band.clear();
                c.label.push_str(" — below the axis");
            }
        }
        p.hlines.push((
            format!("Maréchal, {what}: {:.3}", budget.strehl(wfs, sci)),
            budget.strehl(wfs, sci),
            PALETTE[6],
        ));
        panels.push(p);
    }
    line_figure(stem, title, &panels, (760, 560))
}

pub fn fig_ol_strehl(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    strehl_vs_iteration(
        r,
        &dir.join("fig-ol-strehl"),
        "Open loop: K-band Strehl vs Gerchberg iteration",
        false,
    )
}

pub fn fig_cl_strehl(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    strehl_vs_iteration(
        r,
        &dir.join("fig-cl-strehl"),
        "Closed loop: K-band Strehl vs Gerchberg iteration",
        true,
    )
}

fn noise_vs_iteration(
    r: &ExperimentResult,
    stem: &Path,
    title: &str,
    closed: bool,
) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for w in [3usize, 6] {
        let gp = r.select("gerchberg", Some(w), Some(true));
        let gn = r.select("gerchberg", Some(w), Some(false));
        let max_it = gp
            .iter()
            .chain(&gn)
            .map(|s| s.first.config.reconstructor.iterations)
            .max()
            .unwrap_or(10) as f64;
        let exact = |s: &PointSummary| {
            s.eta.map(|e| Stat {
                mean: e,
                std: 0.0,
                ci95: 0.0,
                n: 1,
            })
        };
        let mut p = Panel {
            title: format!("window n = {w}"),
            x_label: "Gerchberg iterations".into(),
            y_label: if closed {
                "noise propagation through the loop".into()
            } else {
                "noise-propagation coefficient η".into()
            },
            ..Panel::default()
        };
        if closed {
            p.title = format!("window n = {w} ({})", seeds_note(r));
            p.curves.push(stat_curve(
                "Gerchberg + periodic (loop)",
                PALETTE[0],
                &gp,
                |s| s.eta_loop,
            ));
            p.curves.push(stat_curve(
                "Gerchberg, no periodic (loop)",
                PALETTE[1],
                &gn,
                |s| s.eta_loop,
            ));
            if let Some(st) = r
                .select("hudgin", Some(w), None)
                .first()
                .and_then(|h| h.eta_loop)
            {
                p.curves.push(flat_curve(
                    "Hudgin extension (loop)",
                    PALETTE[2],
                    st,
                    max_it,
                ));
            }
        } else {
            p.title = format!("window n = {w} (exact, impulse responses)");
            p.curves
                .push(stat_curve("Gerchberg + periodic", PALETTE[0], &gp, exact));
            p.curves
                .push(stat_curve("Gerchberg, no periodic", PALETTE[1], &gn, exact));
            if let Some(st) = r
                .select("hudgin", Some(w), None)
                .first()
                .and_then(|h| exact(h))
            {
                p.curves
                    .push(flat_curve("Hudgin extension", PALETTE[2], st, max_it));
            }
        }
        panels.push(p);
    }
    line_figure(stem, title, &panels, (760, 560))
}

pub fn fig_ol_noise(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    noise_vs_iteration(
        r,
        &dir.join("fig-ol-noise"),
        "Open loop: noise propagation (Zou & Rolland) vs Gerchberg iteration",
        false,
    )
}

pub fn fig_cl_noise(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    noise_vs_iteration(
        r,
        &dir.join("fig-cl-noise"),
        "Closed loop: noise propagation measured through the loop (g = 0.5, 1-frame delay)",
        true,
    )
}

/// Mean points and `(x, low, high)` band of a set of series.
type MeanBand = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// Mean and 95 % band over seeds of a per-frequency series.
fn mean_band(series: &[&Vec<(f64, f64)>]) -> MeanBand {
    let n = series[0].len();
    let mut pts = Vec::with_capacity(n);
    let mut band = Vec::with_capacity(n);
    for k in 0..n {
        let v: Vec<f64> = series.iter().map(|s| s[k].1).collect();
        let st = Stat::of(&v);
        pts.push((series[0][k].0, st.mean));
        band.push((series[0][k].0, st.lo().max(st.mean * 0.05), st.hi()));
    }
    (pts, band)
}

pub fn fig_ol_psd(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let d = pitch_m(&r.records[0].config);
    let mut p = Panel {
        title: format!("window n = 3 for the extensions ({})", seeds_note(r)),
        x_label: "spatial frequency [m⁻¹]".into(),
        y_label: "PSD [rad² m² at 0.55 µm]".into(),
        log_x: true,
        log_y: true,
        ..Panel::default()
    };
    let turb: Vec<&Vec<(f64, f64)>> = r
        .records
        .iter()
        .filter(|x| x.point == 0)
        .map(|x| &x.output.psd_turbulence)
        .collect();
    let (pts, _) = mean_band(&turb);
    let mut c = Curve::new("turbulence", PALETTE[6]);
    c.points = pts;
    c.markers = false;
    p.curves.push(c);
    for (i, s) in r.summary.iter().enumerate() {
        let recs: Vec<&Vec<(f64, f64)>> = r
            .records_of(s.point)
            .iter()
            .map(|x| &x.output.psd_residual)
            .collect();
        let (pts, band) = mean_band(&recs);
        let mut c = Curve::new(
            format!("residual: {} (SR {:.3})", s.case, s.long_strehl.mean),
            PALETTE[i % 6],
        );
        c.points = pts;
        c.band = band;
        c.markers = false;
        p.curves.push(c);
    }
    p.vlines.push((
        format!("waffle frequency 1/2d = {:.1} m⁻¹", 0.5 / d),
        0.5 / d,
    ));
    line_figure(
        &dir.join("fig-ol-psd"),
        "Open loop: turbulent and residual phase PSDs",
        &[p],
        (1100, 700),
    )
}

pub fn fig_cl_stability(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut p = Panel {
        title: seeds_note(r),
        x_label: "closed-loop step".into(),
        y_label: "short-exposure K-band Strehl".into(),
        ..Panel::default()
    };
    for (i, s) in r.summary.iter().enumerate() {
        let recs = r.records_of(s.point);
        let n = recs[0].output.strehl.len();
        // 20-step bins keep the plot readable; the band is the 95 % CI over seeds of the bin mean.
        let bin = 20;
        let mut c = Curve::new(
            format!("{} (last 500 steps: {:.3})", s.case, tail_mean(&recs, 500)),
            PALETTE[i % 6],
        );
        for b in 0..n / bin {
            let v: Vec<f64> = recs
                .iter()
                .map(|x| x.output.strehl[b * bin..(b + 1) * bin].iter().sum::<f64>() / bin as f64)
                .collect();
            let st = Stat::of(&v);
            let x = (b * bin + bin / 2) as f64;
            c.points.push((x, st.mean));
            c.band.push((x, st.lo(), st.hi()));
        }
        c.markers = false;
        p.curves.push(c);
    }
    line_figure(
        &dir.join("fig-cl-stability"),
        "Closed loop: stability over time (global and local waffle filtered)",
        &[p],
        (1200, 650),
    )
}

fn tail_mean(recs: &[&JobRecord], tail: usize) -> f64 {
    let v: Vec<f64> = recs
        .iter()
        .map(|x| {
            let s = &x.output.strehl;
            let t = &s[s.len().saturating_sub(tail)..];
            t.iter().sum::<f64>() / t.len() as f64
        })
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Mean long-exposure PSF of a point over its seeds.
pub fn mean_psf(r: &ExperimentResult, point: usize) -> Option<Array2<f64>> {
    let recs = r.records_of(point);
    let mut acc: Option<Array2<f64>> = None;
    for x in &recs {
        let psf = x.psf.as_ref()?;
        match &mut acc {
            Some(a) => *a += psf,
            None => acc = Some(psf.clone()),
        }
    }
    acc.map(|a| a / recs.len() as f64)
}

pub fn fig_cl_psf(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let pad = r.records[0].config.system.psf_pad;
    let nl = r.records[0].config.system.n_lenslets as f64;
    let ctrl = nl / 2.0; // control radius λ/(2d) = (D/2d) λ/D
    let mut maps = Vec::new();
    let mut prof = Panel {
        title: seeds_note(r),
        x_label: "angular separation [λ/D]".into(),
        y_label: "azimuthal mean intensity / diffraction-limited peak".into(),
        log_y: true,
        ..Panel::default()
    };
    for (i, s) in r.summary.iter().enumerate() {
        let Some(psf) = mean_psf(r, s.point) else {
            continue;
        };
        let n = psf.nrows();
        let half = (ctrl * pad as f64).round() as usize;
        let c = n / 2;
        let crop = psf
            .slice(ndarray::s![c - half..c + half, c - half..c + half])
            .mapv(|v| v.max(1e-7).log10());
        maps.push(Heat {
            title: format!(
                "{} (SR {:.3} ± {:.3})",
                s.case, s.long_strehl.mean, s.long_strehl.ci95
            ),
            image: crop,
            extent: (
                -ctrl - 0.5 / pad as f64,
                ctrl - 0.5 / pad as f64,
                -ctrl - 0.5 / pad as f64,
                ctrl - 0.5 / pad as f64,
            ),
            x_label: "x [λ/D]".into(),
            y_label: "y [λ/D]".into(),
        });
        // Per-seed profiles for the band.
        let per_seed: Vec<Vec<(f64, f64)>> = r
            .records_of(s.point)
            .iter()
            .filter_map(|x| x.psf.as_ref())
            .map(|p| contrast_profile(p, pad, 20.0))
            .collect();
        let refs: Vec<&Vec<(f64, f64)>> = per_seed.iter().collect();
        let (pts, band) = mean_band(&refs);
        let mut cv = Curve::new(s.case.clone(), PALETTE[i % 6]);
        cv.points = pts;
        cv.band = band;
        cv.markers = false;
        prof.curves.push(cv);
    }
    heat_figure(
        &dir.join("fig-cl-psf"),
        "Closed loop: long-exposure K PSFs, corrected region (log10, same scale)",
        &maps,
        -6.0,
        0.0,
        "log10 I / I_DL peak",
        620,
    )?;
    line_figure(
        &dir.join("fig-cl-psf-profile"),
        "Closed loop: azimuthal contrast profiles",
        &[prof],
        (1000, 640),
    )
}

pub fn fig_extended_slopes(r: &ExperimentResult, dir: &Path) -> anyhow::Result<()> {
    let mut maps = Vec::new();
    let mut lim = 0.0f64;
    for s in &r.summary {
        let rec = r.records_of(s.point)[0];
        let snap = rec
            .output
            .snapshot
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("no slope snapshot in {}", s.label))?;
        let n = snap.grid_n;
        let d = pitch_m(&rec.config);
        let img = Array2::from_shape_vec((n, n), snap.extended_x_rad.clone())?;
        lim = lim.max(
            snap.measured_x_rad
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs())),
        );
        let half = n as f64 * d / 2.0;
        let title = match s.case.as_str() {
            "original" => "original x slopes (zero padded)".to_string(),
            "hudgin" => "Hudgin extension".to_string(),
            _ => format!(
                "Gerchberg, {} iterations",
                s.first.config.reconstructor.iterations
            ),
        };
        maps.push(Heat {
            title,
            image: img,
            extent: (-half, half, -half, half),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
        });
    }
    heat_figure(
        &dir.join("fig-extended-slopes"),
        "x slopes before/without the periodic condition (window n = 6, one open-loop frame)",
        &maps,
        -lim,
        lim,
        "x slope [rad across d]",
        520,
    )
}

/// Eq. 8: operations of the Fourier reconstruction with `n_iter` Gerchberg iterations.
pub fn fourier_ops(n: f64, n_iter: f64) -> f64 {
    n_iter * (2.0 * n * n.log2() + 3.0 * n) + 2.0 * n * n.log2() + n
}

pub fn fig_ops(rows: &[BenchRow], dir: &Path) -> anyhow::Result<()> {
    let xs: Vec<f64> = (0..=40)
        .map(|k| 10f64.powf(2.0 + 4.0 * k as f64 / 40.0))
        .collect();
    let mut a = Panel {
        title: "Eq. 8 vs MVM".into(),
        x_label: "number of modes N".into(),
        y_label: "operations per frame".into(),
        log_x: true,
        log_y: true,
        ..Panel::default()
    };
    let curve = |label: &str, c, f: &dyn Fn(f64) -> f64| {
        let mut cv = Curve::new(label, c);
        cv.points = xs.iter().map(|&n| (n, f(n))).collect();
        cv.markers = false;
        cv
    };
    a.curves.push(curve("MVM, N²", PALETTE[1], &|n| n * n));
    a.curves.push(curve("FFT, n_iter = 0", PALETTE[0], &|n| {
        fourier_ops(n, 0.0)
    }));
    a.curves.push(curve("FFT, n_iter = 10", PALETTE[2], &|n| {
        fourier_ops(n, 10.0)
    }));
    a.vlines
        .push(("SPHERE-like 40×40 (N = 1600)".into(), 1600.0));
    a.vlines.push(("ELT-like 80×80 (N = 6400)".into(), 6400.0));
    let mut b = Panel {
        title: "measured, one core (median)".into(),
        x_label: "lenslets across the pupil".into(),
        y_label: "time per frame [µs]".into(),
        log_x: true,
        log_y: true,
        legend_upper_left: true,
        ..Panel::default()
    };
    let series = |label: String, name: &str, it: usize, iterate: &str, precision: &str, c| {
        let mut cv = Curve::new(label, c);
        cv.points = rows
            .iter()
            .filter(|r| {
                r.reconstructor == name
                    && r.iterations == it
                    && r.iterate == iterate
                    && r.precision == precision
            })
            .map(|r| (r.n_lenslets as f64, r.us_per_frame))
            .collect();
        cv
    };
    b.curves.push(series(
        "dense MVM (faer), f64".into(),
        "mvm",
        0,
        "",
        "f64",
        PALETTE[1],
    ));
    b.curves.push(series(
        "dense MVM (faer), f32".into(),
        "mvm",
        0,
        "",
        "f32",
        PALETTE[5],
    ));
    b.curves.push(series(
        "Hudgin, f64".into(),
        "fourier-hudgin",
        0,
        "",
        "f64",
        PALETTE[3],
    ));
    for (k, it) in [0usize, 2, 10].iter().enumerate() {
        let iterate = if *it > 1 { "complex" } else { "" };
        b.curves.push(series(
            format!("Gerchberg {it} it, f64"),
            "fourier-gerchberg",
            *it,
            iterate,
            "f64",
            PALETTE[[0, 4, 2][k]],
        ));
    }
    b.curves.push(series(
        "Gerchberg 2 it, real iterate, f32".into(),
        "fourier-gerchberg",
        2,
        "real",
        "f32",
        PALETTE[6],
    ));
    b.vlines.push(("40×40".into(), 40.0));
    b.vlines.push(("80×80".into(), 80.0));
    line_figure(
        &dir.join("fig-ops"),
        "Operations and time per frame: Fourier reconstruction vs MVM",
        &[a, b],
        (760, 560),
    )
}
