//! Square 2-D complex FFTs built once per size (row FFTs, transpose, row FFTs, transpose).
//!
//! Convention (same as MATLAB `fft2` and rustfft): forward `X[p][q] = Σ x[m][n] e^{-2πi(pm+qn)/N}`,
//! unnormalised in both directions; callers fold the `1/N²` of the inverse into their filters.
//! Arrays are row-major `[row = y][col = x]`; frequency index `k` in FFT order stands for the signed
//! index `k` for `k < N/2` and `k − N` otherwise, so the Nyquist bin is `−N/2`.

use num_complex::Complex;
use num_traits::Float;
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

/// Floating-point precision of the reconstructor's transforms: `f64` (the simulation) or `f32`
/// (the real-time path; rustfft's AVX kernels run twice the lanes).
pub trait Real: FftNum + Float + Default {}
impl Real for f32 {}
impl Real for f64 {}

/// `x` of type `f64` in precision `T` (exact for `f64`, rounded for `f32`).
#[inline]
pub fn real<T: Real>(x: f64) -> T {
    T::from_f64(x).expect("every finite f64 converts")
}

/// A complex `f64` in precision `T`.
#[inline]
pub fn complex<T: Real>(z: num_complex::Complex64) -> Complex<T> {
    Complex::new(real(z.re), real(z.im))
}

/// A planned square `n × n` transform pair. Cheap to share (`Arc` plans); buffers belong to the caller.
#[derive(Clone)]
pub struct Fft2<T: Real = f64> {
    n: usize,
    forward: Arc<dyn Fft<T>>,
    inverse: Arc<dyn Fft<T>>,
    scratch_len: usize,
}

/// Caller-owned work space for [`Fft2`]: one transpose buffer and the FFT scratch.
#[derive(Clone)]
pub struct Fft2Scratch<T: Real = f64> {
    transposed: Vec<Complex<T>>,
    fft: Vec<Complex<T>>,
}

impl<T: Real> Fft2<T> {
    pub fn new(n: usize, planner: &mut FftPlanner<T>) -> Self {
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

    pub fn make_scratch(&self) -> Fft2Scratch<T> {
        let z = Complex::new(T::zero(), T::zero());
        Fft2Scratch {
            transposed: vec![z; self.n * self.n],
            fft: vec![z; self.scratch_len],
        }
    }

    /// In-place unnormalised forward 2-D DFT.
    ///
    /// # Panics
    /// If `data.len() != n²` (a bug, not bad input).
    pub fn forward(&self, data: &mut [Complex<T>], s: &mut Fft2Scratch<T>) {
        self.process(self.forward.as_ref(), data, s);
    }

    /// In-place unnormalised inverse 2-D DFT (`e^{+2πi…}`, no `1/N²`).
    pub fn inverse(&self, data: &mut [Complex<T>], s: &mut Fft2Scratch<T>) {
        self.process(self.inverse.as_ref(), data, s);
    }

    /// Forward 2-D DFT into `out` in *transposed* layout (`out[q·n + p]` = frequency row `p`,
    /// column `q`), one transpose instead of two; `data` is overwritten.
    pub fn forward_transposed(
        &self,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
    ) {
        self.process_to(self.forward.as_ref(), data, out, s);
    }

    /// Inverse 2-D DFT of a spectrum in transposed layout into `out` in normal layout, one
    /// transpose; `spectrum_t` is overwritten.
    pub fn inverse_transposed(
        &self,
        spectrum_t: &mut [Complex<T>],
        out: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
    ) {
        self.process_to(self.inverse.as_ref(), spectrum_t, out, s);
    }

    /// The 2-D transform in place: [`Self::rows_transpose_rows`] into the scratch, transposed back.
    fn process(&self, plan: &dyn Fft<T>, data: &mut [Complex<T>], s: &mut Fft2Scratch<T>) {
        Self::rows_transpose_rows(self.n, plan, data, &mut s.transposed, &mut s.fft);
        transpose_square(&s.transposed, data, self.n);
    }

    fn process_to(
        &self,
        plan: &dyn Fft<T>,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
    ) {
        Self::rows_transpose_rows(self.n, plan, data, out, &mut s.fft);
    }

    /// Row transforms of `data`, transpose into `out`, row transforms of `out`: the 2-D transform,
    /// transposed (`data` is overwritten).
    fn rows_transpose_rows(
        n: usize,
        plan: &dyn Fft<T>,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        fft_scratch: &mut [Complex<T>],
    ) {
        assert!(
            data.len() == n * n && out.len() == n * n,
            "Fft2: buffer is not n×n"
        );
        plan.process_with_scratch(data, fft_scratch);
        transpose_square(data, out, n);
        plan.process_with_scratch(out, fft_scratch);
    }
}

/// Index in normal (row-major) layout of position `kt` of the transposed layout of an `n × n`
/// array, and the other way round (the map is its own inverse).
#[inline]
pub fn transposed_index(kt: usize, n: usize) -> usize {
    (kt % n) * n + kt / n
}

/// Out-of-place transpose of a square row-major matrix: eight source rows at a time, so every
/// destination write is a run of eight contiguous elements (3–5× faster here than a blocked
/// element-by-element loop, whose scattered single stores dominate).
pub fn transpose_square<T: Copy>(src: &[T], dst: &mut [T], n: usize) {
    const R: usize = 8;
    assert!(
        src.len() == n * n && dst.len() == n * n,
        "transpose: not n×n"
    );
    let mut i = 0;
    while i + R <= n {
        let rows: [&[T]; R] = std::array::from_fn(|a| &src[(i + a) * n..(i + a + 1) * n]);
        for j in 0..n {
            let d = &mut dst[j * n + i..j * n + i + R];
            for a in 0..R {
                d[a] = rows[a][j];
            }
        }
        i += R;
    }
    for ii in i..n {
        for j in 0..n {
            dst[j * n + ii] = src[ii * n + j];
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
