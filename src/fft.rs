//! Square 2-D complex FFTs built once per size (row FFTs, transpose, row FFTs, transpose).
//!
//! Convention (same as MATLAB `fft2` and rustfft): forward `X[p][q] = Σ x[m][n] e^{-2πi(pm+qn)/N}`,
//! unnormalised in both directions; callers fold the `1/N²` of the inverse into their filters.
//! Arrays are row-major `[row = y][col = x]`; frequency index `k` in FFT order stands for the signed
//! index `k` for `k < N/2` and `k − N` otherwise, so the Nyquist bin is `−N/2`.

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A planned square `n × n` transform pair. Cheap to share (`Arc` plans); buffers belong to the caller.
#[derive(Clone)]
pub struct Fft2 {
    n: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    scratch_len: usize,
}

/// Caller-owned work space for [`Fft2`]: one transpose buffer and the FFT scratch.
#[derive(Clone)]
pub struct Fft2Scratch {
    transposed: Vec<Complex64>,
    fft: Vec<Complex64>,
}

impl Fft2 {
    pub fn new(n: usize, planner: &mut FftPlanner<f64>) -> Self {
        let forward = planner.plan_fft_forward(n);
        let inverse = planner.plan_fft_inverse(n);
        let scratch_len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Self {
            n,
            forward,
            inverse,
            scratch_len,
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn make_scratch(&self) -> Fft2Scratch {
        Fft2Scratch {
            transposed: vec![Complex64::new(0.0, 0.0); self.n * self.n],
            fft: vec![Complex64::new(0.0, 0.0); self.scratch_len],
        }
    }

    /// In-place unnormalised forward 2-D DFT.
    ///
    /// # Panics
    /// If `data.len() != n²` (a bug, not bad input).
    pub fn forward(&self, data: &mut [Complex64], s: &mut Fft2Scratch) {
        self.process(self.forward.as_ref(), data, s);
    }

    /// In-place unnormalised inverse 2-D DFT (`e^{+2πi…}`, no `1/N²`).
    pub fn inverse(&self, data: &mut [Complex64], s: &mut Fft2Scratch) {
        self.process(self.inverse.as_ref(), data, s);
    }

    fn process(&self, plan: &dyn Fft<f64>, data: &mut [Complex64], s: &mut Fft2Scratch) {
        let n = self.n;
        assert_eq!(data.len(), n * n, "Fft2: buffer is not n×n");
        plan.process_with_scratch(data, &mut s.fft);
        transpose_square(data, &mut s.transposed, n);
        plan.process_with_scratch(&mut s.transposed, &mut s.fft);
        transpose_square(&s.transposed, data, n);
    }
}

/// Out-of-place transpose of a square row-major matrix, in cache-friendly blocks.
pub fn transpose_square<T: Copy>(src: &[T], dst: &mut [T], n: usize) {
    const B: usize = 16;
    for i0 in (0..n).step_by(B) {
        for j0 in (0..n).step_by(B) {
            for i in i0..(i0 + B).min(n) {
                for j in j0..(j0 + B).min(n) {
                    dst[j * n + i] = src[i * n + j];
                }
            }
        }
    }
}

/// Signed frequency index of FFT-order position `k` on an `n`-point axis (Nyquist → `−n/2`).
#[inline]
pub fn signed_index(k: usize, n: usize) -> i64 {
    if k < n / 2 {
        k as i64
    } else {
        k as i64 - n as i64
    }
}

/// FFT-order position of signed index `kk` on an `m`-point axis.
#[inline]
pub fn fft_position(kk: i64, m: usize) -> usize {
    kk.rem_euclid(m as i64) as usize
}
