//! Timing of the reconstructors (medians over repeated frames after warm-up, one thread): the
//! Fourier reconstructor with each extension and the dense MVM, for circular pupils of several
//! sizes. Harness code (it reads the clock); the numerics it times do not.

use crate::fft::{Real, real};
use crate::optics::circular_pupil;
use crate::reconstruct::extension::GerchbergIterate;
use crate::reconstruct::grid::valid_from_pupil;
use crate::reconstruct::mvm::{MvmReconstructor, PhasePoints};
use crate::reconstruct::{Extension, FilterKind, FourierConfig, FourierReconstructor, ReconGrid};
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// One row of `bench.csv`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BenchRow {
    pub n_lenslets: usize,
    pub reconstructor: String,
    pub iterations: usize,
    pub precision: String,
    pub us_per_frame: f64,
    /// Gerchberg iterate (`complex`: the reference code, `real`: packed); empty for the others.
    pub iterate: String,
    /// Extension window `n` of the Fourier grid `N = nL + 2n` (0 for the MVM).
    pub window: usize,
    /// Grid points N² (Fourier) or phase unknowns (MVM).
    pub n_modes: usize,
    pub n_slopes: usize,
    /// `true` where the MVM matrix is the real least-squares one, `false` where it only has its shape.
    pub exact_matrix: bool,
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
    pub frames: usize,
    pub scale: f64,
}

/// The Fourier reconstructor's frame (slopes → phase spectrum → phase at the valid points) in
/// precision `T` (`f64` or `f32`) as a [`Timer`].
pub fn prepare_fourier<T: Real>(
    nl: usize,
    window: usize,
    ext: Extension,
    periodic: bool,
    iterate: GerchbergIterate,
    frames: usize,
) -> Timer {
    let p = 6;
    let pupil = circular_pupil(nl * p, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5);
    let grid = ReconGrid::new(nl, window, 8.0 / nl as f64, p).expect("valid grid");
    let r = FourierReconstructor::<T>::new(
        &grid,
        &valid,
        &FourierConfig {
            extension: ext,
            periodic,
            gerchberg_iterate: iterate,
            ..FourierConfig::default()
        },
    )
    .expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut draw = || -> Vec<T> {
        (0..nl * nl)
            .map(|_| real(rng.random_range(-1.0..1.0)))
            .collect()
    };
    let (sx, sy) = (draw(), draw());
    let mut s = r.make_scratch();
    let mut out = vec![T::zero(); r.n_valid()];
    let (n_modes, n_slopes) = (grid.n() * grid.n(), 2 * r.n_valid());
    let frame = Box::new(move || {
        r.reconstruct(&sx, &sy, &mut s);
        r.phase_valid_points(&mut s, &mut out);
    });
    let (name, it) = match ext {
        Extension::None => ("fourier-none", 0),
        Extension::Hudgin => ("fourier-hudgin", 0),
        Extension::Edge => ("fourier-edge", 0),
        Extension::Gerchberg { iterations } => ("fourier-gerchberg", iterations),
    };
    // With 0 or 1 iterations both iterates are the same computation.
    let iterate = match (ext, iterate) {
        (Extension::Gerchberg { iterations }, _) if iterations < 2 => "",
        (Extension::Gerchberg { .. }, GerchbergIterate::Complex) => "complex",
        (Extension::Gerchberg { .. }, GerchbergIterate::Real) => "real",
        _ => "",
    };
    Timer {
        row: BenchRow {
            n_lenslets: nl,
            reconstructor: name.into(),
            iterations: it,
            precision: std::any::type_name::<T>().into(),
            us_per_frame: f64::NAN,
            iterate: iterate.into(),
            window,
            n_modes,
            n_slopes,
            exact_matrix: true,
        },
        frame,
        frames,
        scale: 1.0,
    }
}

