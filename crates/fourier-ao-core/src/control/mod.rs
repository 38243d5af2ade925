//! The AO loop (paper §4), composed of parts behind interfaces and run in the order of the optical
//! path: atmosphere ([`Turbulence`]) → corrector ([`Corrector`]) → sensor ([`WaveFrontSensor`]) →
//! reconstructor ([`Reconstructor`]) → controller ([`Controller`]) → corrector, and the science
//! path ([`SciencePath`]) on the residual.
//!
//! Closed loop: pure integrator `c_{k+1} = c_k + g·u(s_{k+1−delay})` with a one-frame delay by
//! default (the slopes of the residual at frame k correct from frame k+1 on); the camera sees the
//! residual the sensor measured. Open loop: the sensor sees the turbulence and the camera the
//! turbulence minus this frame's reconstruction. OPD travels in metres; the sensor converts to
//! radians at its wavelength, the camera at its own.

pub mod controller;

pub use controller::{Controller, DelayLine};

use crate::atmosphere::{NoTurbulence, Turbulence};
use crate::correct::{Corrector, Estimate, IdealCorrector, opd_per_rad_m};
use crate::metrics::{PetalMetric, PsdEstimator, masked_variance};
use crate::param::{ParamError, require};
use crate::random::SimRng;
use crate::reconstruct::Reconstructor;
use crate::science::{CameraScratch, ScienceCamera};
use crate::wfs::{GeometricSh, LensletGeometry, Slopes, WaveFrontSensor};
use ndarray::Array2;
use std::f64::consts::PI;
use std::time::Instant;

/// Open or closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum LoopMode {
    Open,
    Closed,
}

/// Loop timing and gain (also the `[loop]` table of experiment files).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LoopParams {
    pub mode: LoopMode,
    /// Integrator gain `g` (closed loop).
    pub gain: f64,
    /// Frames between a measurement and the first frame it corrects: 1 (the paper's loop) or
    /// more; 0 is the loop without delay, the camera seeing the correction of the current
    /// frame's own measurement (the error budget's delay switch).
    pub delay_frames: usize,
    /// Frames run before the exposure starts.
    pub warmup_frames: usize,
    /// Frames of the science exposure (paper: 200).
    pub exposure_frames: usize,
    /// Atmosphere frames advanced per loop frame in open loop (decorrelates frames; 1 in closed loop).
    pub frame_stride: usize,
    /// Loop rate (paper Table 1: 1 kHz): the WFS exposure and the atmosphere's time step.
    pub frame_rate_hz: f64,
}

impl Default for LoopParams {
    /// Closed loop, gain 0.5, one-frame delay, 30 warm-up and 200 exposure frames (paper: 200),
    /// 1 kHz.
    fn default() -> Self {
        Self {
            mode: LoopMode::Closed,
            gain: 0.5,
            delay_frames: 1,
            warmup_frames: 30,
            exposure_frames: 200,
            frame_stride: 1,
            frame_rate_hz: 1000.0,
        }
    }
}

impl LoopParams {
    /// The loop's own ranges. Comparisons are written `!(x > 0)` so NaN fails them.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.mode == LoopMode::Closed {
            require(self.gain > 0.0 && self.gain < 2.0, "gain", || {
                format!("must be in (0, 2), got {}", self.gain)
            })?;
        }
        require(
            self.delay_frames >= 1 || self.mode == LoopMode::Closed,
            "delay_frames",
            || "must be ≥ 1 in open loop".into(),
        )?;
        require(self.exposure_frames >= 1, "exposure_frames", || {
            "must be ≥ 1".into()
        })?;
        require(
            self.frame_rate_hz > 0.0 && self.frame_rate_hz.is_finite(),
            "frame_rate_hz",
            || format!("must be > 0, got {}", self.frame_rate_hz),
        )
    }

    /// Atmosphere frames advanced per loop frame (`frame_stride` in open loop, 1 in closed loop).
    pub fn stride(&self) -> usize {
        if self.mode == LoopMode::Open {
            self.frame_stride.max(1)
        } else {
            1
        }
    }

    /// Atmosphere frames a run advances through.
    pub fn atmosphere_steps(&self) -> usize {
        (self.warmup_frames + self.exposure_frames) * self.stride() + 1
    }

    pub fn frame_s(&self) -> f64 {
        1.0 / self.frame_rate_hz
    }
}

/// What a frame exposes to an observer (recorder); borrowed, nothing is copied unless asked.
pub struct FrameView<'a> {
    pub step: usize,
    pub turbulence_m: &'a Array2<f64>,
    pub residual_m: &'a Array2<f64>,
    pub reconstruction_m: &'a Array2<f64>,
    pub slopes_x_rad: &'a Array2<f64>,
    pub slopes_y_rad: &'a Array2<f64>,
    /// `N × N` extended slopes (row-major).
    pub extended_x_rad: &'a [f64],
    pub extended_y_rad: &'a [f64],
    pub strehl: f64,
}

