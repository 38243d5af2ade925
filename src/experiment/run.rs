//! Runs a [`Plan`]: jobs (sweep point × seed) in a fixed order, fanned out with rayon, each
//! cached on disk under a hash of its resolved configuration (keys and paths: `cache`) so an
//! interrupted run resumes.
//!
//! Random streams: every job's atmosphere and WFS-noise streams are ChaCha8 generators seeded
//! from `(experiment stream key, purpose, seed)` only — the same for every sweep point of the
//! experiment (common random numbers), so differences between points are paired and nothing
//! depends on threads or timing. Open-loop jobs that differ only in their reconstructor share
//! one simulation (the measurement does not depend on the reconstructor).

use super::build::{
    build_atmosphere, build_fourier, build_lane, build_science, build_sensor, pupil_and_lenslets,
};
use super::cache::{calibration_dir, eta_path, job_dir, job_path, psd_2d_path, psf_path};
use super::groups::{Assignment, groups};
use super::plan::Plan;
use super::spec::PointConfig;
use crate::control::{
    FrameObserver, LoopMode, NoObserver, Products, RunOutput, loop_noise_propagation,
};
use crate::io::{npy, write_atomic};
use crate::metrics::budget::{Budget, Integrator, closed_loop_budget, open_loop_budget};
use crate::random::stream_rng;
use crate::reconstruct::noise::noise_propagation_exact;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::Array2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Everything a finished job produced (what the tables and figures read).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobRecord {
    pub experiment: String,
    pub point: usize,
    pub case: String,
    pub label: String,
    pub overrides: Vec<(String, String)>,
    pub seed: u64,
    pub config: PointConfig,
    pub output: RunOutput,
    /// Exact noise-propagation coefficient of the reconstructor (open-loop definition).
    pub eta: Option<f64>,
    /// Closed-loop noise propagation measured through the loop.
    pub eta_loop: Option<f64>,
    /// Slope-noise variance of the WFS (analytic), rad².
    pub slope_noise_var_rad2: f64,
    pub wall_s: f64,
    #[serde(skip)]
    pub psf: Option<Array2<f64>>,
    /// The residual's 2-D PSD (FFT order), when `outputs.psd_2d`.
    #[serde(skip)]
    pub psd_2d: Option<Array2<f64>>,
    /// The analytic error budget of the point (fitting + aliasing in open loop; plus servo lag and
    /// noise through the integrator with the point's η in closed loop), derived after the run.
    #[serde(skip)]
    pub budget: Option<Budget>,
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    pub rerun: bool,
    pub progress: bool,
    pub threads: Option<usize>,
    /// Only the groups of this shard's [`Assignment`] (`--shard`); `None`: every job.
    pub shard: Option<Arc<Assignment>>,
    /// Compute again a cached job whose recording is wanted and missing (`--record-cached`).
    pub record_cached: bool,
}

impl RunOptions {
    /// Every job, computed where not cached, on `threads` threads (`None`: all cores).
    pub fn new(out_dir: impl Into<PathBuf>, rerun: bool, threads: Option<usize>) -> Self {
        Self {
            out_dir: out_dir.into(),
            rerun,
            progress: false,
            threads,
            shard: None,
            record_cached: false,
        }
    }

    /// Whether a job of `plan` should have a recording, and it is not there.
    fn lacks_recording(&self, plan: &Plan, point: usize, seed: u64) -> bool {
        cfg!(feature = "viz")
            && self.rerun
            && plan.points[point].config.outputs.rerun
            && !recording_path(&self.out_dir, plan, point, seed).exists()
    }
}

/// The jobs of `plan` (of this shard) whose recording is wanted and missing under the output
/// folder: cached jobs computed with `--no-rerun` or under another experiment on their stream.
pub fn missing_recordings(plan: &Plan, opts: &RunOptions) -> usize {
    plan.seeds
        .iter()
        .flat_map(|&s| (0..plan.points.len()).map(move |p| (p, s)))
        .filter(|&(p, s)| opts.lacks_recording(plan, p, s))
        .count()
}

/// The name the viewer lists for a job's recording, under its experiment (the application id,
/// which the viewer shows as the group): `s<seed> · <point label>`, the seed first because the
/// viewer's list is narrow and cuts the end. A label over 32 characters is cut and prefixed by
/// its point index, so names stay short and unique (the full label is in the tables).
pub fn recording_name(point: usize, label: &str, seed: u64) -> String {
    let short: String = if label.chars().count() > 32 {
        format!("#{point} {}…", label.chars().take(28).collect::<String>())
    } else {
        label.to_owned()
    };
    format!("s{seed} · {short}")
}

