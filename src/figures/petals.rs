//! Beyond the paper (issue 11, E4): an injected static petal piston against what the closed loop
//! removes (`experiments/ext-petals.toml`), on ELT-mini with one-lenslet spiders (no valid
//! lenslet sees two petals) and on the VLT UT3 (40 mm spiders, 80 lenslets straddle them), with
//! the diffractive and the geometric SH.

use super::common::{by_seed, paired_difference, seeds_note};
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment::Point;
use crate::experiment::build::pupil_and_lenslets;
use crate::experiment_file;
use crate::metrics::PetalMetric;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-petals");

const PUPILS: [&str; 2] = ["elt-mini 0.2", "VLT UT3"];
const SENSORS: [&str; 2] = ["diffractive", "geometric"];
const CASES: [&str; 4] = [
    "elt-mini 0.2 | diffractive",
    "elt-mini 0.2 | geometric",
    "VLT UT3 | diffractive",
    "VLT UT3 | geometric",
];

pub const FIGURE: Figure = Figure {
    id: "ext-petals",
    title: "ext-petals — petal pistons: what the sensor sees",
    what: "injected petal piston 0…λ/2 vs the residual the closed loop leaves, geometric and diffractive SH, ELT-mini and VLT UT3",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-petals.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-petals")?, &dir.join("ext-petals")),
    claims,
    notes,
};

/// The petal the experiment injects into, and its injected OPD, m.
fn injection(p: &Point) -> Option<(usize, f64)> {
    p.config
        .telescope
        .petal_piston
        .map(|pp| (pp.sector, pp.opd_m))
}

/// The injected map's own petal piston `P_k` on the injected petal (relative to the pupil mean), nm.
fn injected_relative_nm(p: &Point) -> Option<f64> {
    let (sector, opd) = injection(p)?;
    let t = &p.config.telescope;
    let (pupil, _) = pupil_and_lenslets(p).ok()?;
    let sectors = t.pupil.sectors(p.resolved.pupil_px, t.diameter_m)?;
    let metric = PetalMetric::new(&pupil, &sectors);
    let map = sectors.label.mapv(|k| if k == sector { opd } else { 0.0 });
    let mut out = vec![0.0; metric.n_sectors()];
    metric.pistons(&map, &mut out);
    Some(out[sector] * 1e9)
}

/// Residual piston on the injected petal (mean over the exposure, nm) of each seed of a point.
fn residual_by_seed(r: &ExperimentResult, s: &PointSummary) -> BTreeMap<u64, f64> {
    let Some((sector, _)) = injection(&r.plan.points[s.point]) else {
        return BTreeMap::new();
    };
    by_seed(r, s, |x| x.output.petal_piston_nm.get(sector).copied())
}

/// One point's response to its injection.
struct Response<'a> {
    point: &'a PointSummary,
    /// The injection's own relative piston on its petal, nm.
    injected_nm: f64,
    /// Change of the residual piston on that petal against no injection, nm.
    change_nm: Stat,
    /// `1 − change/injected` (none without injection).
    sensed: Option<Stat>,
}

/// The response of each point of a case, by injection. The change is paired by seed against the
/// case's point without injection (the same turbulence and noise), which takes out the
/// turbulence's own petal residual and its drift.
fn response<'a>(r: &'a ExperimentResult, case: &str) -> Vec<Response<'a>> {
    let points: Vec<(f64, &PointSummary)> = r
        .summary
        .iter()
        .filter(|s| s.case == case)
        .filter_map(|s| Some((injected_relative_nm(&r.plan.points[s.point])?, s)))
        .collect();
    let Some(base) = points.iter().find(|(x, _)| x.abs() < 1e-9) else {
        return Vec::new();
    };
    let base = residual_by_seed(r, base.1);
    let mut v: Vec<Response> = points
        .iter()
        .filter_map(|&(inj, s)| {
            let change = paired_difference(&residual_by_seed(r, s), &base)?;
            let sensed = (inj.abs() > 1e-6).then(|| Stat {
                mean: 1.0 - change.mean / inj,
                std: change.std / inj.abs(),
                ci95: change.ci95 / inj.abs(),
                n: change.n,
            });
            Some(Response {
                point: s,
                injected_nm: inj,
                change_nm: change,
                sensed,
            })
        })
        .collect();
    v.sort_by(|a, b| a.injected_nm.total_cmp(&b.injected_nm));
    v
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let mut panels = Vec::new();
    for pupil in PUPILS {
        let mut p = Panel {
            title: format!("{pupil}, closed loop, Gerchberg 2 it ({})", seeds_note(r)),
            x_label: "injected petal piston, relative to the pupil mean [nm]".into(),
            y_label: "change of the residual piston on that petal [nm]".into(),
            legend_upper_left: true,
            ..Panel::default()
        };
        let mut max_x: f64 = 0.0;
        for (k, sensor) in SENSORS.iter().enumerate() {
            let mut c = Curve::new(format!("{sensor} SH"), PALETTE[k]);
            for p in response(r, &format!("{pupil} | {sensor}")) {
                let (x, change) = (p.injected_nm, p.change_nm);
                c.points.push((x, change.mean));
                c.band.push((x, change.lo(), change.hi()));
                max_x = max_x.max(x);
            }
            p.curves.push(c);
        }
        let mut none = Curve::new("not sensed (change = injected)", PALETTE[6]);
        none.points = vec![(0.0, 0.0), (max_x, max_x)];
        none.dashed = true;
        none.markers = false;
        let mut all = Curve::new("fully removed", PALETTE[7]);
        all.points = vec![(0.0, 0.0), (max_x, 0.0)];
        all.dashed = true;
        all.markers = false;
        p.curves.extend([none, all]);
        panels.push(p);
    }
    line_figure(
        stem,
        "Injected static petal piston (0 … λ/2 at 550 nm) against what the closed loop leaves of it",
        &panels,
        (700, 540),
    )
}

