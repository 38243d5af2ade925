//! The frame step in the order of the optical path, and the run over every frame.

use super::*;

/// Buffers and switches of one frame, shared by the lanes.
struct Frame {
    step: usize,
    closed: bool,
    /// Closed loop without delay: the camera sees the residual after this frame's update.
    no_delay: bool,
    exposing: bool,
    products: Products,
    turbulence_m: Array2<f64>,
    slopes: Slopes,
    opd_per_rad_m: f64,
    camera_scratch: Option<CameraScratch>,
    /// The closed loop's turbulence variance over the science mask this frame (m²), found with
    /// the residual's.
    turbulence_var_m2: Option<f64>,
}

/// Seconds since `t`, and `t` moved to now.
fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = (now - *t).as_secs_f64();
    *t = now;
    s
}

/// One frame of one lane, in the order of the optical path (the frame step of every loop).
fn frame_step(
    lane: &mut Lane,
    f: &mut Frame,
    sensor: &mut dyn WaveFrontSensor,
    science: &SciencePath,
    rng: &mut SimRng,
    observer: &mut dyn FrameObserver,
) {
    let mut t = Instant::now();
    if f.closed {
        lane.corrector
            .residual(&lane.commands, &f.turbulence_m, &mut lane.residual_m);
        sensor.measure(&lane.residual_m, rng, &mut f.slopes);
        if let Some(factor) = sensor.final_filter_factor(lane.reconstructor.grid()) {
            lane.reconstructor.set_final_filter_factor(&factor);
        }
    }
    let wfs_s = lap(&mut t);
    let mut estimate = Estimate::new(
        &mut *lane.reconstructor,
        &mut lane.estimate_m,
        f.opd_per_rad_m,
        f.slopes.as_slices(),
    );
    lane.controller.control_spectrum(
        &mut estimate,
        &f.turbulence_m,
        &lane.residual_m,
        &f.slopes,
        rng,
    );
    let increment = lane.corrector.increment(&mut estimate);
    lane.controller.update(increment, &mut lane.commands);
    // The observer sees the reconstructor's pupil estimate, the snapshot its extended slopes,
    // also where the corrector maps slopes to commands itself (the calibrated MVM).
    let wants = observer.wants(f.step);
    if wants {
        estimate.pupil_opd_m();
    } else if f.exposing && f.products.snapshot {
        estimate.reconstructor();
    }
    if !f.closed || f.no_delay {
        lane.corrector
            .residual(&lane.commands, &f.turbulence_m, &mut lane.residual_m);
    }
    let reconstruction_s = lap(&mut t);
    let strehl = observe(lane, f, science);
    if wants {
        show(lane, f, strehl, observer);
    }
    let times = &mut lane.out.times;
    times.wfs_s += wfs_s;
    times.reconstruction_s += reconstruction_s;
    times.science_s += lap(&mut t);
}

/// Hands the frame to an observer (the pupil estimate was computed in the frame step).
fn show(lane: &mut Lane, f: &Frame, strehl: f64, observer: &mut dyn FrameObserver) {
    let (ex, ey) = lane.reconstructor.extended_slopes();
    observer.frame(&FrameView {
        step: f.step,
        turbulence_m: &f.turbulence_m,
        residual_m: &lane.residual_m,
        reconstruction_m: &lane.estimate_m,
        slopes_x_rad: &f.slopes.x,
        slopes_y_rad: &f.slopes.y,
        extended_x_rad: ex,
        extended_y_rad: ey,
        strehl,
    });
}

