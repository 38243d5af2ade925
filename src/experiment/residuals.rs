//! The residual phases of one closed-loop job at chosen frames — the working points of a sensor
//! that a probe then measures around (the pyramid's optical gains in closed loop). The job runs
//! on its own streams, so the residuals are those of the experiment's job of the same seed.

use super::build::{build_atmosphere, build_lane, build_science, build_sensor, pupil_and_lenslets};
use super::plan::Plan;
use crate::control::{FrameObserver, FrameView, Products};
use crate::random::stream_rng;
use ndarray::Array2;
use std::f64::consts::PI;

/// Keeps the residual of the frames it wants, in radians at the WFS wavelength.
struct Capture<'a> {
    frames: &'a [usize],
    rad_per_m: f64,
    taken: Vec<Array2<f64>>,
}

impl FrameObserver for Capture<'_> {
    fn wants(&self, step: usize) -> bool {
        self.frames.contains(&step)
    }

    fn frame(&mut self, view: &FrameView<'_>) {
        self.taken
            .push(view.residual_m.mapv(|v| v * self.rad_per_m));
    }
}

/// The residual phase (radians at the WFS wavelength, the pupil grid) of point `point`'s job of
/// `seed` at each of `frames` (loop steps, warm-up included), in order.
pub fn residuals_at(
    plan: &Plan,
    point: usize,
    seed: u64,
    frames: &[usize],
) -> anyhow::Result<Vec<Array2<f64>>> {
    let p = &plan.points[point];
    let c = &p.config;
    let last = c.loop_.warmup_frames + c.loop_.exposure_frames;
    if let Some(f) = frames.iter().find(|&&f| f >= last) {
        anyhow::bail!("{}: frame {f} is past the run's {last} frames", plan.name);
    }
    let (pupil, lenslets) = pupil_and_lenslets(p)?;
    let mut sensor = build_sensor(p, &pupil, &lenslets)?;
    let science = build_science(p, &pupil);
    let lane = build_lane(p, sensor.as_ref(), None)?;
    let mut atm = build_atmosphere(
        p,
        c.loop_.atmosphere_steps(),
        &mut stream_rng(&plan.stream, "atmosphere", seed),
    );
    let mut rng = stream_rng(&plan.stream, "wfs-noise", seed);
    let mut capture = Capture {
        frames,
        rad_per_m: 2.0 * PI / p.resolved.wfs_wavelength_m(),
        taken: Vec::new(),
    };
    crate::control::run(
        atm.as_mut(),
        sensor.as_mut(),
        &science,
        vec![lane],
        &c.loop_,
        Products::default(),
        &mut rng,
        &mut [&mut capture],
    );
    Ok(capture.taken)
}
