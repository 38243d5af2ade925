//! Timing of the dense MVM baseline, exact or (large) extrapolated from a block of rows.

use super::*;

/// Largest matrix timed whole (entries); larger ones are timed on a row block and scaled.
const MVM_MAX_ENTRIES: usize = 40_000_000;

/// Dense MVM frames as [`Timer`]s, in f64 and in f32 (the same matrix rounded): the real
/// least-squares matrix up to `exact_max` lenslets; above it a random matrix of the true shape
/// (phase unknowns × slopes), and where even that exceeds 320 MB, a block of its rows, the time
/// scaled by the row ratio (a matrix–vector product is memory-bound and linear in the rows).
pub fn prepare_mvm(point: &Point, exact_max: usize, frames: usize) -> anyhow::Result<Vec<Timer>> {
    let nl = point.config.wfs.n_lenslets;
    let valid = valid_of(point)?;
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
        let grid = ReconGrid::new(nl, 1, point.resolved.pitch_m)?;
        let fried = FilterKind::Fried.model(point.config.wfs.kind.forward_model(&point.config.wfs));
        (
            MvmReconstructor::new(
                fried.as_ref(),
                &grid,
                &valid,
                PhasePoints::PupilCorners,
                1e-6,
            )?,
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
    Ok([("f64", f64_frame), ("f32", f32_frame)]
        .into_iter()
        .map(|(precision, frame)| Timer {
            row: BenchRow {
                n_lenslets: nl,
                reconstructor: "mvm".into(),
                iterations: 0,
                precision: precision.into(),
                us_per_frame: f64::NAN,
                transform_us: f64::NAN,
                iterate: String::new(),
                window: 0,
                n_modes: n_phase_true,
                n_slopes: 2 * n_valid,
                exact_matrix: exact,
            },
            frame,
            transforms: None,
            frames,
            scale,
        })
        .collect())
}
