//! Paper Fig. 8: closed-loop noise propagation vs Gerchberg iteration, measured through the loop
//! (zero turbulence, unit white slope noise, the run's reconstructor, gain and delay).

use super::common::noise_vs_iteration;
use super::{Figure, Source, expect_experiment, no_claims, no_notes};
use crate::experiment_file;

const FILE: (&str, &str) = experiment_file!("fig-cl-noise");

pub const FIGURE: Figure = Figure {
    id: "fig-cl-noise",
    title: "Fig. 8 — closed-loop noise propagation",
    what: "closed-loop noise propagation vs iteration",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["gerchberg", "hudgin"],
    images: &["fig-cl-noise.png"],
    numbers: &[],
    draw: |o, dir| {
        let r = expect_experiment(o, "fig-cl-noise")?;
        let l = &r.plan.points[0].config.loop_;
        noise_vs_iteration(
            r,
            &dir.join("fig-cl-noise"),
            &format!(
                "Closed loop: noise propagation measured through the loop (g = {}, {}-frame delay)",
                l.gain, l.delay_frames
            ),
        )
    },
    claims: no_claims,
    notes: no_notes,
};
