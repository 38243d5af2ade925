//! Square 2-D complex FFTs built once per size (row FFTs, transpose, row FFTs, transpose).
//!
//! Convention (same as MATLAB `fft2` and rustfft): forward `X[p][q] = Σ x[m][n] e^{-2πi(pm+qn)/N}`,
//! unnormalised in both directions; callers fold the `1/N²` of the inverse into their filters.
//! Arrays are row-major `[row = y][col = x]`; frequency index `k` in FFT order stands for the signed
//! index `k` for `k < N/2` and `k − N` otherwise, so the Nyquist bin is `−N/2`.

use crate::aligned::AlignedVec;
use num_complex::Complex;
use num_traits::Float;
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

/// Floating-point precision of the reconstructor's transforms: `f64` (the simulation) or `f32`
/// (the real-time path; rustfft's AVX kernels run twice the lanes).
pub trait Real: FftNum + Float + Default + crate::simd::Kernels {}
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

/// How the rows `q > n/2` of a spectrum in transposed layout hold their cells. `Mirror`: position
/// `p` of such a row holds row frequency `(n − p) mod n` (its second pass runs the other transform
/// direction: `Σ x e^{+2πijp/n}` is the forward transform at `−p`), so the mirror `(−q, −p)` of a
/// cell `(q, p)` with `0 < q < n/2` sits at the same position `p` of row `n − q` — a mirror filter
/// then reads both rows in step, with no reversal and the same alignment. Rows `q ≤ n/2` (and so
/// the self-mirror rows `0` and `n/2`) are in natural order in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowOrder {
    /// Frequencies in FFT order.
    Natural,
    /// Row `n − q` reads its mirror `(−q, −p)` at position `p`.
    Mirror,
}

/// Where cell `k` of an `n × n` transposed spectrum in natural order is stored in mirror order
/// ([`RowOrder::Mirror`]: rows past `n/2` reversed, position `p` ↔ `(n − p) mod n`), and the
/// other way round (the map is its own inverse).
#[inline]
pub fn mirror_order_position(k: usize, n: usize) -> usize {
    let (q, p) = (k / n, k % n);
    if 2 * q > n { q * n + (n - p) % n } else { k }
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
    transposed: AlignedVec<Complex<T>>,
    fft: AlignedVec<Complex<T>>,
}

impl<T: Real> Fft2<T> {
    /// A plan for `n × n` transforms.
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

