//! Paper Fig. 6: the open-loop noise-propagation coefficient (Zou & Rolland 2006) vs Gerchberg
//! iteration, exact from the impulse responses of the whole reconstruction chain.

use super::common::noise_vs_iteration;
use super::{Claim, Figure, Judge, Outcome, Source, expect_experiment, no_notes};
use crate::experiment_file;

const FILE: (&str, &str) = experiment_file!("fig-ol-noise");

pub const FIGURE: Figure = Figure {
    id: "fig-ol-noise",
    title: "Fig. 6 — open-loop noise propagation",
    what: "open-loop noise propagation vs iteration",
    file: FILE.0,
    text: FILE.1,
    source: Source::Experiment,
    cases: &["gerchberg", "hudgin"],
    images: &["fig-ol-noise.png"],
    numbers: &[],
    draw: |o, dir| {
        noise_vs_iteration(
            expect_experiment(o, "fig-ol-noise")?,
            &dir.join("fig-ol-noise"),
            "Open loop: noise propagation (Zou & Rolland) vs Gerchberg iteration",
        )
    },
    claims,
    notes: no_notes,
};

fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let mut txt = Vec::new();
    let mut ok_less = true;
    let mut ok_rise = true;
    for w in [3, 6] {
        let h = r.pick("hudgin", Some(w), None, None).and_then(|s| s.eta);
        let g1 = r
            .pick("gerchberg", Some(w), Some(true), Some(1))
            .and_then(|s| s.eta);
        let g1n = r
            .pick("gerchberg", Some(w), Some(false), Some(1))
            .and_then(|s| s.eta);
        let g10 = r
            .select("gerchberg", Some(w), Some(false))
            .last()
            .and_then(|s| s.eta);
        if let (Some(h), Some(g1), Some(g1n), Some(g10)) = (h, g1, g1n, g10) {
            txt.push(format!(
                "n={w}: Hudgin {h:.3}, Gerchberg 1 it {g1n:.3} (periodic {g1:.3}), last {g10:.3}"
            ));
            ok_less &= g1 < h && g1n < h;
            ok_rise &= g10 > g1n && g1 > g1n;
        }
    }
    vec![
        (
            "Gerchberg propagates less noise than Hudgin.".into(),
            txt.join("; "),
            judge.verdict(ok_less),
        ),
        (
            "Noise propagation rises with iterations and with the periodic condition.".into(),
            "see the values above and the figure".into(),
            judge.verdict(ok_rise),
        ),
    ]
}
