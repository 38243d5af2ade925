//! The AO loop without a deformable mirror (paper §4): open loop (each frame the full turbulence
//! is measured and reconstructed, residual = turbulence − reconstruction) and closed loop (pure
//! integrator `c_{k+1} = c_k + g·R(s_{k+1−delay})`, one-frame delay by default: the slopes of the
//! residual at frame k correct from frame k+1 on). OPD is carried in metres; the WFS sees radians
//! at its wavelength, the science camera at its own.

use crate::atmosphere::FrozenFlow;
use crate::metrics::{PsdEstimator, masked_variance};
use crate::reconstruct::{FourierReconstructor, FourierScratch};
use crate::science::ScienceCamera;
use crate::wfs::{DiffractiveSh, ShScratch, geometric_slopes};
use ndarray::Array2;
use rand::Rng;
use rand_distr::StandardNormal;
use std::collections::VecDeque;
use std::f64::consts::PI;
use std::time::Instant;

/// Open or closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LoopMode {
    Open,
    Closed,
}

/// Loop timing and gain (also the `[loop]` table of experiment files).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopParams {
    pub mode: LoopMode,
    /// Integrator gain `g` (closed loop).
    pub gain: f64,
    /// Frames between a measurement and the first frame it corrects (≥ 1).
    pub delay_frames: usize,
    /// Frames run before the exposure starts.
    pub warmup_frames: usize,
    /// Frames of the science exposure (paper: 200).
    pub exposure_frames: usize,
    /// Atmosphere frames advanced per loop frame in open loop (decorrelates frames; 1 in closed loop).
    pub frame_stride: usize,
}

impl Default for LoopParams {
    /// Closed loop, gain 0.5, one-frame delay, 30 warm-up and 200 exposure frames (paper: 200).
    fn default() -> Self {
        Self {
            mode: LoopMode::Closed,
            gain: 0.5,
            delay_frames: 1,
            warmup_frames: 30,
            exposure_frames: 200,
            frame_stride: 1,
        }
    }
}

/// The wave-front sensor of a run.
pub enum Wfs {
    Diffractive(Box<DiffractiveSh>),
    /// Noise-free geometric SH (the d − d_px difference), optionally with white slope noise.
    Geometric {
        noise_rad: f64,
    },
}

/// Everything fixed for a run besides the reconstructor: pupil, WFS and camera.
pub struct AoSystem {
    pub pupil: Array2<f64>,
    pub n_lenslets: usize,
    pub wfs_wavelength_m: f64,
    pub wfs: Wfs,
    pub camera: ScienceCamera,
    pub psd: PsdEstimator,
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
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    pub atmosphere_s: f64,
    pub wfs_s: f64,
    pub reconstruction_s: f64,
    pub science_s: f64,
}

/// Results of one run.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct RunOutput {
    /// Instantaneous on-axis K Strehl, every frame (warm-up included).
    pub strehl: Vec<f64>,
    /// Residual rms over the pupil, nm, piston removed, every frame.
    pub residual_rms_nm: Vec<f64>,
    /// Long-exposure Strehl over the exposure, OTF (on-axis) definition: the mean of the
    /// instantaneous on-axis values, since every frame carries the same energy.
    pub long_strehl: f64,
    /// Long-exposure Strehl from the accumulated PSF's peak (when the PSF is accumulated).
    pub long_strehl_peak: Option<f64>,
    /// Maréchal `exp(−σ²)` of the mean residual variance at the science wavelength.
    pub marechal: f64,
    /// Mean residual variance over the exposure, rad² at the WFS wavelength.
    pub residual_var_wfs_rad2: f64,
    /// Long-exposure PSF (diffraction-limited peak = 1), when asked.
    #[serde(skip)]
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
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    pub n_lenslets: usize,
    pub grid_n: usize,
    pub measured_x_rad: Vec<f64>,
    pub extended_x_rad: Vec<f64>,
}

/// The integrator's delayed updates: `gain·reconstruction` reaches the correction `delay` frames
/// later (at least one); the buffers are recycled, so a frame allocates nothing.
struct DelayLine {
    queue: VecDeque<Array2<f64>>,
    spare: Vec<Array2<f64>>,
    delay: usize,
}

