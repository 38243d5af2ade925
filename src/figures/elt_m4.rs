//! Beyond the paper (issue 40; `non-cartesian-dm.md` experiment ext-elt-m4): the 39 m ELT pupil
//! on an 80 × 80 SH driving an M4-like petalled DM at 1.0 m and 0.5 m, FTR + least squares or
//! collocation against the calibrated MVM, seam actuators free or slaved, per-petal piston
//! removal (`experiments/ext-elt-m4.toml`).

use super::common::{
    paired_difference, seeds_note, signed_points, strehl_by_seed, strehl_rms_cells,
};
use super::elt::petal_series;
use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment::spec::dm::lattice_spec;
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat};
use std::fmt::Write;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("ext-elt-m4");

const PITCHES: [&str; 2] = ["0.5", "1.0"];
/// Variants as the case labels name them, with their legend.
const VARIANTS: [(&str, &str); 6] = [
    ("least-squares", "FTR + least squares per petal"),
    (
        "least-squares | slaved",
        "FTR + least squares, seam pairs slaved",
    ),
    (
        "least-squares | stitched",
        "FTR + least squares, petals stitched at the seams",
    ),
    ("deconvolution", "FTR + collocation"),
    ("calibrated MVM", "calibrated MVM"),
    (
        "calibrated MVM | slaved",
        "calibrated MVM, seam pairs slaved",
    ),
];
const CASES: [&str; 13] = [
    "no DM",
    "m4 1.0 | least-squares",
    "m4 1.0 | least-squares | slaved",
    "m4 1.0 | least-squares | stitched",
    "m4 1.0 | deconvolution",
    "m4 1.0 | calibrated MVM",
    "m4 1.0 | calibrated MVM | slaved",
    "triangular 1.0 | least-squares",
    "triangular 1.0 | calibrated MVM",
    "m4 0.5 | least-squares",
    "m4 0.5 | least-squares | slaved",
    "m4 0.5 | least-squares | stitched",
    "m4 0.5 | deconvolution",
];

pub const FIGURE: Figure = Figure {
    id: "ext-elt-m4",
    title: "ext-elt-m4 — the 39 m ELT with an M4-like petalled DM (paper §5, the HARMONI geometry)",
    what: "39 m ELT, 80×80 SH, M4-like DM at 1.0 / 0.5 m: K Strehl and petal piston, FTR + least squares / collocation vs the calibrated MVM, seam slaving",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-elt-m4.png"],
    numbers: &[],
    draw: |o, dir| draw(expect_experiment(o, "ext-elt-m4")?, &dir.join("ext-elt-m4")),
    claims,
    notes,
};

fn single<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    r.select(case, None, None).into_iter().next()
}

fn case(pitch: &str, variant: &str) -> String {
    format!("m4 {pitch} | {variant}")
}

fn diff(r: &ExperimentResult, a: &PointSummary, b: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, a), &strehl_by_seed(r, b))
}