/// The science path on one lane's residual: instantaneous Strehl and rms every frame, and over
/// the exposure the sums of the long-exposure products. Returns the Strehl (NaN without camera).
fn observe(lane: &mut Lane, f: &mut Frame, science: &SciencePath) -> f64 {
    let resid = &lane.residual_m;
    let strehl = science
        .camera
        .as_ref()
        .map_or(f64::NAN, |c| c.strehl_on_axis(resid));
    // a closed loop judges its residual against the turbulence: both variances in one pass
    let var = if f.closed {
        let (var, turbulence) = masked_variance_pair(resid, &f.turbulence_m, &science.mask);
        f.turbulence_var_m2 = Some(turbulence);
        var
    } else {
        masked_variance(resid, &science.mask)
    };
    if science.camera.is_some() {
        lane.out.strehl.push(strehl);
    }
    lane.out.residual_rms_nm.push(var.sqrt() * 1e9);
    if let Some(pm) = &science.petals {
        lane.petal_now.resize(pm.n_sectors(), 0.0);
        let rms = pm.rms(resid, &mut lane.petal_now);
        lane.out.petal_rms_nm.push(rms * 1e9);
        if f.exposing {
            lane.petal_sum.resize(pm.n_sectors(), 0.0);
            lane.petal_sum
                .iter_mut()
                .zip(&lane.petal_now)
                .for_each(|(s, p)| *s += p);
        }
    }
    if f.exposing && f.products.snapshot && lane.out.snapshot.is_none() {
        lane.out.snapshot = Some(Snapshot {
            n_lenslets: f.slopes.x.nrows(),
            grid_n: lane.reconstructor.grid().n(),
            measured_x_rad: f.slopes.x.iter().copied().collect(),
            extended_x_rad: lane.reconstructor.extended_slopes().0.to_vec(),
        });
    }
    if f.exposing {
        if science.camera.is_some() {
            lane.strehl_sum += strehl;
        }
        lane.var_sum += var;
        if let (true, Some(camera), Some(cs)) =
            (f.products.psf, &science.camera, &mut f.camera_scratch)
        {
            let side = camera.psf_side();
            let acc = lane
                .psf_sum
                .get_or_insert_with(|| Array2::zeros((side, side)));
            camera.add_psf(resid, cs, acc);
        }
        if f.products.psd {
            let k = 2.0 * PI / science.wfs_wavelength_m;
            accumulate(
                &mut lane.psd_sum,
                science.psd.psd_2d(&resid.mapv(|v| v * k)),
            );
        }
    }
    strehl
}

/// `sum += v` element-wise (the first `v` initialises an empty `sum`).
fn accumulate(sum: &mut Vec<f64>, v: Vec<f64>) {
    if sum.is_empty() {
        *sum = v;
    } else {
        sum.iter_mut().zip(&v).for_each(|(a, b)| *a += b);
    }
}

/// Runs the loop over `turbulence` for each lane. In open loop every lane sees the same frames and
/// slopes (the measurement does not depend on the lane); closed loop takes exactly one lane.
/// `rng` drives the sensor noise; `observers[i]` watches lane `i`.
#[allow(clippy::too_many_arguments)] // the parts of the optical path, the schedule and the sinks
pub fn run(
    turbulence: &mut dyn Turbulence,
    sensor: &mut dyn WaveFrontSensor,
    science: &SciencePath,
    mut lanes: Vec<Lane>,
    params: &LoopParams,
    products: Products,
    rng: &mut SimRng,
    observers: &mut [&mut dyn FrameObserver],
) -> Vec<RunOutput> {
    let closed = params.mode == LoopMode::Closed;
    assert!(!closed || lanes.len() == 1, "closed loop runs one lane");
    assert_eq!(lanes.len(), observers.len());
    let npx = science.mask.nrows();
    let mut f = Frame {
        step: 0,
        closed,
        no_delay: closed && params.delay_frames == 0,
        exposing: false,
        products,
        turbulence_m: Array2::zeros((npx, npx)),
        slopes: Slopes::zeros(sensor.geometry().n_lenslets),
        opd_per_rad_m: opd_per_rad_m(science.wfs_wavelength_m),
        camera_scratch: science.camera.as_ref().map(|c| c.make_scratch()),
        turbulence_var_m2: None,
    };
    let k_wfs = 2.0 * PI / science.wfs_wavelength_m;
    let mut psd_turbulence: Vec<f64> = Vec::new();
    let mut turbulence_rms_nm = Vec::new();
    let mut shared = StageTimes::default();
    for step in 0..params.warmup_frames + params.exposure_frames {
        let mut t = Instant::now();
        turbulence.opd_m(step * params.stride(), &mut f.turbulence_m);
        shared.atmosphere_s += lap(&mut t);
        f.step = step;
        f.exposing = step >= params.warmup_frames;
        if !closed {
            sensor.measure(&f.turbulence_m, rng, &mut f.slopes);
            shared.wfs_s += lap(&mut t);
        }
        if f.exposing && products.psd {
            accumulate(
                &mut psd_turbulence,
                science.psd.psd_2d(&f.turbulence_m.mapv(|v| v * k_wfs)),
            );
        }
        for (lane, obs) in lanes.iter_mut().zip(observers.iter_mut()) {
            frame_step(lane, &mut f, sensor, science, rng, &mut **obs);
        }
        // what a closed loop's convergence is judged against (open loops have none)
        if let Some(var) = f.turbulence_var_m2.take() {
            turbulence_rms_nm.push(var.sqrt() * 1e9);
        }
    }
    let optical_gains = match (sensor.optical_gains(), lanes.first()) {
        (Some(og), Some(lane)) => along_x(og, lane.reconstructor.grid()),
        _ => Vec::new(),
    };
    let mut out = finish(lanes, science, params, &psd_turbulence, shared);
    for o in &mut out {
        o.turbulence_rms_nm.clone_from(&turbulence_rms_nm);
    }
    if let Some(first) = out.first_mut() {
        first.optical_gains = optical_gains;
    }
    out
}