/// Recording path of a job.
pub fn recording_path(out: &Path, plan: &Plan, point: usize, seed: u64) -> PathBuf {
    let p = &plan.points[point];
    out.join("recordings").join(&plan.name).join(format!(
        "{:03}-{}-seed{seed:02}.rrd",
        p.index,
        p.slug()
    ))
}

fn load_cached(path: &Path, want_psf: bool, want_psd_2d: bool) -> Option<JobRecord> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut rec: JobRecord = serde_json::from_str(&text).ok()?;
    let array = |p: PathBuf| Some(npy::parse(&std::fs::read(p).ok()?).ok()?.data);
    if want_psf {
        rec.psf = Some(array(psf_path(path))?);
    }
    if want_psd_2d {
        rec.psd_2d = Some(array(psd_2d_path(path))?);
    }
    Some(rec)
}

/// A cached record under this plan's names. The cache is keyed by the physics alone, so a record
/// may have been computed for another point, case or experiment sharing the stream (or for this
/// experiment before its file changed): its results hold, its names are this plan's.
fn identify(rec: &mut JobRecord, plan: &Plan, point: usize) {
    let pt = &plan.points[point];
    rec.experiment = plan.name.clone();
    rec.point = point;
    rec.case = pt.case.clone();
    rec.label = pt.label();
    rec.overrides = pt.overrides.clone();
    rec.config = pt.config.clone();
}

fn store(path: &Path, rec: &JobRecord) -> anyhow::Result<()> {
    if let Some(psf) = &rec.psf {
        write_atomic(&psf_path(path), &npy::to_bytes(psf))?;
    }
    if let Some(psd) = &rec.psd_2d {
        write_atomic(&psd_2d_path(path), &npy::to_bytes(psd))?;
    }
    write_atomic(path, serde_json::to_string(rec)?.as_bytes())?;
    Ok(())
}

/// Exact η of the points in `wanted` (cached), `None` where not asked for or not wanted.
fn point_etas(plan: &Plan, out: &Path, wanted: &[bool]) -> anyhow::Result<Vec<Option<f64>>> {
    plan.points
        .par_iter()
        .map(|p| {
            if !p.config.outputs.eta || !wanted[p.index] {
                return Ok(None);
            }
            let path = eta_path(out, p)?;
            if let Some(v) = std::fs::read_to_string(&path)
                .ok()
                .and_then(|t| t.trim().parse::<f64>().ok())
            {
                return Ok(Some(v));
            }
            let (pupil, lenslets) = pupil_and_lenslets(p)?;
            let sensor = build_sensor(p, &pupil, &lenslets)?;
            let eta = noise_propagation_exact(&build_fourier(p, sensor.as_ref())?);
            write_atomic(&path, format!("{eta:e}").as_bytes())?;
            Ok(Some(eta))
        })
        .collect()
}

/// Runs every job of `plan` (or loads it from the cache); records in (point, seed) order.
pub fn run_plan(plan: &Plan, opts: &RunOptions) -> anyhow::Result<Vec<JobRecord>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()?;
    pool.install(|| run_in_pool(plan, opts))
}

fn run_in_pool(plan: &Plan, opts: &RunOptions) -> anyhow::Result<Vec<JobRecord>> {
    let cache = job_dir(&opts.out_dir, plan);
    let recordings = opts.out_dir.join("recordings").join(&plan.name);
    for dir in [&cache, &opts.out_dir.join("cache").join("eta"), &recordings] {
        anyhow::ensure!(
            super::limits::contained(&opts.out_dir, dir),
            "{} is not under the output folder {}",
            dir.display(),
            opts.out_dir.display()
        );
        crate::io::remove_stale_temporaries(dir);
    }
    let groups: Vec<Vec<(usize, u64)>> = groups(plan)
        .into_iter()
        .enumerate()
        .filter(|(g, _)| opts.shard.as_ref().is_none_or(|a| a.has(&plan.name, *g)))
        .map(|(_, jobs)| jobs)
        .collect();
    let mut wanted = vec![false; plan.points.len()];
    for &(p, _) in groups.iter().flatten() {
        wanted[p] = true;
    }
    let etas = point_etas(plan, &opts.out_dir, &wanted)?;
    let n_jobs: usize = groups.iter().map(|g| g.len()).sum();
    let pb = if opts.progress {
        ProgressBar::new(n_jobs as u64)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>18} [{bar:30}] {pos}/{len} jobs, {elapsed} elapsed, ETA {eta}",
        )
        .expect("template")
        .progress_chars("=> "),
    );
    pb.set_prefix(plan.name.clone());
    let results: Vec<anyhow::Result<Vec<JobRecord>>> = groups
        .par_iter()
        .map(|g| {
            let r = run_group(plan, g, &etas, opts);
            pb.inc(g.len() as u64);
            r
        })
        .collect();
    pb.finish_and_clear();
    let mut records = Vec::with_capacity(n_jobs);
    for r in results {
        records.extend(r?);
    }
    records.sort_by_key(|r| (r.point, r.seed));
    attach_budgets(plan, &mut records);
    Ok(records)
}