/// Times every timer in `passes` passes over the whole list (so a slow spell of a shared machine
/// hits one pass, not one row's every sample) and keeps each row's fastest pass median.
pub fn run_timers(mut timers: Vec<Timer>, passes: usize) -> Vec<BenchRow> {
    for t in timers.iter_mut() {
        t.row.us_per_frame = f64::INFINITY;
    }
    for _ in 0..passes.max(1) {
        for t in timers.iter_mut() {
            let us = time_us(t.frames, &mut t.frame) * t.scale;
            t.row.us_per_frame = t.row.us_per_frame.min(us);
        }
    }
    timers.into_iter().map(|t| t.row).collect()
}

/// Largest matrix timed whole (entries); larger ones are timed on a row block and scaled.
const MVM_MAX_ENTRIES: usize = 40_000_000;

/// Dense MVM frames as [`Timer`]s, in f64 and in f32 (the same matrix rounded): the real
/// least-squares matrix up to `exact_max` lenslets; above it a random matrix of the true shape
/// (phase unknowns × slopes), and where even that exceeds 320 MB, a block of its rows, the time
/// scaled by the row ratio (a matrix–vector product is memory-bound and linear in the rows).
pub fn prepare_mvm(nl: usize, exact_max: usize, frames: usize) -> Vec<Timer> {
    let p = 6;
    let pupil = circular_pupil(nl * p, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5);
    let n_valid = valid.iter().filter(|&&v| v).count();
    let exact = nl <= exact_max;
    // Phase unknowns of the true problem: corners touched by valid lenslets.
    let n_phase_true = {
        let mut touched = std::collections::BTreeSet::new();
        for ((m, q), &v) in valid.indexed_iter() {
            if v {
                for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    touched.insert((m + a, q + b));
                }
            }
        }
        touched.len()
    };
    let (mvm, scale) = if exact {
        let grid = ReconGrid::new(nl, 1, 8.0 / nl as f64, p).expect("valid grid");
        (
            MvmReconstructor::new(
                FilterKind::Fried,
                &grid,
                &valid,
                PhasePoints::PupilCorners,
                1e-6,
            )
            .expect("pseudo-inverse"),
            1.0,
        )
    } else {
        let rows = n_phase_true.min(MVM_MAX_ENTRIES / (2 * n_valid)).max(1);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let m = Mat::from_fn(rows, 2 * n_valid, |_, _| rng.random_range(-1.0..1.0));
        (
            MvmReconstructor::from_matrix(m),
            n_phase_true as f64 / rows as f64,
        )
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let slopes = Mat::from_fn(mvm.n_slopes(), 1, |_, _| rng.random_range(-1.0..1.0));
    // The same matrix rounded to f32 (half the bytes to stream), faer's f32 kernel.
    let m32: Mat<f32> = Mat::from_fn(mvm.n_phase(), mvm.n_slopes(), |i, j| {
        mvm.matrix[(i, j)] as f32
    });
    let s32: Mat<f32> = Mat::from_fn(mvm.n_slopes(), 1, |i, _| slopes[(i, 0)] as f32);
    let mut p32: Mat<f32> = Mat::zeros(mvm.n_phase(), 1);
    let mut phase = Mat::zeros(mvm.n_phase(), 1);
    let f64_frame: Box<dyn FnMut()> = Box::new(move || mvm.apply(&slopes, &mut phase));
    let f32_frame: Box<dyn FnMut()> = Box::new(move || {
        faer::linalg::matmul::matmul(
            p32.as_mut(),
            faer::Accum::Replace,
            m32.as_ref(),
            s32.as_ref(),
            1.0f32,
            faer::Par::Seq,
        )
    });
    [("f64", f64_frame), ("f32", f32_frame)]
        .into_iter()
        .map(|(precision, frame)| Timer {
            row: BenchRow {
                n_lenslets: nl,
                reconstructor: "mvm".into(),
                iterations: 0,
                precision: precision.into(),
                us_per_frame: f64::NAN,
                iterate: String::new(),
                window: 0,
                n_modes: n_phase_true,
                n_slopes: 2 * n_valid,
                exact_matrix: exact,
            },
            frame,
            frames,
            scale,
        })
        .collect()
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

/// All rows for the given sizes and Gerchberg iterations (both iterates from 2 iterations on), in
/// f64 and f32, each precision on its [`fastest_window`]; periodic condition for Hudgin/edge.
/// Everything is built first, then timed in [`BENCH_PASSES`] passes over the whole table.
pub fn bench_all(
    sizes: &[usize],
    iterations: &[usize],
    frames: usize,
    mvm_exact_max: usize,
) -> Vec<BenchRow> {
    let mut timers = Vec::new();
    for &nl in sizes {
        let (w64, w32) = (fastest_window::<f64>(nl), fastest_window::<f32>(nl));
        let f = if nl > 100 {
            (frames / 4).max(5)
        } else {
            frames
        };
        for (ext, periodic) in [
            (Extension::None, true),
            (Extension::Hudgin, true),
            (Extension::Edge, true),
        ]
        .into_iter()
        .chain(
            iterations
                .iter()
                .map(|&it| (Extension::Gerchberg { iterations: it }, false)),
        ) {
            let iterates: &[GerchbergIterate] = match ext {
                Extension::Gerchberg { iterations } if iterations > 1 => {
                    &[GerchbergIterate::Complex, GerchbergIterate::Real]
                }
                _ => &[GerchbergIterate::Complex],
            };
            for &gi in iterates {
                timers.push(prepare_fourier::<f64>(nl, w64, ext, periodic, gi, f));
                timers.push(prepare_fourier::<f32>(nl, w32, ext, periodic, gi, f));
            }
        }
        let mvm_frames = if nl > 100 {
            (frames / 10).max(5)
        } else {
            frames
        };
        timers.extend(prepare_mvm(nl, mvm_exact_max, mvm_frames));
    }
    run_timers(timers, BENCH_PASSES)
}

/// Passes over the whole table (and runs of the end-to-end loop); each row reports its fastest pass
/// median: on a shared machine interference only ever adds time.
pub const BENCH_PASSES: usize = 3;

/// End-to-end closed-loop frame rate of a configuration and its time split per stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct E2eRow {
    pub frames: usize,
    pub frames_per_s: f64,
    pub atmosphere_ms: f64,
    pub wfs_ms: f64,
    pub reconstruction_ms: f64,
    pub science_ms: f64,
}

