//! Beyond the paper (issue 40; `non-cartesian-dm.md` experiment ext-dm-hex): the paper's closed
//! loop on a Fried DM and on a triangular lattice at equal density, rows aligned with the
//! lenslets or clocked 15°, each projection of the FTR phase against the calibrated MVM, versus
//! the coupling (`experiments/ext-dm-hex.toml`).

use super::common::{
    paired_difference, seeds_note, signed_points, strehl_by_seed, strehl_rms_cells,
};
use super::dm::coupling;
use super::plot::{Curve, Heat, PALETTE, Panel, heat_figure, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment::build::pupil_and_lenslets;
use crate::experiment::spec::dm::lattice_spec;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use ndarray::Array2;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-dm-hex");

/// Layouts as the case labels name them, with their legend.
const LAYOUTS: [(&str, &str); 3] = [
    ("fried", "Fried (square, on the lenslet corners)"),
    ("triangular 0°", "triangular, rows along the lenslet rows"),
    ("triangular 15°", "triangular, clocked 15°"),
];
const CASES: [&str; 11] = [
    "no DM",
    "fried | least-squares",
    "fried | deconvolution",
    "triangular 0° | least-squares",
    "triangular 0° | deconvolution",
    "triangular 0° | sampling",
    "triangular 15° | least-squares",
    "triangular 15° | deconvolution",
    "fried | calibrated MVM",
    "triangular 0° | calibrated MVM",
    "triangular 15° | calibrated MVM",
];
/// The coupling the 2-D PSDs and the MVM compare at.
const C_REF: f64 = 0.3;

pub const FIGURE: Figure = Figure {
    id: "ext-dm-hex",
    title: "ext-dm-hex — Fourier reconstruction onto a triangular-lattice DM (paper §5, non-Cartesian grids)",
    what: "closed-loop K Strehl, Fried vs triangular DM (0°, 15°) at equal density, least squares / collocation / sampling vs the calibrated MVM, vs coupling; 2-D residual PSDs",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-dm-hex.png", "ext-dm-hex-psd2d.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "ext-dm-hex")?;
        draw(r, &dir.join("ext-dm-hex"))?;
        draw_psd_2d(r, &dir.join("ext-dm-hex-psd2d"))
    },
    claims,
    notes,
};

/// The points of a case by coupling.
fn points<'a>(r: &'a ExperimentResult, case: &str) -> Vec<(f64, &'a PointSummary)> {
    let mut v: Vec<(f64, &PointSummary)> = r
        .select(case, None, None)
        .into_iter()
        .filter_map(|s| Some((coupling(s)?, s)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn at<'a>(r: &'a ExperimentResult, case: &str, c: f64) -> Option<&'a PointSummary> {
    points(r, case)
        .into_iter()
        .find(|(x, _)| (*x - c).abs() < 1e-9)
        .map(|x| x.1)
}

/// `a − b`, K Strehl per seed (paired).
fn diff(r: &ExperimentResult, a: &PointSummary, b: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, a), &strehl_by_seed(r, b))
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let panel = |title: &str| Panel {
        title: format!("{title} ({})", seeds_note(r)),
        x_label: "DM coupling c (influence at one pitch of each lattice)".into(),
        y_label: "K-band Strehl (long exposure)".into(),
        x_range: Some((0.1, 0.55)),
        ..Panel::default()
    };
    let curve = |case: &str, label: String, color| {
        let mut c = Curve::new(label, color);
        for (x, s) in points(r, case) {
            c.points.push((x, s.long_strehl.mean));
            c.band.push((x, s.long_strehl.lo(), s.long_strehl.hi()));
        }
        c
    };
    let mut ls = panel("FTR + least squares on the influence functions (P1)");
    let mut other = panel("FTR + collocation (P3) and sampling (P2)");
    for (k, (layout, legend)) in LAYOUTS.iter().enumerate() {
        ls.curves.push(curve(
            &format!("{layout} | least-squares"),
            (*legend).into(),
            PALETTE[k],
        ));
        let label = if *layout == "fried" {
            "Fried, Fourier division by Hd".to_string()
        } else {
            format!("{legend}, collocation")
        };
        other.curves.push(curve(
            &format!("{layout} | deconvolution"),
            label,
            PALETTE[k],
        ));
        if let Some(s) = at(r, &format!("{layout} | calibrated MVM"), C_REF) {
            let st = s.long_strehl;
            let mut m = Curve::new(
                format!("{legend}: calibrated MVM (c = {C_REF})"),
                PALETTE[k],
            );
            m.points = vec![(C_REF - 0.04, st.mean), (C_REF + 0.04, st.mean)];
            m.band = vec![
                (C_REF - 0.04, st.lo(), st.hi()),
                (C_REF + 0.04, st.lo(), st.hi()),
            ];
            m.dashed = true;
            m.markers = false;
            ls.curves.push(m);
        }
    }
    other.curves.push(curve(
        "triangular 0° | sampling",
        "triangular 0°, sampling / Hd(0)".into(),
        PALETTE[3],
    ));
    if let Some(s) = r.select("no DM", None, None).into_iter().next() {
        let st = s.long_strehl;
        for p in [&mut ls, &mut other] {
            let mut flat = Curve::new(
                format!("no DM, the paper's loop ({:.3} ± {:.3})", st.mean, st.ci95),
                PALETTE[6],
            );
            flat.points = vec![(0.1, st.mean), (0.55, st.mean)];
            flat.dashed = true;
            flat.markers = false;
            p.curves.push(flat);
        }
    }
    for p in [&mut ls, &mut other] {
        let lo = p
            .curves
            .iter()
            .flat_map(|c| c.band.iter().map(|q| q.1))
            .filter(|v| *v > 0.8)
            .fold(1.0f64, f64::min);
        p.y_range = Some(((lo - 0.005).max(0.0), 0.965));
    }
    line_figure(
        stem,
        "The paper's closed loop on a Fried and on a triangular DM at equal density",
        &[ls, other],
        (760, 560),
    )
}

