//! Noise propagation measured through the closed loop.

use super::*;

/// Closed-loop noise propagation measured through the loop: zero turbulence, the geometric SH of
/// the correction plus unit-variance white slope noise, the same reconstructor (fresh buffers),
/// gain and delay, and the ideal corrector. Returns the steady-state variance of the correction
/// over the valid-lenslet pixels (piston removed, rad² at the WFS wavelength) after each of
/// `frames` updates following `warmup` ones, per unit slope-noise variance. For a pure integrator
/// with an ideal projector this is `η·g/(2 − g)`; unstable modes make it grow.
#[allow(clippy::too_many_arguments)] // the loop's parts and its schedule
pub fn loop_noise_propagation(
    reconstructor: &dyn Reconstructor,
    pupil: &Array2<f64>,
    geometry: &LensletGeometry,
    wfs_wavelength_m: f64,
    params: &LoopParams,
    frames: usize,
    warmup: usize,
    rng: &mut SimRng,
) -> f64 {
    let npx = pupil.nrows();
    let mut sensor = GeometricSh::new(pupil, geometry, wfs_wavelength_m, 1.0);
    let science = SciencePath {
        camera: None,
        psd: PsdEstimator::new(npx, 1.0),
        mask: geometry.valid_pixels(),
        petals: None,
        wfs_wavelength_m,
    };
    let lane = Lane::new(
        reconstructor.fresh(),
        Box::new(IdealCorrector::new(npx)),
        Controller::for_loop(params),
        npx,
    );
    // The residual the camera sees at frame k is minus the correction after k updates, so the
    // variance after updates warmup+1 … warmup+frames is that of frames warmup+1 … warmup+frames.
    let schedule = LoopParams {
        mode: LoopMode::Closed,
        warmup_frames: warmup + 1,
        exposure_frames: frames,
        ..*params
    };
    let out = run(
        &mut NoTurbulence,
        &mut sensor,
        &science,
        vec![lane],
        &schedule,
        Products::default(),
        rng,
        &mut [&mut NoObserver],
    );
    out[0].residual_var_wfs_rad2
}