/// The analytic budget of each point, from its configuration, η and the sensor's slope noise.
fn attach_budgets(plan: &Plan, records: &mut [JobRecord]) {
    let mut cache: Vec<Option<Option<Budget>>> = vec![None; plan.points.len()];
    for rec in records.iter_mut() {
        let b = *cache[rec.point].get_or_insert_with(|| {
            let p = &plan.points[rec.point];
            let (c, r) = (&p.config, &p.resolved);
            let wfs = r.wfs_wavelength_m();
            match c.loop_.mode {
                LoopMode::Open => Some(open_loop_budget(&c.atmosphere, r.pitch_m, wfs)),
                LoopMode::Closed => rec.eta.map(|eta| {
                    closed_loop_budget(
                        &c.atmosphere,
                        r.pitch_m,
                        wfs,
                        Integrator {
                            frame_s: c.loop_.frame_s(),
                            gain: c.loop_.gain,
                            delay_frames: c.loop_.delay_frames,
                        },
                        eta,
                        rec.slope_noise_var_rad2,
                    )
                }),
            }
        });
        rec.budget = b;
    }
}

fn run_group(
    plan: &Plan,
    group: &[(usize, u64)],
    etas: &[Option<f64>],
    opts: &RunOptions,
) -> anyhow::Result<Vec<JobRecord>> {
    let dir = job_dir(&opts.out_dir, plan);
    let mut done = Vec::new();
    let mut todo = Vec::new();
    for &(point, seed) in group {
        let c = &plan.points[point].config;
        let path = job_path(&dir, plan, c, seed);
        // A cached job is reused as it is; its recording was written when it was computed
        // (possibly under another experiment sharing the stream), unless `--record-cached` asks
        // for a missing one (the job is computed again: the same numbers, and its recording).
        let cached = if opts.record_cached && opts.lacks_recording(plan, point, seed) {
            None
        } else {
            load_cached(&path, c.outputs.psf, c.outputs.psd_2d)
        };
        match cached {
            Some(mut rec) => {
                identify(&mut rec, plan, point);
                done.push(rec);
            }
            None => todo.push((point, seed, path)),
        }
    }
    if todo.is_empty() {
        return Ok(done);
    }
    let t0 = Instant::now();
    let seed = todo[0].1;
    let p0 = &plan.points[todo[0].0];
    let c0 = &p0.config;
    let (pupil, lenslets) = pupil_and_lenslets(p0)?;
    let mut sensor = build_sensor(p0, &pupil, &lenslets)?;
    let noise_var = sensor.slope_noise_var_rad2();
    let science = build_science(p0, &pupil);
    let mut lanes = Vec::with_capacity(todo.len());
    let mut loop_eta_recons = Vec::with_capacity(todo.len());
    let calibration = calibration_dir(&opts.out_dir);
    for (p, _, _) in &todo {
        let pt = &plan.points[*p];
        let lane = build_lane(pt, sensor.as_ref(), Some(&calibration))?;
        let wants = pt.config.outputs.loop_eta && pt.config.loop_.mode == LoopMode::Closed;
        loop_eta_recons.push(wants.then(|| lane.reconstructor.fresh()));
        lanes.push(lane);
    }
    let mut atm = build_atmosphere(
        p0,
        c0.loop_.atmosphere_steps(),
        &mut stream_rng(&plan.stream, "atmosphere", seed),
    );
    let mut rng = stream_rng(&plan.stream, "wfs-noise", seed);
    let mut recorders = Vec::new();
    for (p, s, _) in &todo {
        recorders.push(open_recorder(plan, *p, *s, opts)?);
    }
    let mut none: Vec<NoObserver> = todo.iter().map(|_| NoObserver).collect();
    let mut observers: Vec<&mut dyn FrameObserver> = Vec::new();
    for (r, n) in recorders.iter_mut().zip(none.iter_mut()) {
        match r {
            Some(r) => observers.push(r.observer()),
            None => observers.push(n),
        }
    }
    let products = Products {
        psf: c0.outputs.psf,
        psd: c0.outputs.psd,
        snapshot: c0.outputs.snapshot,
    };
    let outputs = crate::control::run(
        atm.as_mut(),
        sensor.as_mut(),
        &science,
        lanes,
        &c0.loop_,
        products,
        &mut rng,
        &mut observers,
    );
    drop(observers);
    let share = t0.elapsed().as_secs_f64() / todo.len() as f64;
    for ((((point, seed, path), mut output), recon), recorder) in todo
        .into_iter()
        .zip(outputs)
        .zip(loop_eta_recons)
        .zip(recorders)
    {
        let pt = &plan.points[point];
        let eta_loop = recon.map(|recon| {
            let mut r = stream_rng(&plan.stream, "loop-noise", seed);
            loop_noise_propagation(
                recon.as_ref(),
                &pupil,
                &lenslets,
                pt.resolved.wfs_wavelength_m(),
                &pt.config.loop_,
                70,
                30,
                &mut r,
            )
        });
        let psf = output.psf.take();
        let psd_2d = output
            .psd_residual_2d
            .take()
            .filter(|_| pt.config.outputs.psd_2d);
        if let Some(rec) = recorder {
            rec.finish(&output, psf.as_ref())?;
        }
        let rec = JobRecord {
            experiment: plan.name.clone(),
            point,
            case: pt.case.clone(),
            label: pt.label(),
            overrides: pt.overrides.clone(),
            seed,
            config: pt.config.clone(),
            output,
            eta: etas[point],
            eta_loop,
            slope_noise_var_rad2: noise_var,
            wall_s: share,
            psf,
            psd_2d,
            budget: None,
        };
        store(&path, &rec).with_context(|| format!("writing cache {}", path.display()))?;
        done.push(rec);
    }
    Ok(done)
}

