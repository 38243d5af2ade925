//! Timing of the whole closed loop, split by stage.

use super::*;

/// Runs of the end-to-end loop (each seconds long); the fastest is reported.
pub const E2E_RUNS: usize = 3;

/// Runs `frames` closed-loop frames of `point` on this thread [`E2E_RUNS`] times (the same
/// seeds) and reports the fastest run with its split: on a shared machine interference only ever
/// adds time, so the fastest run is the best estimate of the code's speed.
pub fn bench_e2e(point: &Point, label: &str, frames: usize) -> anyhow::Result<E2eRow> {
    bench_e2e_estimating(point, label, frames).map(|(row, _)| row)
}

/// [`bench_e2e`], with the fastest run's Fourier-controller estimates per frame, ms (0 for
/// another controller; they are part of its reconstruction stage).
pub fn bench_e2e_estimating(
    point: &Point,
    label: &str,
    frames: usize,
) -> anyhow::Result<(E2eRow, f64)> {
    let mut best: Option<(E2eRow, f64)> = None;
    for _ in 0..E2E_RUNS {
        let run = e2e_once(point, label, frames)?;
        if best
            .as_ref()
            .is_none_or(|b| run.0.frames_per_s > b.0.frames_per_s)
        {
            best = Some(run);
        }
    }
    Ok(best.expect("at least one pass"))
}

fn e2e_once(point: &Point, label: &str, frames: usize) -> anyhow::Result<(E2eRow, f64)> {
    let mut config = point.config.clone();
    config.loop_.warmup_frames = 0;
    config.loop_.exposure_frames = frames;
    let p = point
        .reconfigured(config)
        .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    let (pupil, lenslets) = pupil_and_lenslets(&p)?;
    let mut sensor = build_sensor(&p, &pupil, &lenslets)?;
    let science = build_science(&p, &pupil);
    let lane = build_lane(&p, sensor.as_ref(), None)?;
    let mut alone = lane.reconstructor.fresh();
    let mut atm = build_atmosphere(&p, frames + 1, &mut ChaCha8Rng::seed_from_u64(4));
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let t = Instant::now();
    let out = crate::control::run(
        atm.as_mut(),
        sensor.as_mut(),
        &science,
        vec![lane],
        &p.config.loop_,
        crate::control::Products::default(),
        &mut rng,
        &mut [&mut crate::control::NoObserver],
    );
    let wall = t.elapsed().as_secs_f64();
    let tm = out[0].times;
    // The reconstructor alone on the slopes of the first turbulence frame (not where the
    // calibrated MVM maps the slopes to commands itself).
    let (reconstructor_ms, pupil_phase_ms) = if calibrated_mvm(&p) {
        (None, None)
    } else {
        let npx = science.mask.nrows();
        let mut turbulence_m = Array2::zeros((npx, npx));
        atm.opd_m(0, &mut turbulence_m);
        let mut slopes = crate::wfs::Slopes::zeros(sensor.geometry().n_lenslets);
        sensor.measure(&turbulence_m, &mut rng, &mut slopes);
        let (sx, sy) = slopes.as_slices();
        let mut pupil_phase = vec![0.0; npx * npx];
        (
            Some(time_us(ALONE_FRAMES, || alone.reconstruct(sx, sy)) / 1e3),
            Some(time_us(ALONE_FRAMES, || alone.phase_pupil(&mut pupil_phase)) / 1e3),
        )
    };
    let ms = |s: f64| s / frames as f64 * 1e3;
    let estimate_ms = out[0]
        .control
        .as_ref()
        .map_or(0.0, |c| c.estimate_s_per_frame * 1e3);
    let row = E2eRow {
        config: label.into(),
        frames,
        frames_per_s: frames as f64 / wall,
        atmosphere_ms: ms(tm.atmosphere_s),
        wfs_ms: ms(tm.wfs_s),
        reconstruction_ms: ms(tm.reconstruction_s),
        science_ms: ms(tm.science_s),
        interaction_matrix_s: None,
        svd_s: None,
        reconstructor_ms,
        pupil_phase_ms,
    };
    Ok((row, estimate_ms))
}

/// Whether the point's corrector is the calibrated MVM.
fn calibrated_mvm(p: &Point) -> bool {
    matches!(
        p.config.corrector,
        crate::experiment::spec::CorrectorSpec::Dm {
            projection: crate::correct::dm::DmProjection::CalibratedMvm,
            ..
        }
    )
}

/// Frames of the reconstructor timed alone after each end-to-end run.
const ALONE_FRAMES: usize = 200;
