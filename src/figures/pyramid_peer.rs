//! Beyond the paper (issue 35, P1 closed loop): ext-dm-peer's OOPAO-like loop with a 20 × 20
//! modulated pyramid (`experiments/ext-pyramid-peer.toml`) — the calibrated MVM and the Fourier
//! reconstructor on its closed-form model driving the same DM — beside OOPAO 1.0.0's own loop on
//! the same circle (`tools/versus-oopao/run.sh pyramid`, `results/tables/versus_oopao_pyramid.csv`).

use super::common::{csv_numbers, paired_difference, signed_points, strehl_by_seed};
use super::dm_peer::{CASES, FOURIER, MVM, case_rows, draw_loops, point};
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment};
use crate::experiment_file;
use crate::results::Stat;
use std::fmt::Write;

const FILE: (&str, &str) = experiment_file!("ext-pyramid-peer");
/// OOPAO 1.0.0 on the same configuration, measured by `tools/versus-oopao/run.sh pyramid`.
const OOPAO_CSV: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/results/tables/versus_oopao_pyramid.csv"
));
const OOPAO_FILE: &str = "results/tables/versus_oopao_pyramid.csv";

pub const FIGURE: Figure = Figure {
    id: "ext-pyramid-peer",
    title: "ext-pyramid-peer — the pyramid on an OOPAO-like loop: calibrated MVM and Fourier reconstructor, beside OOPAO",
    what: "20×20 pyramid R 3, DM on the radius rule: calibrated MVM vs Fourier Gerchberg 2 on the pyramid's closed-form model, K Strehl and residual; OOPAO's own loop",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &CASES,
    images: &["ext-pyramid-peer.png"],
    numbers: &[],
    draw: |o, dir| {
        draw_loops(
            expect_experiment(o, "ext-pyramid-peer")?,
            &dir.join("ext-pyramid-peer"),
            "OOPAO-like loop, 20×20 pyramid (R = 3 λ/D), DM c = 0.35, g = 0.4",
            (0.85, 0.96),
        )
    },
    claims,
    notes,
};

/// OOPAO's K Strehl per seed.
fn oopao_strehl() -> Result<Vec<f64>, String> {
    csv_numbers(OOPAO_CSV, "strehl_k")
}

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let (Some(m), Some(f)) = (point(r, MVM), point(r, FOURIER)) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Ok(v) = oopao_strehl() {
        let peer = Stat::of(&v);
        let gap = m.long_strehl.mean - peer.mean;
        out.push((
            "Issue 35, P1: the pyramid's calibrated-MVM loop gives OOPAO 1.0.0's K Strehl on the same configuration (its own screens and noise), within the two 95 % intervals.".into(),
            format!(
                "fourier-ao {:.2} ± {:.2} % ({} seeds), OOPAO {:.2} ± {:.2} % ({} seeds); gap {:+.2} points",
                100.0 * m.long_strehl.mean,
                100.0 * m.long_strehl.ci95,
                m.long_strehl.n,
                100.0 * peer.mean,
                100.0 * peer.ci95,
                peer.n,
                100.0 * gap
            ),
            judge.verdict(gap.abs() <= m.long_strehl.ci95 + peer.ci95),
        ));
    }
    if let Some(d) = paired_difference(&strehl_by_seed(r, f), &strehl_by_seed(r, m)) {
        out.push((
            "Paper §1 premise with the pyramid: the Fourier reconstructor (Gerchberg 2 on the pyramid's 2-D closed-form model) reaches the calibrated MVM's K Strehl within 1 point.".into(),
            format!("Fourier − MVM {} points, paired by seed", signed_points(&d)),
            judge.verdict(d.mean.abs() + d.ci95 <= 0.01),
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
        "\nLong-exposure K Strehl and residual rms, mean ± 95 % CI over {} seeds; OOPAO 1.0.0 on the same configuration and the same binary circle (`tools/versus-oopao/run.sh pyramid`, `{OOPAO_FILE}`, its own screens and noise):\n\n| loop | K Strehl [%] | residual rms [nm] |\n|---|---|---|",
        r.n_seeds()
    );
    s.push_str(&case_rows(r, "fourier-ao, "));
    if let (Ok(k), Ok(nm)) = (oopao_strehl(), csv_numbers(OOPAO_CSV, "residual_rms_nm")) {
        let (k, nm) = (Stat::of(&k), Stat::of(&nm));
        let _ = writeln!(
            s,
            "| OOPAO 1.0.0, calibrated MVM | {:.2} ± {:.2} | {:.1} ± {:.1} |",
            100.0 * k.mean,
            100.0 * k.ci95,
            nm.mean,
            nm.ci95
        );
    }
    s
}