impl DelayLine {
    fn new(delay_frames: usize) -> Self {
        Self {
            queue: VecDeque::new(),
            spare: Vec::new(),
            delay: delay_frames.max(1),
        }
    }

    /// Queues `gain·recon` and adds the update that is due into `corr`.
    fn push(&mut self, recon: &Array2<f64>, gain: f64, corr: &mut Array2<f64>) {
        let mut buf = self
            .spare
            .pop()
            .unwrap_or_else(|| Array2::zeros(recon.dim()));
        buf.zip_mut_with(recon, |b, r| *b = r * gain);
        self.queue.push_back(buf);
        if self.queue.len() >= self.delay {
            let upd = self.queue.pop_front().expect("non-empty");
            *corr += &upd;
            self.spare.push(upd);
        }
    }
}

/// Buffers of one reconstructor within a run.
struct Lane {
    corr: Array2<f64>,
    resid: Array2<f64>,
    recon: Array2<f64>,
    fs: FourierScratch,
    pending: DelayLine,
    psf_sum: Option<Array2<f64>>,
    psd_r: Vec<f64>,
    strehl_sum: f64,
    var_sum: f64,
    out: RunOutput,
}

/// Buffers shared by all reconstructors of a run.
struct Shared {
    turb: Array2<f64>,
    phase_wfs: Array2<f64>,
    sx: Array2<f64>,
    sy: Array2<f64>,
    sh: Option<ShScratch>,
}

impl AoSystem {
    /// Slopes of an OPD (metres) into `b.sx`, `b.sy`.
    fn sense(&self, opd_m: &Array2<f64>, b: &mut Shared, rng: &mut impl Rng) {
        let k = 2.0 * PI / self.wfs_wavelength_m;
        b.phase_wfs.zip_mut_with(opd_m, |p, o| *p = o * k);
        match &self.wfs {
            Wfs::Diffractive(sh) => sh.measure(
                &b.phase_wfs,
                rng,
                b.sh.as_mut().expect("scratch"),
                &mut b.sx,
                &mut b.sy,
            ),
            Wfs::Geometric { noise_rad } => {
                let (sx, sy) = geometric_slopes(&b.phase_wfs, &self.pupil, self.n_lenslets);
                b.sx.assign(&sx);
                b.sy.assign(&sy);
                if *noise_rad > 0.0 {
                    for v in b.sx.iter_mut().chain(b.sy.iter_mut()) {
                        *v += noise_rad * rng.sample::<f64, _>(StandardNormal);
                    }
                }
            }
        }
    }

