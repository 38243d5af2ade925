//! The half-plane inverse's output row pairs packed from their half spectra: the scalar
//! reference and its AVX kernels (f32 with AVX, f64 with AVX2), bit for bit alike.

use num_complex::Complex;
use num_traits::Float;

/// Output rows `start + 2j` and `start + 2j + 1` packed as `W = Y₁ + iY₂` (full length `n`) from
/// their half spectra (column `m` of `half`, `h = n/2 + 1` rows of `n`): `Y` on `q < n/2`, its
/// Hermitian extension `conj(Y₁) + i conj(Y₂)` on `q > n/2`; `q = 0` and `n/2` are real by
/// symmetry up to rounding, and their real parts are the exact projection. Read row by row of
/// `half` (the two cells of a pair are neighbours), so no transpose is needed.
#[inline(always)]
pub fn pack_row_pairs_scalar<T: Float>(
    half: &[Complex<T>],
    h: usize,
    start: usize,
    pairs: &mut [Complex<T>],
) {
    let n = 2 * (h - 1);
    check_pair_shapes(half.len(), h, start, pairs.len());
    for q in 0..h {
        pair_cells(
            &half[q * n..(q + 1) * n],
            q,
            start,
            0..pairs.len() / n,
            pairs,
        );
    }
}

pub(super) fn check_pair_shapes(half_len: usize, h: usize, start: usize, pairs_len: usize) {
    let n = 2 * (h - 1);
    assert!(
        h >= 2
            && half_len == h * n
            && pairs_len.is_multiple_of(n)
            && start + 2 * (pairs_len / n) <= n + 1,
        "row pairs: shapes"
    );
}

/// Column `q` of the pairs `js` from `col`, the half spectra at column frequency `q`.
#[inline(always)]
pub(super) fn pair_cells<T: Float>(
    col: &[Complex<T>],
    q: usize,
    start: usize,
    js: std::ops::Range<usize>,
    pairs: &mut [Complex<T>],
) {
    let n = col.len();
    for j in js {
        let m1 = start + 2 * j;
        let (a, b) = (col[m1], col[(m1 + 1).min(n - 1)]);
        let w = &mut pairs[j * n..(j + 1) * n];
        if q == 0 || q == n / 2 {
            w[q] = Complex::new(a.re, b.re);
        } else {
            w[q] = Complex::new(a.re - b.im, a.im + b.re);
            w[n - q] = Complex::new(a.re + b.im, b.re - a.im);
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) mod x86 {
    use super::pair_cells;
    use num_complex::Complex;
    use std::arch::x86_64::*;

    /// The row pairs of [`super::pack_row_pairs_scalar`] in f32, two pairs per vector on the
    /// columns `0 < q < n/2`: the four cells `a_j, b_j, a_{j+1}, b_{j+1}` of a column are
    /// neighbours; per pair `(a.re − b.im, a.im + b.re, a.re + b.im, b.re − a.im)` is one sum of two
    /// shuffles of them, a sign flipped (`x + (−y)` is `x − y` bit for bit), its halves stored
    /// at `q` and `n − q`. Columns `0`, `n/2` and a last pair past the vectors are scalar.
    ///
    /// # Safety
    /// The CPU must have AVX; shapes as checked by `check_pair_shapes`.
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn pack_row_pairs_f32(
        half: &[Complex<f32>],
        h: usize,
        start: usize,
        pairs: &mut [Complex<f32>],
    ) {
        let n = 2 * (h - 1);
        let n_pairs = pairs.len() / n;
        // Pairs j, j + 1 in one vector need cells m1 .. m1 + 4 ≤ n.
        let full = (0..n_pairs.div_ceil(2))
            .take_while(|&jj| start + 4 * jj + 4 <= n && 2 * jj + 2 <= n_pairs)
            .count();
        // Signs of y per pair: −bi, +br, +bi, −ai.
        let signs = _mm256_setr_ps(-0.0, 0.0, 0.0, -0.0, -0.0, 0.0, 0.0, -0.0);
        for q in 0..h {
            let col = &half[q * n..(q + 1) * n];
            if q == 0 || q == h - 1 {
                pair_cells(col, q, start, 0..n_pairs, pairs);
                continue;
            }
            let (c, w) = (col.as_ptr() as *const f32, pairs.as_mut_ptr() as *mut f32);
            for jj in 0..full {
                let j = 2 * jj;
                // SAFETY: cells start + 2j .. +4 ≤ n of the column; pairs j, j + 1 < n_pairs,
                // columns q and n − q < n of their rows.
                unsafe {
                    let v = _mm256_loadu_ps(c.add(2 * (start + 2 * j)));
                    // Per pair [ar ai br bi] → x = [ar ai ar br], y = [bi br bi ai].
                    let x = _mm256_permute_ps::<0b10_00_01_00>(v);
                    let y = _mm256_permute_ps::<0b01_11_10_11>(v);
                    let o = _mm256_castps_pd(_mm256_add_ps(x, _mm256_xor_ps(y, signs)));
                    let (lo, hi) = (_mm256_castpd256_pd128(o), _mm256_extractf128_pd::<1>(o));
                    // One complex f32 stored as the 64 bits of one f64.
                    let cell = |j: usize, col: usize| w.add(2 * (j * n + col)) as *mut f64;
                    _mm_storel_pd(cell(j, q), lo);
                    _mm_storeh_pd(cell(j, n - q), lo);
                    _mm_storel_pd(cell(j + 1, q), hi);
                    _mm_storeh_pd(cell(j + 1, n - q), hi);
                }
            }
            pair_cells(col, q, start, 2 * full..n_pairs, pairs);
        }
    }

    /// [`pack_row_pairs_f32`] in f64: one pair per vector (`[ar ai br bi]`, its two shuffles across
    /// the halves, AVX2), its halves stored at `q` and `n − q`.
    ///
    /// # Safety
    /// The CPU must have AVX2; shapes as checked by `check_pair_shapes`.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn pack_row_pairs_f64(
        half: &[Complex<f64>],
        h: usize,
        start: usize,
        pairs: &mut [Complex<f64>],
    ) {
        let n = 2 * (h - 1);
        let n_pairs = pairs.len() / n;
        // Pair j in one vector needs cells m1, m1 + 1 ≤ n − 1.
        let full = (0..n_pairs).take_while(|&j| start + 2 * j + 2 <= n).count();
        let signs = _mm256_setr_pd(-0.0, 0.0, 0.0, -0.0);
        for q in 0..h {
            let col = &half[q * n..(q + 1) * n];
            if q == 0 || q == h - 1 {
                pair_cells(col, q, start, 0..n_pairs, pairs);
                continue;
            }
            let (c, w) = (col.as_ptr() as *const f64, pairs.as_mut_ptr() as *mut f64);
            for j in 0..full {
                // SAFETY: cells start + 2j, +1 ≤ n − 1 of the column; pair j < n_pairs, columns
                // q and n − q < n of its row.
                unsafe {
                    let v = _mm256_loadu_pd(c.add(2 * (start + 2 * j)));
                    let x = _mm256_permute4x64_pd::<0b10_00_01_00>(v);
                    let y = _mm256_permute4x64_pd::<0b01_11_10_11>(v);
                    let o = _mm256_add_pd(x, _mm256_xor_pd(y, signs));
                    _mm_storeu_pd(w.add(2 * (j * n + q)), _mm256_castpd256_pd128(o));
                    _mm_storeu_pd(w.add(2 * (j * n + n - q)), _mm256_extractf128_pd::<1>(o));
                }
            }
            pair_cells(col, q, start, full..n_pairs, pairs);
        }
    }
}