fn fractions(v: &[Response]) -> String {
    v.iter()
        .filter_map(|p| {
            let f = p.sensed?;
            Some(format!(
                "{:.0} nm: {:.2} ± {:.2}",
                p.injected_nm, f.mean, f.ci95
            ))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The sensed fraction is within ±`tol` of 0 (beyond its CI) at every injection.
fn unseen(v: &[Response], tol: f64) -> bool {
    let f: Vec<Stat> = v.iter().filter_map(|p| p.sensed).collect();
    !f.is_empty() && f.iter().all(|f| f.mean.abs() - f.ci95 < tol)
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let geo: Vec<String> = PUPILS
        .iter()
        .map(|p| {
            format!(
                "{p}: {}",
                fractions(&response(r, &format!("{p} | geometric")))
            )
        })
        .collect();
    let geo_unseen = PUPILS
        .iter()
        .all(|p| unseen(&response(r, &format!("{p} | geometric")), 0.1));
    out.push((
        "A step hidden under a spider gives no gradient where there is light: the geometric SH (the untruncated-CoG limit) does not see a petal piston, so the loop leaves it in full (sensed fraction 0 within ±0.1; reference §1.6, §2.3).".into(),
        format!("sensed fraction 1 − residual/injected, mean ± 95 % CI: {}", geo.join("; ")),
        judge.verdict(geo_unseen),
    ));
    let elt = response(r, "elt-mini 0.2 | diffractive");
    out.push((
        "With spiders of one lenslet no valid lenslet sees two petals, so the diffractive SH carries no differential-piston information either (ELT-mini, 0.2 m spiders; reference §2.3).".into(),
        format!("sensed fraction: {}", fractions(&elt)),
        judge.verdict(unseen(&elt, 0.1)),
    ));
    let vlt = response(r, "VLT UT3 | diffractive");
    let f: Vec<Stat> = vlt.iter().filter_map(|p| p.sensed).collect();
    if let (Some(first), Some(last)) = (f.first(), f.last()) {
        let weak_periodic = first.lo() > 0.0 && last.mean < first.mean;
        out.push((
            "Where lenslets straddle the spiders (VLT, 40 mm spiders), the diffractive SH's spots see the step: weakly, nonlinearly and 2π-ambiguously, so part of a small petal piston is removed and less of a λ/2 one (reference §1.6).".into(),
            format!("sensed fraction: {}", fractions(&vlt)),
            judge.verdict(weak_periodic),
        ));
    }
    out
}

fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nChange of the residual piston on the injected petal (mean over the exposure, relative to the pupil mean) against the same case without injection, paired by seed (the same turbulence and noise: the turbulence's own petal residual cancels), and the K Strehl, mean ± 95 % CI over {} seeds; the injection's own relative piston is `opd·(1 − A_petal/A_pupil)`:\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| case | injected [nm] | residual change [nm] | sensed fraction | K Strehl [%] |\n|---|---|---|---|---|"
    );
    for case in CASES {
        for p in response(r, case) {
            let k = p.point.long_strehl;
            let frac = p
                .sensed
                .map_or("—".into(), |f| format!("{:.2} ± {:.2}", f.mean, f.ci95));
            let _ = writeln!(
                s,
                "| {} | {:.1} | {:.1} ± {:.1} | {frac} | {:.1} ± {:.1} |",
                case.replace(" | ", ", "),
                p.injected_nm,
                p.change_nm.mean,
                p.change_nm.ci95,
                100.0 * k.mean,
                100.0 * k.ci95
            );
        }
    }
    s
}