    /// Runs the loop over `atm` for each reconstructor. In open loop all reconstructors see the
    /// same frames and slopes (the measurement does not depend on them); closed loop takes exactly
    /// one. `rng` drives the WFS noise; `observers[i]` watches reconstructor `i`.
    pub fn run(
        &self,
        recons: &[&FourierReconstructor],
        atm: &mut FrozenFlow,
        params: &LoopParams,
        products: Products,
        rng: &mut impl Rng,
        observers: &mut [&mut dyn FrameObserver],
    ) -> Vec<RunOutput> {
        assert!(
            params.mode == LoopMode::Open || recons.len() == 1,
            "closed loop runs one reconstructor"
        );
        assert_eq!(recons.len(), observers.len());
        let npx = self.pupil.nrows();
        let nl = self.n_lenslets;
        let z = || Array2::<f64>::zeros((npx, npx));
        let mut sh = Shared {
            turb: z(),
            phase_wfs: z(),
            sx: Array2::zeros((nl, nl)),
            sy: Array2::zeros((nl, nl)),
            sh: match &self.wfs {
                Wfs::Diffractive(s) => Some(s.make_scratch()),
                Wfs::Geometric { .. } => None,
            },
        };
        let mut lanes: Vec<Lane> = recons
            .iter()
            .map(|r| Lane {
                corr: z(),
                resid: z(),
                recon: z(),
                fs: r.make_scratch(),
                pending: DelayLine::new(params.delay_frames),
                psf_sum: None,
                psd_r: Vec::new(),
                strehl_sum: 0.0,
                var_sum: 0.0,
                out: RunOutput::default(),
            })
            .collect();
        let total = params.warmup_frames + params.exposure_frames;
        let mut cam_s = self.camera.make_scratch();
        let k_wfs = 2.0 * PI / self.wfs_wavelength_m;
        let k_sci = 2.0 * PI / self.camera.wavelength_m;
        let to_m = 1.0 / k_wfs;
        let mut psd_t: Vec<f64> = Vec::new();
        let mut shared_times = StageTimes::default();
        let stride = if params.mode == LoopMode::Open {
            params.frame_stride.max(1)
        } else {
            1
        };
        for step in 0..total {
            let t0 = Instant::now();
            atm.opd_m(step * stride, &mut sh.turb);
            let t1 = Instant::now();
            shared_times.atmosphere_s += (t1 - t0).as_secs_f64();
            let exposing = step >= params.warmup_frames;
            if params.mode == LoopMode::Open {
                let turb = std::mem::take(&mut sh.turb);
                self.sense(&turb, &mut sh, rng);
                sh.turb = turb;
                shared_times.wfs_s += t1.elapsed().as_secs_f64();
            }
            if exposing && products.psd {
                let t = self.psd.psd_2d(&sh.turb.mapv(|v| v * k_wfs));
                if psd_t.is_empty() {
                    psd_t = t;
                } else {
                    psd_t.iter_mut().zip(&t).for_each(|(a, v)| *a += v);
                }
            }
            for ((lane, r), obs) in lanes.iter_mut().zip(recons).zip(observers.iter_mut()) {
                let t1 = Instant::now();
                if params.mode == LoopMode::Closed {
                    lane.resid.assign(&sh.turb);
                    lane.resid -= &lane.corr;
                    let resid = std::mem::take(&mut lane.resid);
                    self.sense(&resid, &mut sh, rng);
                    lane.resid = resid;
                }
                let t2 = Instant::now();
                r.reconstruct(
                    sh.sx.as_slice().expect("std"),
                    sh.sy.as_slice().expect("std"),
                    &mut lane.fs,
                );
                r.phase_pupil(&mut lane.fs, lane.recon.as_slice_mut().expect("std"));
                lane.recon.mapv_inplace(|v| v * to_m);
                match params.mode {
                    LoopMode::Open => {
                        lane.resid.assign(&sh.turb);
                        lane.resid -= &lane.recon;
                    }
                    LoopMode::Closed => {
                        // The camera sees the residual the WFS measured; the update reaches the
                        // correction `delay_frames` frames later.
                        lane.pending.push(&lane.recon, params.gain, &mut lane.corr);
                    }
                }
                let t3 = Instant::now();
                let strehl = self.camera.strehl_on_axis(&lane.resid);
                let var = masked_variance(&lane.resid, &self.pupil);
                lane.out.strehl.push(strehl);
                lane.out.residual_rms_nm.push(var.sqrt() * 1e9);
                if exposing && products.snapshot && lane.out.snapshot.is_none() {
                    lane.out.snapshot = Some(Snapshot {
                        n_lenslets: nl,
                        grid_n: r.grid().n(),
                        measured_x_rad: sh.sx.iter().copied().collect(),
                        extended_x_rad: lane.fs.sx.clone(),
                    });
                }
                if exposing {
                    lane.strehl_sum += strehl;
                    lane.var_sum += var;
                    if products.psf {
                        let side = self.camera.psf_side();
                        let acc = lane
                            .psf_sum
                            .get_or_insert_with(|| Array2::zeros((side, side)));
                        self.camera.add_psf(&lane.resid, &mut cam_s, acc);
                    }
                    if products.psd {
                        let rp = self.psd.psd_2d(&lane.resid.mapv(|v| v * k_wfs));
                        if lane.psd_r.is_empty() {
                            lane.psd_r = rp;
                        } else {
                            lane.psd_r.iter_mut().zip(&rp).for_each(|(a, v)| *a += v);
                        }
                    }
                }
                let t4 = Instant::now();
                if obs.wants(step) {
                    obs.frame(&FrameView {
                        step,
                        turbulence_m: &sh.turb,
                        residual_m: &lane.resid,
                        reconstruction_m: &lane.recon,
                        slopes_x_rad: &sh.sx,
                        slopes_y_rad: &sh.sy,
                        extended_x_rad: &lane.fs.sx,
                        extended_y_rad: &lane.fs.sy,
                        strehl,
                    });
                }
                lane.out.times.wfs_s += (t2 - t1).as_secs_f64();
                lane.out.times.reconstruction_s += (t3 - t2).as_secs_f64();
                lane.out.times.science_s += (t4 - t3).as_secs_f64();
            }
        }
        let n = params.exposure_frames.max(1) as f64;
        if !psd_t.is_empty() {
            psd_t.iter_mut().for_each(|v| *v /= n);
        }
        let share = 1.0 / lanes.len() as f64;
        lanes
            .into_iter()
            .map(|mut lane| {
                let mut out = std::mem::take(&mut lane.out);
                out.long_strehl = lane.strehl_sum / n;
                out.residual_var_wfs_rad2 = lane.var_sum / n * k_wfs * k_wfs;
                out.marechal = (-(lane.var_sum / n) * k_sci * k_sci).exp();
                if let Some(mut psf) = lane.psf_sum.take() {
                    psf.mapv_inplace(|v| v / n);
                    out.long_strehl_peak = Some(self.camera.strehl_peak(&psf));
                    out.psf = Some(psf);
                }
                if !lane.psd_r.is_empty() {
                    lane.psd_r.iter_mut().for_each(|v| *v /= n);
                    out.psd_residual = self.psd.radial(&lane.psd_r);
                    out.psd_turbulence = self.psd.radial(&psd_t);
                }
                // Shared stages are split evenly between the reconstructors that used them.
                out.times.atmosphere_s += shared_times.atmosphere_s * share;
                out.times.wfs_s += shared_times.wfs_s * share;
                out
            })
            .collect()
    }