#[cfg(feature = "viz")]
mod rec {
    use super::*;
    use crate::record::JobRecorder;

    pub struct Recorder(pub JobRecorder);
    impl Recorder {
        pub fn observer(&mut self) -> &mut dyn FrameObserver {
            &mut self.0
        }
        pub fn finish(self, out: &RunOutput, psf: Option<&Array2<f64>>) -> anyhow::Result<()> {
            self.0.finish(out, psf).map(|_| ())
        }
    }

    pub fn open(
        plan: &Plan,
        point: usize,
        seed: u64,
        opts: &RunOptions,
    ) -> anyhow::Result<Option<Recorder>> {
        let c = &plan.points[point].config;
        if !(opts.rerun && c.outputs.rerun) {
            return Ok(None);
        }
        let path = recording_path(&opts.out_dir, plan, point, seed);
        anyhow::ensure!(
            crate::experiment::limits::contained(&opts.out_dir, &path),
            "recording {} is not under the output folder",
            path.display()
        );
        let id = format!("{}-{:03}-seed{seed:02}", plan.name, point);
        let pt = &plan.points[point];
        let name = recording_name(point, &plan.short_label(point), seed);
        let meta = crate::record::JobMeta {
            app_id: &plan.name,
            recording_id: &id,
            name: &name,
            loop_params: &c.loop_,
            log_every: c.outputs.log_every,
            grid_n: pt.resolved.grid.n(),
            contents: crate::record::JobContents {
                psf: c.outputs.psf,
                psd: c.outputs.psd,
                petals: c.telescope.pupil.n_petals() > 0,
            },
        };
        Ok(Some(Recorder(JobRecorder::create(&path, &meta)?)))
    }
}

#[cfg(not(feature = "viz"))]
mod rec {
    use super::*;
    pub struct Recorder;
    impl Recorder {
        pub fn observer(&mut self) -> &mut dyn FrameObserver {
            unreachable!()
        }
        pub fn finish(self, _: &RunOutput, _: Option<&Array2<f64>>) -> anyhow::Result<()> {
            Ok(())
        }
    }
    pub fn open(_: &Plan, _: usize, _: u64, _: &RunOptions) -> anyhow::Result<Option<Recorder>> {
        Ok(None)
    }
}

use rec::open as open_recorder;