/// Mean over seeds of a point's 2-D residual PSD, centred (zero frequency in the middle).
fn mean_psd_2d(r: &ExperimentResult, s: &PointSummary) -> Option<Array2<f64>> {
    let maps: Vec<&Array2<f64>> = r
        .records_of(s.point)
        .into_iter()
        .filter_map(|x| x.psd_2d.as_ref())
        .collect();
    let first = maps.first()?;
    let n = first.nrows();
    let mut acc = Array2::<f64>::zeros((n, n));
    for m in &maps {
        acc += *m;
    }
    acc /= maps.len() as f64;
    Some(Array2::from_shape_fn((n, n), |(i, j)| {
        acc[[(i + n / 2) % n, (j + n / 2) % n]]
    }))
}

/// The residual PSD maps of the three least-squares layouts at c = 0.3, out to `1/d`: the
/// square SH band `|fx|, |fy| < 1/2d` and the triangular DM's hexagonal zone.
fn draw_psd_2d(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let p0 = &r.plan.points[0].resolved;
    let (d, dx) = (p0.pitch_m, p0.pixel_m);
    let mut maps = Vec::new();
    for (layout, _) in LAYOUTS {
        let Some(s) = at(r, &format!("{layout} | least-squares"), C_REF) else {
            continue;
        };
        let Some(psd) = mean_psd_2d(r, s) else {
            continue;
        };
        let n = psd.nrows();
        let df_d = d / (n as f64 * dx); // frequency step in units of 1/d
        let half = (1.0 / df_d).round() as usize;
        let c = n / 2;
        let crop = psd
            .slice(ndarray::s![c - half..c + half, c - half..c + half])
            .mapv(|v| v.max(1e-12).log10());
        let e = half as f64 * df_d;
        maps.push(Heat {
            title: format!("{layout}, SR {:.3}", s.long_strehl.mean),
            image: crop,
            extent: (-e, e, -e, e),
            x_label: "fx [1/d]".into(),
            y_label: "fy [1/d]".into(),
        });
    }
    let (lo, hi) = maps.iter().fold((f64::MAX, f64::MIN), |(lo, hi), m| {
        m.image
            .iter()
            .fold((lo, hi), |(a, b), &v| (a.min(v), b.max(v)))
    });
    heat_figure(
        stem,
        &format!(
            "Residual PSD, FTR + least squares at c = {C_REF} (log10 rad² m², WFS wavelength); SH band |fx|, |fy| < 0.5/d"
        ),
        &maps,
        lo.max(hi - 5.0),
        hi,
        "log10 W(f)",
        420,
    )
}

