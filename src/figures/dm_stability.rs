//! Beyond the paper (issue 12, E6): Fig. 9's stability run with a DM driven by Fourier
//! deconvolution, which boosts waffle 27.5× at c = 0.35 (`experiments/ext-dm-stability.toml`).

use super::cl_stability::{draw_stability, stability_claim};
use super::{Figure, Source, expect_experiment, no_notes};
use crate::experiment_file;

const FILE: (&str, &str) = experiment_file!("ext-dm-stability");

pub const FIGURE: Figure = Figure {
    id: "ext-dm-stability",
    title: "ext-dm-stability — Fig. 9's stability run with a DM (Fourier deconvolution)",
    what: "short-exposure Strehl over 2000 steps with a DM (projection (b), c = 0.35), Hudgin, edge, Gerchberg, with and without waffle filters",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &[
        "hudgin",
        "edge",
        "gerchberg 2",
        "hudgin, no waffle filter",
        "edge, no waffle filter",
        "gerchberg 2, no waffle filter",
    ],
    images: &["ext-dm-stability.png"],
    numbers: &[],
    draw: |o, dir| {
        draw_stability(
            expect_experiment(o, "ext-dm-stability")?,
            &dir.join("ext-dm-stability"),
            "Closed loop with a DM (Fourier deconvolution, c = 0.35): stability over time",
        )
    },
    claims: |o, judge| {
        o.experiment()
            .map(|r| {
                vec![stability_claim(
                    r,
                    judge,
                    "Paper Fig. 9 with a DM that amplifies waffle 27.5× (reference E6): Hudgin and edge correction drift, with or without waffle filters; Gerchberg stays stable, with or without them.",
                )]
            })
            .unwrap_or_default()
    },
    notes: no_notes,
};
