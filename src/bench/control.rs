//! Timing of the Fourier controllers' frame (`FourierController::step`: the POL bookkeeping and
//! the law per mode) and of their periodic estimate (OFC's gain search; PFC's periodograms, peaks,
//! velocity search, Riccati and replays), on synthetic frozen-flow telemetry of 1 or 3 layers.
//! The estimate runs once per `update_every_frames`; its row is its cost spread over the frames
//! between two estimates at the default cadence.

use super::{Timer, fastest_window};
use crate::control::{ControllerKind, ControllerSpec, FourierController};
use crate::reconstruct::ReconGrid;
use crate::results::BenchRow;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The layers of the synthetic telemetry: `(v_x, v_y)` m/s (Bond's set's directions).
const LAYERS: [(f64, f64); 3] = [(5.0, 0.0), (7.07, 7.07), (-20.0, 0.0)];
const FRAME_S: f64 = 1e-3;
const DELAY: usize = 2;

/// A controller of `kind` on the `nl × nl` grid after one estimate on `layers` layers of
/// synthetic telemetry, its spectrum and POL inputs, and the estimate's wall time, s.
fn trained(
    nl: usize,
    kind: ControllerKind,
    layers: usize,
) -> anyhow::Result<(FourierController, Vec<Complex64>, Vec<Complex64>, f64)> {
    let window = fastest_window::<f64>(nl);
    let grid = ReconGrid::new(nl, window, 8.0 / nl as f64)?;
    let spec = ControllerSpec {
        kind,
        telemetry_frames: 2048,
        update_every_frames: 2048,
        layers: layers.max(1),
        ..ControllerSpec::default()
    };
    let mut c = FourierController::new(&spec, &grid, 0.4, DELAY, FRAME_S);
    let modes = c.modes().clone();
    let n2 = modes.len();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // each layer's spatial spectrum ∝ |k|^(−11/6), drifting by e^(−i2π k·v T) per frame
    let amp: Vec<Vec<Complex64>> = (0..layers)
        .map(|_| {
            (0..n2)
                .map(|i| {
                    let (kx, ky) = modes.k_per_m(i);
                    let k = (kx * kx + ky * ky).sqrt().max(0.05);
                    Complex64::from_polar(k.powf(-11.0 / 6.0), rng.random_range(0.0..2.0 * PI))
                })
                .collect()
        })
        .collect();
    let pol_at = |t: usize, rng: &mut ChaCha8Rng| -> Vec<Complex64> {
        (0..n2)
            .map(|i| {
                let (kx, ky) = modes.k_per_m(i);
                let z: Complex64 = (0..layers)
                    .map(|l| {
                        let (vx, vy) = LAYERS[l];
                        amp[l][i]
                            * Complex64::from_polar(
                                1.0,
                                -2.0 * PI * (kx * vx + ky * vy) * FRAME_S * t as f64,
                            )
                    })
                    .sum();
                z + Complex64::new(rng.random_range(-0.01..0.01), rng.random_range(-0.01..0.01))
            })
            .collect()
    };
    let mut e = vec![Complex64::new(0.0, 0.0); n2];
    let mut z = Vec::new();
    // the leaky integrator has no telemetry to fill
    let frames = if c.needs_pol() {
        spec.telemetry_frames
    } else {
        1
    };
    for t in 0..frames {
        z = pol_at(t, &mut rng);
        e.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
        c.step(&mut e, Some(&z));
    }
    let estimate_s = c.report().estimate_s;
    Ok((c, e, z, estimate_s))
}

fn row(nl: usize, name: String, layers: usize, n_modes: usize, us: f64) -> BenchRow {
    BenchRow {
        n_lenslets: nl,
        reconstructor: name,
        iterations: layers,
        precision: "f64".into(),
        us_per_frame: us,
        transform_us: f64::NAN,
        iterate: String::new(),
        window: 0,
        n_modes,
        n_slopes: 0,
        exact_matrix: true,
    }
}

/// The control rows of `bench`: at 40×40 and 80×80, the leaky integrator, OFC and PFC (1 and 3
/// layers) per frame, and OFC's and PFC's estimates per frame at the default cadence. The
/// estimate rows are one measurement each (not a median): their `us_per_frame` is already set.
pub fn control_timers(frames: usize) -> anyhow::Result<(Vec<Timer>, Vec<BenchRow>)> {
    let every = ControllerSpec::default().update_every_frames as f64;
    let mut timers = Vec::new();
    let mut once = Vec::new();
    for nl in [40, 80] {
        for (kind, name, layers) in [
            (ControllerKind::Leaky, "control-leaky", 1),
            (ControllerKind::Ofc, "control-ofc", 1),
            (ControllerKind::Pfc, "control-pfc", 1),
            (ControllerKind::Pfc, "control-pfc", 3),
        ] {
            let (mut c, e0, z, estimate_s) = trained(nl, kind, layers)?;
            let n2 = c.modes().len();
            if kind != ControllerKind::Leaky {
                once.push(row(
                    nl,
                    format!("{name}-estimate"),
                    layers,
                    n2,
                    estimate_s * 1e6 / every,
                ));
            }
            let mut e = e0.clone();
            timers.push(Timer {
                row: row(nl, name.into(), layers, n2, f64::NAN),
                frame: Box::new(move || {
                    e.copy_from_slice(&e0);
                    c.step(&mut e, Some(&z));
                }),
                transforms: None,
                frames,
                scale: 1.0,
            });
        }
    }
    Ok((timers, once))
}