/// `(ν_x cycles per pupil, v)` of a grid quantity (`N × N`, natural layout) along `ν_y = 0`, from
/// 0 to the Nyquist frequency.
fn along_x(v: &[f64], grid: &ReconGrid) -> Vec<(f64, f64)> {
    let diameter_m = grid.n_lenslets as f64 * grid.pitch_m;
    (0..=grid.n() / 2)
        .map(|q| (grid.freq_per_m(q).abs() * diameter_m, v[q]))
        .collect()
}

/// Long-exposure products of each lane; shared stage times split evenly between the lanes.
fn finish(
    lanes: Vec<Lane>,
    science: &SciencePath,
    params: &LoopParams,
    psd_turbulence: &[f64],
    shared: StageTimes,
) -> Vec<RunOutput> {
    let n = params.exposure_frames.max(1) as f64;
    let k_wfs = 2.0 * PI / science.wfs_wavelength_m;
    let share = 1.0 / lanes.len() as f64;
    let psd_t: Vec<f64> = psd_turbulence.iter().map(|v| v / n).collect();
    lanes
        .into_iter()
        .map(|mut lane| {
            let mut out = std::mem::take(&mut lane.out);
            out.long_strehl = lane.strehl_sum / n;
            out.residual_var_wfs_rad2 = lane.var_sum / n * k_wfs * k_wfs;
            out.petal_piston_nm = lane.petal_sum.iter().map(|s| s / n * 1e9).collect();
            if let Some(camera) = &science.camera {
                let k_sci = 2.0 * PI / camera.wavelength_m;
                out.marechal = (-(lane.var_sum / n) * k_sci * k_sci).exp();
                if let Some(mut psf) = lane.psf_sum.take() {
                    psf.mapv_inplace(|v| v / n);
                    // behind a coronagraph the image is the raw contrast, not a PSF
                    if camera.coronagraph.is_none() {
                        out.long_strehl_peak = Some(camera.strehl_peak(&psf));
                        out.long_strehl_otf =
                            Some(camera.strehl_otf_abs(&psf, &mut camera.make_scratch()));
                    }
                    out.psf = Some(psf);
                }
            }
            if !lane.psd_sum.is_empty() {
                lane.psd_sum.iter_mut().for_each(|v| *v /= n);
                out.psd_residual = science.psd.radial(&lane.psd_sum);
                let side = (lane.psd_sum.len() as f64).sqrt() as usize;
                out.psd_residual_2d =
                    Array2::from_shape_vec((side, side), lane.psd_sum.clone()).ok();
                out.psd_turbulence = science.psd.radial(&psd_t);
            }
            out.control = lane
                .controller
                .spectral()
                .map(|law| control_summary(law, params));
            out.times.atmosphere_s += shared.atmosphere_s * share;
            out.times.wfs_s += shared.wfs_s * share;
            out
        })
        .collect()
}

/// What a Fourier controller ends a run with.
fn control_summary(law: &FourierController, params: &LoopParams) -> ControlSummary {
    let n = law.modes().n();
    let g = law.gains();
    let r = law.report();
    let frames = (params.warmup_frames + params.exposure_frames).max(1) as f64;
    ControlSummary {
        gain_map: (0..n * n).map(|i| g[(i % n) * n + i / n]).collect(),
        grid_n: n,
        layers: triples(&r.layers),
        layer_history: r
            .layer_history
            .iter()
            .map(|(frame, layers)| (*frame, triples(layers)))
            .collect(),
        predicted_modes: r.predicted_modes,
        controlled_modes: r.controlled_modes,
        reverted_modes: r.reverted_modes,
        estimates: r.estimates,
        estimate_s_per_frame: r.estimate_s / frames,
    }
}

/// `(v_x, v_y m/s, likelihood)` of each layer.
fn triples(layers: &[crate::control::spectral::Layer]) -> Vec<LayerTriple> {
    layers
        .iter()
        .map(|l| (l.v_m_per_s.0, l.v_m_per_s.1, l.likelihood))
        .collect()
}