    /// Closed-loop noise propagation measured through the loop: zero turbulence, the geometric SH
    /// of the correction plus unit-variance white slope noise, the same reconstructor, gain and
    /// delay. Returns the steady-state variance of the correction over the valid-lenslet pixels
    /// (piston removed, rad² at the WFS wavelength) per unit slope-noise variance. For a pure
    /// integrator with an ideal projector this is `η·g/(2 − g)`; unstable modes make it grow.
    pub fn loop_noise_propagation(
        &self,
        recon: &FourierReconstructor,
        params: &LoopParams,
        frames: usize,
        warmup: usize,
        rng: &mut impl Rng,
    ) -> f64 {
        let npx = self.pupil.nrows();
        let nl = self.n_lenslets;
        let p = npx / nl;
        let valid_px = Array2::from_shape_fn((npx, npx), |(i, j)| {
            if recon.valid()[[i / p, j / p]] {
                1.0
            } else {
                0.0
            }
        });
        let mut fs = recon.make_scratch();
        let mut corr = Array2::<f64>::zeros((npx, npx));
        let mut phase = Array2::<f64>::zeros((npx, npx));
        let mut pending = DelayLine::new(params.delay_frames);
        let mut acc = 0.0;
        for step in 0..warmup + frames {
            let resid = corr.mapv(|v| -v);
            let (mut sx, mut sy) = geometric_slopes(&resid, &self.pupil, nl);
            for v in sx.iter_mut().chain(sy.iter_mut()) {
                *v += rng.sample::<f64, _>(StandardNormal);
            }
            recon.reconstruct(
                sx.as_slice().expect("std"),
                sy.as_slice().expect("std"),
                &mut fs,
            );
            recon.phase_pupil(&mut fs, phase.as_slice_mut().expect("std"));
            pending.push(&phase, params.gain, &mut corr);
            if step >= warmup {
                acc += masked_variance(&corr, &valid_px);
            }
        }
        acc / frames as f64
    }
}
