//! Timing of the reconstructors (medians over repeated frames after warm-up, one thread): the
//! Fourier reconstructor with each extension and the dense MVM, for circular pupils of several
//! sizes. Harness code (it reads the clock); the numerics it times do not.

use crate::optics::circular_pupil;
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

/// Fourier reconstructor time per frame (slopes → phase spectrum → phase at the valid points).
pub fn bench_fourier(nl: usize, window: usize, ext: Extension, periodic: bool, frames: usize) -> BenchRow {
    let p = 6;
    let pupil = circular_pupil(nl * p, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5);
    let grid = ReconGrid::new(nl, window, 8.0 / nl as f64, p).expect("valid grid");
    let r = FourierReconstructor::new(&grid, &valid, &FourierConfig { extension: ext, periodic, ..FourierConfig::default() })
        .expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let sx: Vec<f64> = (0..nl * nl).map(|_| rng.random_range(-1.0..1.0)).collect();
    let sy: Vec<f64> = (0..nl * nl).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut s = r.make_scratch();
    let mut out = vec![0.0; r.n_valid()];
    let us = time_us(frames, || {
        r.reconstruct(&sx, &sy, &mut s);
        r.phase_valid_points(&mut s, &mut out);
    });
    let (name, it) = match ext {
        Extension::None => ("fourier-none", 0),
        Extension::Hudgin => ("fourier-hudgin", 0),
        Extension::Edge => ("fourier-edge", 0),
        Extension::Gerchberg { iterations } => ("fourier-gerchberg", iterations),
    };
    BenchRow {
        n_lenslets: nl,
        reconstructor: name.into(),
        iterations: it,
        precision: "f64".into(),
        us_per_frame: us,
        n_modes: grid.n() * grid.n(),
        n_slopes: 2 * r.n_valid(),
        exact_matrix: true,
    }
}

/// Dense MVM time per frame; the real least-squares matrix up to `exact_max` lenslets, above it a
/// random matrix of the true shape (phase unknowns × slopes).
pub fn bench_mvm(nl: usize, exact_max: usize, frames: usize) -> BenchRow {
    let p = 6;
    let pupil = circular_pupil(nl * p, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5);
    let n_valid = valid.iter().filter(|&&v| v).count();
    let exact = nl <= exact_max;
    let mvm = if exact {
        let grid = ReconGrid::new(nl, 1, 8.0 / nl as f64, p).expect("valid grid");
        MvmReconstructor::new(FilterKind::Fried, &grid, &valid, PhasePoints::PupilCorners, 1e-6).expect("pseudo-inverse")
    } else {
        // Phase unknowns of the true problem: corners touched by valid lenslets ≈ n_valid + perimeter.
        let n_phase = n_valid + 2 * nl + 4 * (nl as f64).sqrt() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        MvmReconstructor::from_matrix(Mat::from_fn(n_phase, 2 * n_valid, |_, _| rng.random_range(-1.0..1.0)))
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let slopes = Mat::from_fn(mvm.n_slopes(), 1, |_, _| rng.random_range(-1.0..1.0));
    let mut phase = Mat::zeros(mvm.n_phase(), 1);
    let us = time_us(frames, || mvm.apply(&slopes, &mut phase));
    BenchRow {
        n_lenslets: nl,
        reconstructor: "mvm".into(),
        iterations: 0,
        precision: "f64".into(),
        us_per_frame: us,
        n_modes: mvm.n_phase(),
        n_slopes: mvm.n_slopes(),
        exact_matrix: exact,
    }
}

/// All rows for the given sizes and Gerchberg iterations (window 3, periodic for Hudgin/edge).
pub fn bench_all(sizes: &[usize], iterations: &[usize], frames: usize, mvm_exact_max: usize) -> Vec<BenchRow> {
    let mut rows = Vec::new();
    for &nl in sizes {
        let w = if nl % 2 == 0 { 3 } else { 4 };
        rows.push(bench_fourier(nl, w, Extension::None, true, frames));
        rows.push(bench_fourier(nl, w, Extension::Hudgin, true, frames));
        rows.push(bench_fourier(nl, w, Extension::Edge, true, frames));
        for &it in iterations {
            rows.push(bench_fourier(nl, w, Extension::Gerchberg { iterations: it }, false, frames));
        }
        let mvm_frames = if nl > 100 { (frames / 10).max(5) } else { frames };
        rows.push(bench_mvm(nl, mvm_exact_max, mvm_frames));
    }
    rows
}