/// Actuators of a point's DM (the Fried DM by the corner rule).
fn n_actuators(r: &ExperimentResult, s: &PointSummary) -> Option<usize> {
    let p = r.plan.points.get(s.point)?;
    if let Some(spec) = lattice_spec(&p.config, p.resolved.pitch_m) {
        let pupil = crate::experiment::resolve::pupil_transmission(
            &p.config.telescope,
            p.resolved.pupil_px,
        );
        let dm =
            crate::correct::dm::LatticeDm::select(&spec, &pupil, p.config.telescope.diameter_m)
                .ok()?;
        return Some(dm.len());
    }
    let (_, lenslets) = pupil_and_lenslets(p).ok()?;
    let c = coupling(s)?;
    crate::correct::dm::Dm::fried(
        &lenslets.valid,
        lenslets.samples_per_lenslet,
        p.resolved.pitch_m,
        c,
        crate::correct::dm::ValidActuators::Corners,
    )
    .ok()
    .map(|dm| dm.n_valid())
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    // 1. Triangular ≈ Fried under least squares (reference §5 prediction, ±0.3 point).
    let mut text = Vec::new();
    let mut within = true;
    for (c, tri) in points(r, "triangular 0° | least-squares") {
        let (Some(sq), Some(t15)) = (
            at(r, "fried | least-squares", c),
            at(r, "triangular 15° | least-squares", c),
        ) else {
            continue;
        };
        if let (Some(a), Some(b)) = (diff(r, tri, sq), diff(r, t15, sq)) {
            within &= a.mean.abs() <= 0.003 + a.ci95 && b.mean.abs() <= 0.003 + b.ci95;
            text.push(format!(
                "c = {c}: 0° {}, 15° {}",
                signed_points(&a),
                signed_points(&b)
            ));
        }
    }
    out.push((
        "Reference §5 (inferred): at equal density a triangular DM driven by FTR + least squares does as well as the Fried DM, within ±0.3 K-Strehl point (its fitting coefficient is 0.95× the square one's at c = 0.3, worth ≈ +0.1 point).".into(),
        format!("K Strehl, triangular − Fried, least squares, paired by seed: {}", text.join("; ")),
        judge.verdict(within),
    ));
    // 2. Sampling is not a control projection.
    let mut text = Vec::new();
    let mut loses = true;
    for (c, p2) in points(r, "triangular 0° | sampling") {
        if let Some(d) = at(r, "triangular 0° | least-squares", c).and_then(|p1| diff(r, p2, p1)) {
            loses &= d.hi() < 0.0;
            text.push(format!("c = {c}: {}", signed_points(&d)));
        }
    }
    out.push((
        "Reference §5 (inferred): sampling the phase at the actuators (P2) recovers a third of a poke, so its high-frequency loop gain is ≈ g/3: it loses several K-Strehl points to least squares.".into(),
        format!("K Strehl, sampling − least squares (triangular 0°): {}", text.join("; ")),
        judge.verdict(loses),
    ));
    // 3. The FTR against the calibrated MVM on each DM.
    let mut text = Vec::new();
    for (layout, _) in LAYOUTS {
        let (Some(ftr), Some(mvm)) = (
            at(r, &format!("{layout} | least-squares"), C_REF),
            at(r, &format!("{layout} | calibrated MVM"), C_REF),
        ) else {
            continue;
        };
        if let Some(d) = diff(r, ftr, mvm) {
            text.push(format!("{layout}: {}", signed_points(&d)));
        }
    }
    out.push((
        format!("The FTR needs no interaction matrix to drive a non-Cartesian DM: FTR + least squares against the calibrated MVM on the same DM (c = {C_REF}; the triangular MVMs drop 3 modes, the aligned lattice's piston and unseen pair)."),
        format!("K Strehl, FTR + least squares − MVM, paired by seed: {}", text.join("; ")),
        "measured".into(),
    ));
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nLong-exposure K Strehl and residual rms, mean ± 95 % CI over {} seeds; the difference to the Fried DM of the same projection and coupling, paired by seed. Actuators: the Fried DM by OOMAO's corner rule, the lattices within one pitch of a lit pupil pixel. `ext-dm-hex-psd2d.png`: the residual PSD of each least-squares DM at c = {C_REF} (log10, out to 1/d) — the square SH band |fx|, |fy| < 1/2d is what every loop corrects; the triangular lattice's hexagonal zone (inradius 0.537/d) reaches past it along its rows.\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| case | c | actuators | K Strehl [%] | residual rms [nm] | − Fried [points] |\n|---|---|---|---|---|---|"
    );
    if let Some(i) = r.select("no DM", None, None).into_iter().next() {
        let _ = writeln!(
            s,
            "| no DM (the paper's loop) | — | — | {} | — |",
            strehl_rms_cells(i)
        );
    }
    for case in &CASES[1..] {
        let projection = case.split(" | ").nth(1).unwrap_or_default();
        for (c, p) in points(r, case) {
            let fried = at(r, &format!("fried | {projection}"), c)
                .filter(|f| f.point != p.point)
                .and_then(|f| diff(r, p, f))
                .map_or("—".into(), |d| signed_points(&d));
            let n = n_actuators(r, p).map_or("—".into(), |n| n.to_string());
            let _ = writeln!(
                s,
                "| {} | {c} | {n} | {} | {fried} |",
                case.replace(" | ", ", "),
                strehl_rms_cells(p)
            );
        }
    }
    s
}
