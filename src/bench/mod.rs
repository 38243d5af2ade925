//! Timing of the reconstructors (medians over repeated frames after warm-up, one thread): the
//! Fourier reconstructor with each extension and the dense MVM, for circular pupils of several
//! sizes. Harness code (it reads the clock); the numerics it times do not.

use crate::experiment::build::{
    build_atmosphere, build_lane, build_science, build_sensor, pupil_and_lenslets,
};
use crate::experiment::plan::{ConfigError, Point};
use crate::experiment::resolve::resolve;
use crate::experiment::spec::{PointConfig, TelescopeSpec, WfsSpec};
use crate::fft::{Fft2, Real, real};
use crate::reconstruct::mvm::{MvmReconstructor, PhasePoints};
use crate::reconstruct::{
    Extension, FilterKind, FourierConfig, FourierReconstructor, GerchbergIterate, ReconGrid,
};
use crate::results::{BenchRow, E2eRow};
use crate::wfs::PyramidPrecision;
use faer::Mat;
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::time::Instant;

/// `experiments/fig-ops.toml`: the sizes and iterations to time, on the telescope and sensor of
/// its `[telescope]` and `[wfs]` tables (Table 1 defaults).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpsSpec {
    pub name: String,
    pub description: String,
    pub n_lenslets: Vec<usize>,
    pub iterations: Vec<usize>,
    pub frames: usize,
    /// Largest system for which the real least-squares MVM is built (above: a matrix of the true
    /// shape).
    pub mvm_exact_max_lenslets: usize,
    #[serde(default)]
    pub telescope: TelescopeSpec,
    #[serde(default)]
    pub wfs: WfsSpec,
    #[serde(default)]
    pub quick: Option<OpsQuick>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpsQuick {
    pub n_lenslets: Option<Vec<usize>>,
    pub frames: Option<usize>,
}

impl OpsSpec {
    /// Parses and checks a benchmark file (`quick` applies its `[quick]` reductions).
    pub fn from_toml(text: &str, file: &str, quick: bool) -> Result<Self, ConfigError> {
        let mut s: OpsSpec = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().replace('\n', " | "),
        })?;
        if quick && let Some(q) = &s.quick {
            if let Some(n) = &q.n_lenslets {
                s.n_lenslets = n.clone();
            }
            if let Some(f) = q.frames {
                s.frames = f;
            }
        }
        if s.frames == 0 {
            return Err(ConfigError::Other(format!("{file}: frames must be ≥ 1")));
        }
        for &nl in &s.n_lenslets {
            s.point(nl, 3).map_err(|e| match e {
                ConfigError::Other(m) => ConfigError::Other(format!("{file}: {m}")),
                other => other,
            })?;
        }
        Ok(s)
    }

    /// The resolved point of one size and window, built like an experiment's.
    pub fn point(&self, n_lenslets: usize, window: usize) -> Result<Point, ConfigError> {
        let mut config = PointConfig {
            telescope: self.telescope.clone(),
            wfs: self.wfs.clone(),
            ..PointConfig::default()
        };
        config.wfs.n_lenslets = n_lenslets;
        config.reconstructor.window = window;
        let resolved = resolve(&config).map_err(|e| {
            ConfigError::Other(format!(
                "n_lenslets = {n_lenslets}: field `{}`: {}",
                e.field, e.message
            ))
        })?;
        Ok(Point {
            index: 0,
            case: format!("{n_lenslets}x{n_lenslets}"),
            overrides: Vec::new(),
            config,
            resolved,
        })
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Median µs of `f` over `frames` calls after `frames/5 + 1` warm-up calls.
pub fn time_us(frames: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..frames / 5 + 1 {
        f();
    }
    median(
        (0..frames)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e6
            })
            .collect(),
    )
}

/// One row to time: its description, the frame to run, the frames per timing and the factor from
/// the timed work to the row's (a row block of a large MVM).
pub struct Timer {
    pub row: BenchRow,
    pub frame: Box<dyn FnMut()>,
    /// The frame's transforms alone (Fourier rows), for `transform_us`.
    pub transforms: Option<Box<dyn FnMut()>>,
    pub frames: usize,
    pub scale: f64,
}

/// The valid-lenslet mask of a benchmark point.
fn valid_of(point: &Point) -> anyhow::Result<Array2<bool>> {
    Ok(pupil_and_lenslets(point)?.1.valid)
}