/// Runs `frames` closed-loop frames of `config` on this thread [`BENCH_PASSES`] times (the same
/// seeds) and reports the fastest run with its split: on a shared machine interference only ever
/// adds time, so the fastest run is the best estimate of the code's speed.
pub fn bench_e2e(config: &crate::experiment::spec::PointConfig, frames: usize) -> E2eRow {
    (0..BENCH_PASSES)
        .map(|_| e2e_once(config, frames))
        .max_by(|a, b| a.frames_per_s.total_cmp(&b.frames_per_s))
        .expect("at least one pass")
}

fn e2e_once(config: &crate::experiment::spec::PointConfig, frames: usize) -> E2eRow {
    use crate::experiment::build::{
        build_atmosphere, build_reconstructor, build_system, slope_noise_var,
    };
    let mut c = config.clone();
    c.loop_.warmup_frames = 0;
    c.loop_.exposure_frames = frames;
    let system = build_system(&c);
    let recon = build_reconstructor(&c, slope_noise_var(&c, &system));
    let mut atm = build_atmosphere(&c, frames + 1, &mut ChaCha8Rng::seed_from_u64(4));
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let t = Instant::now();
    let mut none = crate::control::NoObserver;
    let out = system.run(
        &[&recon],
        &mut atm,
        &c.loop_,
        crate::control::Products::default(),
        &mut rng,
        &mut [&mut none],
    );
    let wall = t.elapsed().as_secs_f64();
    let tm = out[0].times;
    let ms = |s: f64| s / frames as f64 * 1e3;
    E2eRow {
        frames,
        frames_per_s: frames as f64 / wall,
        atmosphere_ms: ms(tm.atmosphere_s),
        wfs_ms: ms(tm.wfs_s),
        reconstruction_ms: ms(tm.reconstruction_s),
        science_ms: ms(tm.science_s),
    }
}