fn draw(r: &ExperimentResult, stem: &Path) -> anyhow::Result<()> {
    let by_pitch = |title: &str, y: &str| Panel {
        title: format!("{title} ({})", seeds_note(r)),
        x_label: "M4-like pitch projected on M1 [m]".into(),
        y_label: y.into(),
        x_range: Some((0.4, 1.75)),
        ..Panel::default()
    };
    let mut sr = by_pitch("K Strehl", "K-band Strehl (long exposure)");
    let mut petal = by_pitch("Residual petal piston", "rms_k P_k over the exposure [nm]");
    for (k, (variant, legend)) in VARIANTS.iter().enumerate() {
        let (mut a, mut b) = (
            Curve::new(*legend, PALETTE[k]),
            Curve::new(*legend, PALETTE[k]),
        );
        for pitch in PITCHES {
            let Some(s) = single(r, &case(pitch, variant)) else {
                continue;
            };
            let x: f64 = pitch.parse().unwrap_or(f64::NAN);
            a.points.push((x, s.long_strehl.mean));
            a.band.push((x, s.long_strehl.lo(), s.long_strehl.hi()));
            if let Some(p) = s.petal_rms_nm {
                b.points.push((x, p.mean));
                b.band.push((x, p.lo(), p.hi()));
            }
        }
        sr.curves.push(a);
        petal.curves.push(b);
    }
    for (k, (c, legend)) in [
        (
            "triangular 1.0 | least-squares",
            "triangular 1.0 m (no petals), FTR + least squares",
        ),
        (
            "triangular 1.0 | calibrated MVM",
            "triangular 1.0 m (no petals), calibrated MVM",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(s) = single(r, c) {
            let st = s.long_strehl;
            let mut m = Curve::new(legend, PALETTE[6 + k]);
            m.points = vec![(1.0, st.mean)];
            m.band = vec![(1.0, st.lo(), st.hi())];
            m.dashed = true;
            sr.curves.push(m);
        }
    }
    if let Some(s) = single(r, "no DM") {
        let st = s.long_strehl;
        let mut flat = Curve::new(
            format!("no DM, the paper's loop ({:.3})", st.mean),
            plotters::style::RGBColor(40, 40, 40),
        );
        flat.points = vec![(0.4, st.mean), (1.75, st.mean)];
        flat.dashed = true;
        flat.markers = false;
        sr.curves.push(flat);
    }
    let mut series = Panel {
        title: "Petal piston over the loop, M4-like 1.0 m".into(),
        x_label: "frame".into(),
        y_label: "rms_k P_k [nm]".into(),
        legend_upper_left: true,
        ..Panel::default()
    };
    for (k, (variant, legend)) in VARIANTS.iter().enumerate() {
        if let Some(s) = single(r, &case("1.0", variant)) {
            let mut c = Curve::new(*legend, PALETTE[k]);
            c.points = petal_series(r, s);
            c.markers = false;
            series.curves.push(c);
        }
    }
    line_figure(
        stem,
        "The 39 m ELT (80×80 SH, 0.4 m spiders) with an M4-like petalled DM",
        &[sr, petal, series],
        (560, 520),
    )
}

/// Actuators and commands of a point's mirror (`None` without one).
fn commands(r: &ExperimentResult, s: &PointSummary) -> Option<(usize, usize)> {
    let p = r.plan.points.get(s.point)?;
    let spec = lattice_spec(&p.config, p.resolved.pitch_m)?;
    let pupil =
        crate::experiment::resolve::pupil_transmission(&p.config.telescope, p.resolved.pupil_px);
    crate::correct::dm::LatticeDm::counts(&spec, &pupil, p.config.telescope.diameter_m).ok()
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut text = Vec::new();
    let mut ftr_holds = None;
    for (ftr, mvm) in [
        ("least-squares", "calibrated MVM"),
        ("least-squares | slaved", "calibrated MVM | slaved"),
    ] {
        if let (Some(a), Some(b)) = (single(r, &case("1.0", ftr)), single(r, &case("1.0", mvm)))
            && let Some(d) = diff(r, a, b)
        {
            if ftr.ends_with("slaved") {
                ftr_holds = Some(d.hi() >= -0.01);
            }
            text.push(format!("{ftr} − {mvm}: {}", signed_points(&d)));
        }
    }
    out.push((
        "Paper §5: Fourier reconstruction over a non-Cartesian grid such as the ELT's M4 (HARMONI): FTR + least squares per petal drives the petalled DM within a K-Strehl point of the calibrated MVM on the same mirror (seam pairs slaved, M4-like 1.0 m).".into(),
        format!("K Strehl, paired by seed: {}", text.join("; ")),
        judge.verdict(ftr_holds == Some(true)),
    ));
    let mut text = Vec::new();
    for (a, b) in [
        (
            "triangular 1.0 | least-squares",
            "m4 1.0 | least-squares | slaved",
        ),
        (
            "triangular 1.0 | calibrated MVM",
            "m4 1.0 | calibrated MVM | slaved",
        ),
    ] {
        if let (Some(x), Some(y)) = (single(r, a), single(r, b))
            && let Some(d) = diff(r, x, y)
        {
            text.push(format!("{a} − {b}: {}", signed_points(&d)));
        }
    }
    out.push((
        "Reference §6.2 (inferred): the petals are separate shells whose seams hide under the spiders, so a petalled mirror can make steps the SH barely sees; against a triangular mirror of the same pitch without petals, what the petals cost each reconstructor.".into(),
        format!("K Strehl, paired by seed: {}", text.join("; ")),
        "measured".into(),
    ));
    let mut text = Vec::new();
    for (variant, _) in VARIANTS {
        if let Some(p) = single(r, &case("1.0", variant)).and_then(|s| s.petal_rms_nm) {
            text.push(format!("{variant}: {:.0} ± {:.0} nm", p.mean, p.ci95));
        }
    }
    out.push((
        "Reference §6.4: an SH behind the spiders barely sees a petal piston and the FTR phase carries none, so a petalled DM's pistons drift unless controlled (OOPAO slaves the seam actuators; stitching sets each petal's piston by continuity across the seams).".into(),
        format!("Residual petal-piston rms over the exposure, M4-like 1.0 m: {}", text.join("; ")),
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
        "\nLong-exposure K Strehl, residual rms and the residual's petal-piston rms (`rms_k P_k`, mean over the exposure), mean ± 95 % CI over {} seeds; the difference to the calibrated MVM at the same pitch, paired by seed. Actuators: the M4-like lattice kept within one pitch of a lit pupil pixel; commands: one per actuator, or one per slaved seam pair.\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| case | actuators | commands | K Strehl [%] | residual rms [nm] | petal rms [nm] | − MVM [points] |\n|---|---|---|---|---|---|---|"
    );
    for c in CASES {
        let Some(p) = single(r, c) else {
            continue;
        };
        let (n_act, n_cmd) = commands(r, p).map_or(("—".into(), "—".into()), |(a, d)| {
            (a.to_string(), d.to_string())
        });
        let pitch = c.split(' ').nth(1).unwrap_or("");
        let mvm_case = if c.starts_with("triangular") {
            "triangular 1.0 | calibrated MVM".to_string()
        } else {
            case(pitch, "calibrated MVM")
        };
        let mvm = single(r, &mvm_case)
            .filter(|m| m.point != p.point)
            .and_then(|m| diff(r, p, m))
            .map_or("—".into(), |d| signed_points(&d));
        let petal = p
            .petal_rms_nm
            .map_or("—".into(), |x| format!("{:.1} ± {:.1}", x.mean, x.ci95));
        let _ = writeln!(
            s,
            "| {} | {n_act} | {n_cmd} | {} | {petal} | {mvm} |",
            c.replace(" | ", ", "),
            strehl_rms_cells(p)
        );
    }
    s
}