    /// Side of the transforms.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Buffers for the transforms of this plan.
    pub fn make_scratch(&self) -> Fft2Scratch<T> {
        let z = Complex::new(T::zero(), T::zero());
        Fft2Scratch {
            transposed: AlignedVec::filled(z, self.n * self.n),
            fft: AlignedVec::filled(z, self.scratch_len),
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

    /// [`Self::forward_transposed`] of data whose rows outside `rows` (ascending ranges) are zero:
    /// the first pass transforms only `rows` (a zero row's transform is zero; the others of
    /// `data` are left as they are).
    pub fn forward_transposed_rows(
        &self,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
        rows: &[std::ops::Range<usize>],
    ) {
        Self::rows_transpose_rows(self.n, self.forward.as_ref(), data, out, &mut s.fft, rows);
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

    /// [`Self::forward`] of data whose rows outside `rows` are zero: the first pass transforms
    /// only `rows` (a zero row's transform is zero), so the result equals [`Self::forward`]'s.
    pub fn forward_rows(
        &self,
        data: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
        rows: std::ops::Range<usize>,
    ) {
        let n = self.n;
        Self::rows_transpose_rows(
            n,
            self.forward.as_ref(),
            data,
            &mut s.transposed,
            &mut s.fft,
            std::slice::from_ref(&rows),
        );
        transpose_square(&s.transposed, data, n);
    }

    /// [`Self::forward_transposed_rows`] in place: `data` ends as the spectrum in transposed
    /// layout (one plane, the transpose in place), its rows past `n/2` in `order`.
    pub fn forward_transposed_rows_in_place(
        &self,
        data: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
        rows: &[std::ops::Range<usize>],
        order: RowOrder,
    ) {
        let (n, forward) = (self.n, self.forward.as_ref());
        assert!(data.len() == n * n, "Fft2: buffer is not n×n");
        for r in rows {
            Self::row_pass(n, [forward, forward], data, &mut s.fft, r.clone());
        }
        T::transpose_in_place(data, n);
        let past_half = self.plan_past_half(order, false);
        Self::row_pass(n, [forward, past_half], data, &mut s.fft, 0..n);
    }

    /// [`Self::inverse_transposed`] in place: a spectrum in transposed layout, its rows past `n/2`
    /// in `order`, becomes the inverse in normal layout.
    pub fn inverse_transposed_in_place(
        &self,
        data: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
        order: RowOrder,
    ) {
        let (n, inverse) = (self.n, self.inverse.as_ref());
        assert!(data.len() == n * n, "Fft2: buffer is not n×n");
        let past_half = self.plan_past_half(order, true);
        Self::row_pass(n, [inverse, past_half], data, &mut s.fft, 0..n);
        T::transpose_in_place(data, n);
        Self::row_pass(n, [inverse, inverse], data, &mut s.fft, 0..n);
    }

    /// The plan of the spectrum's rows past `n/2` in `order` (the other direction in mirror order).
    fn plan_past_half(&self, order: RowOrder, inverse: bool) -> &dyn Fft<T> {
        match (order == RowOrder::Mirror) != inverse {
            false => self.forward.as_ref(),
            true => self.inverse.as_ref(),
        }
    }

    /// Row transforms of the rows `rows` of `data`: rows up to `n/2` by `plans[0]`, the others by
    /// `plans[1]` (one call when they are the same plan).
    fn row_pass(
        n: usize,
        plans: [&dyn Fft<T>; 2],
        data: &mut [Complex<T>],
        fft_scratch: &mut [Complex<T>],
        rows: std::ops::Range<usize>,
    ) {
        let split = if std::ptr::addr_eq(plans[0], plans[1]) {
            rows.end
        } else {
            (n / 2 + 1).clamp(rows.start, rows.end)
        };
        for (plan, r) in plans.into_iter().zip([rows.start..split, split..rows.end]) {
            if !r.is_empty() {
                plan.process_with_scratch(&mut data[r.start * n..r.end * n], fft_scratch);
            }
        }
    }

    /// The 2-D transform in place: [`Self::rows_transpose_rows`] into the scratch, transposed back.
    fn process(&self, plan: &dyn Fft<T>, data: &mut [Complex<T>], s: &mut Fft2Scratch<T>) {
        let n = self.n;
        Self::rows_transpose_rows(
            n,
            plan,
            data,
            &mut s.transposed,
            &mut s.fft,
            std::slice::from_ref(&(0..n)),
        );
        transpose_square(&s.transposed, data, n);
    }

    fn process_to(
        &self,
        plan: &dyn Fft<T>,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        s: &mut Fft2Scratch<T>,
    ) {
        let n = self.n;
        Self::rows_transpose_rows(
            n,
            plan,
            data,
            out,
            &mut s.fft,
            std::slice::from_ref(&(0..n)),
        );
    }

    /// Row transforms of `data` (of its `rows`, the others being zero), transpose into `out`, row
    /// transforms of `out`: the 2-D transform, transposed (`data` is overwritten).
    fn rows_transpose_rows(
        n: usize,
        plan: &dyn Fft<T>,
        data: &mut [Complex<T>],
        out: &mut [Complex<T>],
        fft_scratch: &mut [Complex<T>],
        rows: &[std::ops::Range<usize>],
    ) {
        assert!(
            data.len() == n * n && out.len() == n * n,
            "Fft2: buffer is not n×n"
        );
        for r in rows {
            plan.process_with_scratch(&mut data[r.start * n..r.end * n], fft_scratch);
        }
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

/// Out-of-place transpose of a square row-major complex matrix ([`crate::simd::Kernels::transpose`]:
/// the `transpose` crate's (rustfft's own) in f64, measured 1.2× faster here than an eight-row
/// blocked loop on 48² and 88² arrays; 4 × 4 blocks in AVX registers in f32).
pub fn transpose_square<T: Real>(src: &[Complex<T>], dst: &mut [Complex<T>], n: usize) {
    assert!(
        src.len() == n * n && dst.len() == n * n,
        "transpose: not n×n"
    );
    T::transpose(src, dst, n);
}

/// `Re(IDFT(X))` of an `n × n` spectrum `X` given in the transposed layout of
/// [`Fft2::forward_transposed`], on the half plane: `Re(IDFT(X)) = IDFT(H)` with the Hermitian part
/// `H(k) = ½(X(k) + conj X(−k))`, so only the `n/2 + 1` columns `q ≤ n/2` of `H` are transformed
/// along `p`; then the output rows, real, go two at a time through one complex transform
/// (`IDFT(Y₁ + iY₂) = y₁ + i y₂` for Hermitian `Y₁, Y₂`), as the forward transform packs
/// `s_x + i s_y`. About `n + 1` row transforms instead of `2n` and no transpose; the same values up
/// to rounding. (rustfft's complex kernels: realfft's complex-to-real rows measured slower here,
/// 1.8× in f64 and 4.9× in f32 against the packed pairs at `n = 48`.)
#[derive(Clone)]
pub struct HalfInverse<T: Real = f64> {
    n: usize,
    plan: Arc<dyn Fft<T>>,
    scratch_len: usize,
}

/// Caller-owned buffers of [`HalfInverse`].
#[derive(Clone)]
pub struct HalfInverseScratch<T: Real = f64> {
    /// `H` on the columns `q ≤ n/2`, transformed along `p` in place (`(n/2 + 1) × n`).
    half: AlignedVec<Complex<T>>,
    /// The packed output row pairs (`⌈n/2⌉ × n`).
    pairs: AlignedVec<Complex<T>>,
    fft: AlignedVec<Complex<T>>,
}

impl<T: Real> HalfInverse<T> {
    /// # Panics
    /// If `n` is odd (the reconstructor's grids are even).
    pub fn new(n: usize, planner: &mut FftPlanner<T>) -> Self {
        assert!(n.is_multiple_of(2), "HalfInverse: n must be even");
        let plan = planner.plan_fft_inverse(n);
        let scratch_len = plan.get_inplace_scratch_len();
        Self {
            n,
            plan,
            scratch_len,
        }
    }

    /// Buffers for the transforms of this plan.
    pub fn make_scratch(&self) -> HalfInverseScratch<T> {
        let z = Complex::new(T::zero(), T::zero());
        let n = self.n;
        HalfInverseScratch {
            half: AlignedVec::filled(z, (n / 2 + 1) * n),
            pairs: AlignedVec::filled(z, n.div_ceil(2) * n),
            fft: AlignedVec::filled(z, self.scratch_len),
        }
    }

    /// The transforms alone of [`Self::idft_rows_of_half`] for `n_rows` output rows (the column
    /// pass and the pair pass; on whatever the buffers hold), for the bench's split.
    pub fn transforms_only(&self, n_rows: usize, s: &mut HalfInverseScratch<T>) {
        let n = self.n;
        self.plan.process_with_scratch(&mut s.half, &mut s.fft);
        let pairs = &mut s.pairs[..n_rows.div_ceil(2) * n];
        self.plan.process_with_scratch(pairs, &mut s.fft);
    }

    /// Rows `rows` of `Re(IDFT(spectrum_t))` into `out` (`n × n`, row-major); the other rows of
    /// `out` are left as they are.
    pub fn re_idft_rows(
        &self,
        spectrum_t: &[Complex<T>],
        rows: std::ops::Range<usize>,
        out: &mut [T],
        s: &mut HalfInverseScratch<T>,
    ) {
        let n = self.n;
        assert!(spectrum_t.len() == n * n, "HalfInverse: not n×n");
        let half = real::<T>(0.5);
        self.idft_rows_of_half(
            |h| {
                crate::simd::avx2(
                    #[inline(always)]
                    || {
                        // Transposed row q is frequency column q; its mirror is row (n − q) mod n,
                        // reversed.
                        for (q, row) in h.chunks_exact_mut(n).enumerate() {
                            let x = &spectrum_t[q * n..(q + 1) * n];
                            let m = &spectrum_t[((n - q) % n) * n..((n - q) % n) * n + n];
                            row[0] = (x[0] + m[0].conj()) * half;
                            for (o, (a, b)) in row[1..]
                                .iter_mut()
                                .zip(x[1..].iter().zip(m[1..].iter().rev()))
                            {
                                *o = (*a + b.conj()) * half;
                            }
                        }
                    },
                )
            },
            rows,
            out,
            s,
        );
    }

    /// Rows `rows` of `IDFT(H)` into `out` for a Hermitian `H` that `fill_half` writes on the half
    /// plane (transposed rows `q ≤ n/2`, `(n/2 + 1) × n`) — for example a filter whose result is
    /// Hermitian by construction, applied on those rows only. (Transforming each block of rows
    /// right after filling it, while in cache, measured slower here than one batched call.)
    pub fn idft_rows_of_half(
        &self,
        fill_half: impl FnOnce(&mut [Complex<T>]),
        rows: std::ops::Range<usize>,
        out: &mut [T],
        s: &mut HalfInverseScratch<T>,
    ) {
        let n = self.n;
        assert!(out.len() == n * n && rows.end <= n, "HalfInverse: not n×n");
        let r = rows.clone();
        self.idft_row_pairs_of_half(fill_half, rows, s, |pairs| {
            crate::simd::avx2(
                #[inline(always)]
                || unpack_row_pairs(pairs, n, r, out),
            )
        });
    }

    /// [`Self::idft_rows_of_half`] up to the transformed row pairs, which `take` reads: pair `j`
    /// (`pairs[j·n..(j + 1)·n]`) holds output row `rows.start + 2j` in its real parts and row
    /// `rows.start + 2j + 1` in its imaginary parts (for the picks of a few cells per row, without
    /// writing the rows out).
    pub fn idft_row_pairs_of_half(
        &self,
        fill_half: impl FnOnce(&mut [Complex<T>]),
        rows: std::ops::Range<usize>,
        s: &mut HalfInverseScratch<T>,
        take: impl FnOnce(&[Complex<T>]),
    ) {
        let (n, h) = (self.n, self.n / 2 + 1);
        assert!(rows.end <= n, "HalfInverse: rows beyond n");
        if rows.is_empty() {
            return;
        }
        fill_half(&mut s.half);
        self.plan.process_with_scratch(&mut s.half, &mut s.fft);
        // s.half[q·n + m] is now output row m's spectrum at column frequency q ≤ n/2.
        let n_pairs = rows.len().div_ceil(2);
        let pairs = &mut s.pairs[..n_pairs * n];
        let half = &s.half;
        T::pack_row_pairs(half, h, rows.start, pairs);
        self.plan.process_with_scratch(pairs, &mut s.fft);
        take(pairs);
    }
}

/// The transformed pairs back into output rows: real parts to the first row, imaginary parts to
/// the second (when it is wanted).
#[inline(always)]
fn unpack_row_pairs<T: Real>(
    pairs: &[Complex<T>],
    n: usize,
    rows: std::ops::Range<usize>,
    out: &mut [T],
) {
    for (j, w) in pairs.chunks_exact(n).enumerate() {
        let m1 = rows.start + 2 * j;
        for (o, z) in out[m1 * n..(m1 + 1) * n].iter_mut().zip(w) {
            *o = z.re;
        }
        if m1 + 1 < rows.end {
            for (o, z) in out[(m1 + 1) * n..(m1 + 2) * n].iter_mut().zip(w) {
                *o = z.im;
            }
        }
    }
}

/// Whether cell `k` of an `n × n` spectrum (either layout) lies on the Nyquist row or column
/// (position `n/2` of an even axis).
#[inline]
pub fn on_nyquist_line(k: usize, n: usize) -> bool {
    2 * (k / n) == n || 2 * (k % n) == n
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
