//! Beyond the paper (issue 41): ext-dm-peer's OOPAO SPHERE-like loop on four binary pupils
//! (`experiments/ext-dm-pupils.toml`) — the calibrated MVM and the Fourier reconstructor on the
//! same DM — beside OOPAO 1.0.0's own loop on the same masks (`tools/versus-oopao/run.sh pupils`,
//! committed in `results/tables/versus_oopao_pupils.csv`), then the VLT MVM with one thing
//! changed at a time to find what costs it.

mod chart;
mod claims;

use self::claims::{claims, notes};
use super::common::{csv_column, csv_numbers};
use super::plot::save;
use super::{Figure, Source, expect_experiment};
use crate::experiment_file;
use crate::results::{ExperimentResult, PointSummary, Stat, exposure_petal_rms_nm};
use chart::Chart;

const FILE: (&str, &str) = experiment_file!("ext-dm-pupils");
/// OOPAO 1.0.0 on the same masks, measured by `tools/versus-oopao/run.sh pupils`.
const OOPAO_CSV: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/results/tables/versus_oopao_pupils.csv"
));
const OOPAO_FILE: &str = "results/tables/versus_oopao_pupils.csv";

const PUPILS: [&str; 4] = ["circle", "annulus", "vlt", "elt-mini"];
const MVM: &str = "calibrated MVM";
const MVM_50NM: &str = "calibrated MVM | 50 nm stroke";
const FOURIER: &str = "fourier gerchberg 2";
/// Every case the figure reads.
const CASES: [&str; 19] = [
    "circle | calibrated MVM",
    "circle | fourier gerchberg 2",
    "annulus | calibrated MVM",
    "annulus | fourier gerchberg 2",
    "vlt | calibrated MVM",
    "vlt | fourier gerchberg 2",
    "elt-mini | calibrated MVM",
    "elt-mini | fourier gerchberg 2",
    "vlt | calibrated MVM | no cog threshold",
    "vlt 80 mm spiders | calibrated MVM",
    "vlt grey | calibrated MVM",
    "vlt grey | fourier gerchberg 2",
    "vlt | calibrated MVM | geometric SH",
    "elt-mini grey | calibrated MVM",
    "elt-mini | calibrated MVM | geometric SH",
    "circle | calibrated MVM | 50 nm stroke",
    "annulus | calibrated MVM | 50 nm stroke",
    "vlt | calibrated MVM | 50 nm stroke",
    "elt-mini | calibrated MVM | 50 nm stroke",
];
/// The VLT MVM with one change each (case, what changed, the OOPAO variant run alike).
const VLT_CHANGES: [(&str, &str, Option<Variant>); 6] = [
    ("vlt | calibrated MVM", "baseline", Some(AS_SCRIPT)),
    (
        "vlt | calibrated MVM | no cog threshold",
        "no threshold",
        Some(NO_THRESHOLD),
    ),
    ("vlt 80 mm spiders | calibrated MVM", "80 mm spiders", None),
    ("vlt grey | calibrated MVM", "grey pupil", None),
    ("vlt | calibrated MVM | geometric SH", "geometric SH", None),
    (
        "vlt | calibrated MVM | 50 nm stroke",
        "50 nm stroke",
        Some(STROKE_50NM),
    ),
];

pub const FIGURE: Figure = Figure {
    id: "ext-dm-pupils",
    title: "ext-dm-pupils — the calibrated MVM and the Fourier reconstructor on spidered pupils, beside OOPAO",
    what: "ext-dm-peer's loop on circle, annulus, VLT UT3 and ELT-mini binary masks: MVM, Fourier G2 and OOPAO's MVM; what costs the VLT MVM",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-dm-pupils.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "ext-dm-pupils")?;
        let peer = oopao_rows().map_err(|e| anyhow::anyhow!("{OOPAO_FILE}: {e}"))?;
        save(
            &dir.join("ext-dm-pupils"),
            (1500, 640),
            &Chart { r, peer: &peer },
        )
    },
    claims,
    notes,
};

/// One OOPAO run: pupil, its centre-of-gravity threshold and push–pull stroke, K Strehl, petal
/// rms (nm).
struct PeerRow {
    pupil: String,
    threshold: f64,
    stroke_m: f64,
    strehl: f64,
    petal_nm: f64,
}

/// A variant of the OOPAO runs: centre-of-gravity threshold and stroke (m).
type Variant = (f64, f64);
/// The OOPAO script's own calibration: 1 % threshold, 10 nm stroke.
const AS_SCRIPT: Variant = (0.01, 1e-8);
const NO_THRESHOLD: Variant = (0.0, 1e-8);
const STROKE_50NM: Variant = (0.01, 5e-8);

fn oopao_rows() -> Result<Vec<PeerRow>, String> {
    let pupils = csv_column(OOPAO_CSV, "pupil")?;
    let num = |name: &str| csv_numbers(OOPAO_CSV, name);
    let (threshold, stroke) = (num("threshold_cog")?, num("stroke_m")?);
    let (strehl, petal) = (num("strehl_k")?, num("petal_rms_nm")?);
    Ok((0..pupils.len())
        .map(|i| PeerRow {
            pupil: pupils[i].to_string(),
            threshold: threshold[i],
            stroke_m: stroke[i],
            strehl: strehl[i],
            petal_nm: petal[i],
        })
        .collect())
}

/// The peer's runs on `pupil` in `variant`.
fn peer_runs<'a>(
    peer: &'a [PeerRow],
    pupil: &'a str,
    variant: Variant,
) -> impl Iterator<Item = &'a PeerRow> {
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-12);
    peer.iter().filter(move |r| {
        r.pupil == pupil && same(r.threshold, variant.0) && same(r.stroke_m, variant.1)
    })
}

/// The peer's K Strehl over its seeds on `pupil` in `variant` (`None` without a run), and the
/// seeds' values.
fn peer_strehl(peer: &[PeerRow], pupil: &str, variant: Variant) -> Option<(Stat, Vec<f64>)> {
    let v: Vec<f64> = peer_runs(peer, pupil, variant).map(|r| r.strehl).collect();
    (!v.is_empty()).then(|| (Stat::of(&v), v))
}

fn point<'a>(r: &'a ExperimentResult, case: &str) -> Option<&'a PointSummary> {
    r.select(case, None, None).into_iter().next()
}

fn case(pupil: &str, recon: &str) -> String {
    format!("{pupil} | {recon}")
}

/// Per-seed K Strehl and petal rms (nm) of a point.
fn seeds_of(r: &ExperimentResult, s: &PointSummary) -> Vec<(f64, f64)> {
    r.records_of(s.point)
        .into_iter()
        .map(|x| {
            let petal = exposure_petal_rms_nm(x).unwrap_or(0.0);
            (x.output.long_strehl, petal)
        })
        .collect()
}
