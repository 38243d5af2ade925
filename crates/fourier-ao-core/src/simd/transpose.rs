//! Square complex transposes: the scalar in-place reference and the AVX block kernels (4 × 4
//! complex in f32, out of place and in place; 2 × 2 in f64, in place). Moves only, so the same
//! bits.

use num_complex::Complex;

/// The scalar reference of [`Kernels::transpose_in_place`](super::Kernels::transpose_in_place): swaps across the diagonal.
pub fn transpose_in_place_scalar<T>(z: &mut [Complex<T>], n: usize) {
    assert!(z.len() == n * n, "transpose: not n×n");
    for i in 0..n {
        for j in i + 1..n {
            z.swap(i * n + j, j * n + i);
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) mod x86 {
    use num_complex::Complex;
    use std::arch::x86_64::*;

    /// The transpose of square complex f32 arrays in 4 × 4 blocks: a complex f32 moved as the 64
    /// bits of an f64 (no arithmetic, so the same bits), four rows of a block loaded, exchanged
    /// in registers and stored as four rows of the transposed block; for the 48² spectra of the
    /// 40 × 40 frame (measured faster in the frame than the `transpose` crate's loop, in f32 only).
    ///
    /// # Safety
    /// The CPU must have AVX; `src` and `dst` `n × n` with `n` a multiple of 4.
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn transpose_f32(src: &[Complex<f32>], dst: &mut [Complex<f32>], n: usize) {
        let (s, d) = (src.as_ptr() as *const f64, dst.as_mut_ptr() as *mut f64);
        for bi in (0..n).step_by(4) {
            for bj in (0..n).step_by(4) {
                // SAFETY: rows bi..bi + 4 and bj..bj + 4, columns bj..bj + 4 and bi..bi + 4 of
                // n × n arrays (n a multiple of 4).
                unsafe {
                    let r = |i: usize| _mm256_loadu_pd(s.add((bi + i) * n + bj));
                    let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
                    let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
                    let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
                    let w = |j: usize, v: __m256d| _mm256_storeu_pd(d.add((bj + j) * n + bi), v);
                    w(0, _mm256_permute2f128_pd::<0x20>(t0, t2));
                    w(1, _mm256_permute2f128_pd::<0x20>(t1, t3));
                    w(2, _mm256_permute2f128_pd::<0x31>(t0, t2));
                    w(3, _mm256_permute2f128_pd::<0x31>(t1, t3));
                }
            }
        }
    }

    /// [`transpose_f32`] in place: blocks `(i, j)` and `(j, i)` loaded, each transposed in
    /// registers, stored in each other's place (the diagonal blocks onto themselves).
    ///
    /// # Safety
    /// The CPU must have AVX; `z` `n × n` with `n` a multiple of 4.
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn transpose_in_place_f32(z: &mut [Complex<f32>], n: usize) {
        let p = z.as_mut_ptr() as *mut f64;
        // SAFETY (whole body): rows bi..bi + 4 and bj..bj + 4, columns bj..bj + 4 and bi..bi + 4
        // of an n × n array (n a multiple of 4); both blocks are loaded before either is stored.
        unsafe {
            let block = |bi: usize, bj: usize| {
                let r = |i: usize| _mm256_loadu_pd(p.add((bi + i) * n + bj));
                let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
                let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
                let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
                [
                    _mm256_permute2f128_pd::<0x20>(t0, t2),
                    _mm256_permute2f128_pd::<0x20>(t1, t3),
                    _mm256_permute2f128_pd::<0x31>(t0, t2),
                    _mm256_permute2f128_pd::<0x31>(t1, t3),
                ]
            };
            let put = |bi: usize, bj: usize, v: [__m256d; 4]| {
                for (j, v) in v.into_iter().enumerate() {
                    _mm256_storeu_pd(p.add((bi + j) * n + bj), v);
                }
            };
            swap_across_diagonal(n, 4, block, put);
        }
    }

    /// Blocks `(i, j)` and `(j, i)` of an `n × n` array (`step × step` each, `n` a multiple of
    /// `step`) read by `block`, written back transposed by `put` in each other's place; the
    /// diagonal blocks onto themselves.
    #[inline(always)]
    fn swap_across_diagonal<V>(
        n: usize,
        step: usize,
        block: impl Fn(usize, usize) -> V,
        put: impl Fn(usize, usize, V),
    ) {
        for bi in (0..n).step_by(step) {
            put(bi, bi, block(bi, bi));
            for bj in (bi + step..n).step_by(step) {
                let (upper, lower) = (block(bi, bj), block(bj, bi));
                put(bj, bi, upper);
                put(bi, bj, lower);
            }
        }
    }

    /// The in-place transpose in f64: 2 × 2 blocks of complex (one vector per block row), blocks
    /// `(i, j)` and `(j, i)` loaded, transposed by two lane shuffles each, stored in each other's
    /// place.
    ///
    /// # Safety
    /// The CPU must have AVX; `z` `n × n` with `n` even.
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn transpose_in_place_f64(z: &mut [Complex<f64>], n: usize) {
        let p = z.as_mut_ptr() as *mut f64;
        // SAFETY (whole body): rows bi, bi + 1 and bj, bj + 1, columns bj, bj + 1 and bi, bi + 1
        // of an n × n array of complex (2 f64 each; n even); both blocks loaded before storing.
        unsafe {
            let block = |bi: usize, bj: usize| {
                let r0 = _mm256_loadu_pd(p.add(2 * (bi * n + bj)));
                let r1 = _mm256_loadu_pd(p.add(2 * ((bi + 1) * n + bj)));
                [
                    _mm256_permute2f128_pd::<0x20>(r0, r1),
                    _mm256_permute2f128_pd::<0x31>(r0, r1),
                ]
            };
            let put = |bi: usize, bj: usize, v: [__m256d; 2]| {
                _mm256_storeu_pd(p.add(2 * (bi * n + bj)), v[0]);
                _mm256_storeu_pd(p.add(2 * ((bi + 1) * n + bj)), v[1]);
            };
            swap_across_diagonal(n, 2, block, put);
        }
    }
}