/// The Fourier reconstructor's frame (slopes → phase spectrum → phase at the valid points) in
/// precision `T` (`f64` or `f32`) as a [`Timer`].
pub fn prepare_fourier<T: Real>(
    point: &Point,
    ext: Extension,
    periodic: bool,
    frames: usize,
) -> anyhow::Result<Timer> {
    let nl = point.config.wfs.n_lenslets;
    let window = point.resolved.grid.window;
    let valid = valid_of(point)?;
    let model = point.config.wfs.kind.forward_model(&point.config.wfs);
    let r = FourierReconstructor::<T>::new(
        &point.resolved.grid,
        &valid,
        model.as_ref(),
        &FourierConfig {
            extension: ext,
            periodic,
            pupil_samples_per_lenslet: point.config.wfs.pixels_per_lenslet,
            ..FourierConfig::default()
        },
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut draw = || -> Vec<T> {
        (0..nl * nl)
            .map(|_| real(rng.random_range(-1.0..1.0)))
            .collect()
    };
    let (sx, sy) = (draw(), draw());
    let mut s = r.make_scratch();
    let mut out = vec![T::zero(); r.n_valid()];
    let n = point.resolved.grid.n();
    let (n_modes, n_slopes) = (n * n, 2 * r.n_valid());
    let r = std::sync::Arc::new(r);
    let (r2, mut zeros) = (r.clone(), r.make_scratch());
    let frame = Box::new(move || {
        r.reconstruct_valid_points(&sx, &sy, &mut s, &mut out);
    });
    // On a scratch of zeros, which the transforms keep at zero (no overflow, no denormals).
    let transforms = Box::new(move || r2.frame_transforms(&mut zeros));
    // With 0 or 1 iterations both iterates are the same computation.
    let iterate = match ext {
        Extension::Gerchberg { iterations, .. } if iterations < 2 => "",
        Extension::Gerchberg {
            iterate: GerchbergIterate::Complex,
            ..
        } => "complex",
        Extension::Gerchberg {
            iterate: GerchbergIterate::Real,
            ..
        } => "real",
        _ => "",
    };
    Ok(Timer {
        row: BenchRow {
            n_lenslets: nl,
            reconstructor: format!("fourier-{}", ext.name()),
            iterations: ext.iterations(),
            precision: std::any::type_name::<T>().into(),
            us_per_frame: f64::NAN,
            transform_us: f64::NAN,
            iterate: iterate.into(),
            window,
            n_modes,
            n_slopes,
            exact_matrix: true,
        },
        frame,
        transforms: Some(transforms),
        frames,
        scale: 1.0,
    })
}

/// Times every timer in `passes` passes over the whole list (so a slow spell of a shared machine
/// hits one pass, not one row's every sample) and keeps each row's fastest pass median.
pub fn run_timers(mut timers: Vec<Timer>, passes: usize) -> Vec<BenchRow> {
    for t in timers.iter_mut() {
        t.row.us_per_frame = f64::INFINITY;
        t.row.transform_us = if t.transforms.is_some() {
            f64::INFINITY
        } else {
            f64::NAN
        };
    }
    for _ in 0..passes.max(1) {
        for t in timers.iter_mut() {
            let us = time_us(t.frames, &mut t.frame) * t.scale;
            t.row.us_per_frame = t.row.us_per_frame.min(us);
            if let Some(f) = t.transforms.as_mut() {
                let us = time_us(t.frames, f) * t.scale;
                t.row.transform_us = t.row.transform_us.min(us);
            }
        }
    }
    timers.into_iter().map(|t| t.row).collect()
}

/// Name of the machine-speed rows in `bench.csv`.
pub const ANCHOR: &str = "fft-anchor";

/// Lenslets and window of the machine-speed rows: the grid of the 40×40 frame.
const ANCHOR_LENSLETS: usize = 40;
const ANCHOR_WINDOW: usize = 4;

/// Grid size of the machine-speed rows, `N = nL + 2n` = 48.
pub const ANCHOR_N: usize = ANCHOR_LENSLETS + 2 * ANCHOR_WINDOW;

/// The machine-speed row (`fft-anchor`): six in-place 2-D forward transforms of a 48 × 48 complex
/// array of zeros ([`Fft2::forward`]: row FFTs, two transposes each), no reconstructor work.
/// Timed in every pass like the other rows, it tells how fast this shared machine ran while the
/// table was taken, so tables of different runs can be compared through it.
pub fn prepare_anchor<T: Real>(frames: usize) -> Timer {
    let n = ANCHOR_N;
    let fft = Fft2::<T>::new(n, &mut rustfft::FftPlanner::new());
    let mut s = fft.make_scratch();
    let z = num_complex::Complex::new(T::zero(), T::zero());
    let mut data = vec![z; n * n];
    Timer {
        row: BenchRow {
            n_lenslets: ANCHOR_LENSLETS,
            reconstructor: ANCHOR.into(),
            iterations: 0,
            precision: std::any::type_name::<T>().into(),
            us_per_frame: f64::NAN,
            transform_us: f64::NAN,
            iterate: String::new(),
            window: ANCHOR_WINDOW,
            n_modes: n * n,
            n_slopes: 0,
            exact_matrix: true,
        },
        frame: Box::new(move || {
            for _ in 0..6 {
                fft.forward(&mut data, &mut s);
            }
        }),
        transforms: None,
        frames,
        scale: 1.0,
    }
}

/// The window `n ∈ [3, 10]` (`N = nL + 2n` even) whose `N`-point FFTs are fastest on this machine
/// in precision `T`: rustfft's speed is far from monotonic in `N` (the paper's `N = 46 = 2·23`
/// takes 5× longer than `N = 48` here; in f32, `N = 90` takes twice `N = 96`), and a real-time
/// system picks its grid the same way. Timed on `N` row transforms, the median of 15 runs.
pub fn fastest_window<T: Real>(nl: usize) -> usize {
    let mut planner = rustfft::FftPlanner::<T>::new();
    let mut best = (f64::INFINITY, 3);
    for w in (3..=10).filter(|w| (nl + 2 * w).is_multiple_of(2)) {
        let n = nl + 2 * w;
        let fft = planner.plan_fft_forward(n);
        let z = num_complex::Complex::new(real::<T>(0.5), real::<T>(0.25));
        let mut buf = vec![z; n * n];
        let mut scratch = vec![z; fft.get_inplace_scratch_len()];
        let us = time_us(15, || {
            buf.fill(z);
            fft.process_with_scratch(&mut buf, &mut scratch);
        });
        if us < best.0 {
            best = (us, w);
        }
    }
    best.1
}

/// All rows of a benchmark spec: its sizes and Gerchberg iterations (both iterates from 2
/// iterations on), in f64 and f32, each precision on its [`fastest_window`]; periodic condition
/// for Hudgin/edge. Everything is built first, then timed in [`BENCH_PASSES`] passes over the
/// whole table.
pub fn bench_all(spec: &OpsSpec) -> anyhow::Result<Vec<BenchRow>> {
    let frames = spec.frames;
    let mut timers = vec![prepare_anchor::<f64>(frames), prepare_anchor::<f32>(frames)];
    for &nl in &spec.n_lenslets {
        let (w64, w32) = (fastest_window::<f64>(nl), fastest_window::<f32>(nl));
        let (p64, p32) = (spec.point(nl, w64)?, spec.point(nl, w32)?);
        let f = if nl > 100 {
            (frames / 4).max(5)
        } else {
            frames
        };
        let gerchberg = |iterations, iterate| Extension::Gerchberg {
            iterations,
            iterate,
        };
        let mut cases = vec![
            (Extension::None, true),
            (Extension::Hudgin, true),
            (Extension::Edge, true),
        ];
        for &it in &spec.iterations {
            cases.push((gerchberg(it, GerchbergIterate::Complex), false));
            if it > 1 {
                cases.push((gerchberg(it, GerchbergIterate::Real), false));
            }
        }
        for (ext, periodic) in cases {
            timers.push(prepare_fourier::<f64>(&p64, ext, periodic, f)?);
            timers.push(prepare_fourier::<f32>(&p32, ext, periodic, f)?);
        }
        let mvm_frames = if nl > 100 {
            (frames / 10).max(5)
        } else {
            frames
        };
        timers.extend(prepare_mvm(&p64, spec.mvm_exact_max_lenslets, mvm_frames)?);
    }
    timers.extend(pyramid_timers()?);
    let (control, estimates) = control_timers(frames)?;
    timers.extend(control);
    let mut rows = run_timers(timers, BENCH_PASSES);
    rows.extend(estimates);
    Ok(rows)
}

/// The pyramid frames of `bench`: 20×20 (4 pixels per subaperture) and 40×40 (6 pixels), the
/// paper's loop's sizes, at modulation 0, 3 and 5 λ/D.
pub fn pyramid_timers() -> anyhow::Result<Vec<Timer>> {
    let mut timers = Vec::new();
    for (n_sub, p, frames) in [(20, 4, 20), (40, 6, 5)] {
        for r in [0.0, 3.0, 5.0] {
            for precision in [PyramidPrecision::F64, PyramidPrecision::F32] {
                timers.push(prepare_pyramid(n_sub, p, r, precision, frames)?);
            }
        }
    }
    Ok(timers)
}

/// Passes over the whole table; each row reports its fastest pass median: on a shared machine
/// interference only ever adds time, and this VM's slow spells last seconds to minutes, so the
/// passes are many and spread over the whole run (3 passes let two runs of the same code an hour
/// apart differ by up to 50 % on a row).
pub const BENCH_PASSES: usize = 7;

mod control;
mod dm;
mod e2e;
mod mvm;
mod pyramid;

pub use control::control_timers;
pub use dm::{DmBenchRow, dm_rows};
pub use e2e::{E2E_RUNS, bench_e2e, bench_e2e_estimating};
pub use mvm::prepare_mvm;
pub use pyramid::prepare_pyramid;