/// Receives frames; `wants(step)` decides whether `frame` is called with images.
pub trait FrameObserver {
    fn wants(&self, step: usize) -> bool;
    fn frame(&mut self, view: &FrameView<'_>);
}

/// An observer that takes nothing.
pub struct NoObserver;
impl FrameObserver for NoObserver {
    fn wants(&self, _: usize) -> bool {
        false
    }
    fn frame(&mut self, _: &FrameView<'_>) {}
}

/// Wall time spent per stage, seconds.
#[derive(Debug, Clone, Copy, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StageTimes {
    pub atmosphere_s: f64,
    pub wfs_s: f64,
    pub reconstruction_s: f64,
    pub science_s: f64,
}

/// Results of one run.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RunOutput {
    /// Instantaneous on-axis K Strehl, every frame (warm-up included).
    pub strehl: Vec<f64>,
    /// Residual rms over the pupil, nm, piston removed, every frame.
    pub residual_rms_nm: Vec<f64>,
    /// `rms_k P_k` of the residual's petal pistons, nm, every frame (pupils with spiders).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub petal_rms_nm: Vec<f64>,
    /// Each petal's residual piston `P_k` averaged over the exposure, nm (pupils with spiders).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub petal_piston_nm: Vec<f64>,
    /// Long-exposure Strehl over the exposure, OTF (on-axis) definition: the mean of the
    /// instantaneous on-axis values, since every frame carries the same energy.
    pub long_strehl: f64,
    /// Long-exposure Strehl from the accumulated PSF's peak (when the PSF is accumulated).
    pub long_strehl_peak: Option<f64>,
    /// Long-exposure Strehl by OOMAO's `imager` estimator, `Σ|OTF| / Σ|OTF_DL|` of the accumulated
    /// PSF (when the PSF is accumulated).
    #[cfg_attr(feature = "serde", serde(default))]
    pub long_strehl_otf: Option<f64>,
    /// Maréchal `exp(−σ²)` of the mean residual variance at the science wavelength.
    pub marechal: f64,
    /// Mean residual variance over the exposure, rad² at the WFS wavelength.
    pub residual_var_wfs_rad2: f64,
    /// Long-exposure PSF (diffraction-limited peak = 1), when asked.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub psf: Option<Array2<f64>>,
    /// Radially averaged residual and turbulent PSDs, `(f cycles/m, rad² m² at the WFS wavelength)`.
    pub psd_residual: Vec<(f64, f64)>,
    pub psd_turbulence: Vec<(f64, f64)>,
    pub snapshot: Option<Snapshot>,
    pub times: StageTimes,
}

/// Per-run switches for the expensive products.
#[derive(Debug, Clone, Copy, Default)]
pub struct Products {
    pub psf: bool,
    pub psd: bool,
    /// Keep the measured and extended x slopes of the first exposure frame.
    pub snapshot: bool,
}

/// Slopes of one frame: measured `nL × nL` and extended `N × N` x slopes (radians).
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Snapshot {
    pub n_lenslets: usize,
    pub grid_n: usize,
    pub measured_x_rad: Vec<f64>,
    pub extended_x_rad: Vec<f64>,
}

/// The science path shared by the lanes of a run: the camera (none when only the residual
/// variance is wanted), the PSD estimator and the mask the residual variance is taken over.
pub struct SciencePath {
    pub camera: Option<ScienceCamera>,
    pub psd: PsdEstimator,
    /// Where the residual variance (and rms) is evaluated (> 0): the pupil.
    pub mask: Array2<f64>,
    /// The petal metric, for pupils split by spiders.
    pub petals: Option<PetalMetric>,
    /// WFS wavelength (the PSDs and the residual variance are reported in radians there).
    pub wfs_wavelength_m: f64,
}

/// One corrected path through the loop: its reconstructor, controller, corrector, and what the
/// science path accumulates from its residual.
pub struct Lane {
    pub reconstructor: Box<dyn Reconstructor>,
    pub corrector: Box<dyn Corrector>,
    pub controller: Controller,
    commands: Vec<f64>,
    residual_m: Array2<f64>,
    estimate_m: Array2<f64>,
    psf_sum: Option<Array2<f64>>,
    psd_sum: Vec<f64>,
    strehl_sum: f64,
    var_sum: f64,
    /// Petal pistons of this frame and their sums over the exposure, m.
    petal_now: Vec<f64>,
    petal_sum: Vec<f64>,
    out: RunOutput,
}

impl Lane {
    /// A lane on an `n_px × n_px` pupil grid, commands at rest.
    pub fn new(
        reconstructor: Box<dyn Reconstructor>,
        corrector: Box<dyn Corrector>,
        controller: Controller,
        n_px: usize,
    ) -> Self {
        Self {
            commands: vec![0.0; corrector.n_commands()],
            reconstructor,
            corrector,
            controller,
            residual_m: Array2::zeros((n_px, n_px)),
            estimate_m: Array2::zeros((n_px, n_px)),
            psf_sum: None,
            psd_sum: Vec::new(),
            strehl_sum: 0.0,
            var_sum: 0.0,
            petal_now: Vec::new(),
            petal_sum: Vec::new(),
            out: RunOutput::default(),
        }
    }
}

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
    }
    let wfs_s = lap(&mut t);
    let mut estimate = Estimate::new(
        &mut *lane.reconstructor,
        &mut lane.estimate_m,
        f.opd_per_rad_m,
        f.slopes.as_slices(),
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
    let var = masked_variance(resid, &science.mask);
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
    };
    let k_wfs = 2.0 * PI / science.wfs_wavelength_m;
    let mut psd_turbulence: Vec<f64> = Vec::new();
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
    }
    finish(lanes, science, params, &psd_turbulence, shared)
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
                    out.long_strehl_peak = Some(camera.strehl_peak(&psf));
                    out.long_strehl_otf =
                        Some(camera.strehl_otf_abs(&psf, &mut camera.make_scratch()));
                    out.psf = Some(psf);
                }
            }
            if !lane.psd_sum.is_empty() {
                lane.psd_sum.iter_mut().for_each(|v| *v /= n);
                out.psd_residual = science.psd.radial(&lane.psd_sum);
                out.psd_turbulence = science.psd.radial(&psd_t);
            }
            out.times.atmosphere_s += shared.atmosphere_s * share;
            out.times.wfs_s += shared.wfs_s * share;
            out
        })
        .collect()
}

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
