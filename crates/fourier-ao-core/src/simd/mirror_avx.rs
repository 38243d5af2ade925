//! The AVX kernels of the mirror filter (see `mirror`), one macro for both precisions.
//!
//! The AVX mirror filter: `L` complex numbers per 256-bit vector (4 in f32, 2 in f64); column 0
//! (and rows shorter than a vector) go through [`mirror_cells`], and the last vector of a row
//! overlaps the one before it instead of leaving a scalar tail (measured 2–3 % of the f32
//! Gerchberg-2 frame). Per vector of columns
//! `q..q+L`: `z·a = addsub(z·re(a), swap(z)·im(a))`, `w` the mirror columns `n−q−L+1..=n−q`
//! loaded and reversed, `conj(w)·b` likewise, then one sum — the scalar order of operations.
//! Rows `p` and `n − p` are filtered together when both are wanted (each block read serves both).
//! On spectra in mirror order (the in-place and half-plane kernels) the rows `0 < p < n/2` read
//! their mirror cells at the same positions of row `n − p`: no reversal and no scalar column 0.

use super::mirror::mirror_cells;
use num_complex::Complex;
use std::arch::x86_64::*;

macro_rules! mirror_filter_avx {
    ($name:ident, $in_place:ident, $half:ident, $t:ty, $lanes:expr, $v:ty, $load:ident, $store:ident, $mul:ident,
     $addsub:ident, $add:ident, $xor:ident, $dup_re:expr, $dup_im:expr, $swap:expr,
     $reverse:expr, $conj_mask:expr) => {
        // a·z + b·conj(w) for L columns, w given in ascending mirror order (reversed here):
        // the one cell formula of both kernels below.
        // `u·b` and `a·z + u·b` for L cells, `u` the conjugated mirror values in the cells'
        // order, and `a·z + b·conj(w)` with `w` the mirror cells ascending (reversed here):
        // the cell formulas of the kernels below, closures named by the caller.
        macro_rules! vector_cells {
            ($product_b:ident, $product:ident, $cells:ident) => {
                let $product_b = |bv: $v, u: $v| {
                    $addsub($mul(u, $dup_re(bv)), $mul($swap(u), $dup_im(bv)))
                };
                let $product = |av: $v, bv: $v, zv: $v, u: $v| {
                    let za = $addsub($mul(zv, $dup_re(av)), $mul($swap(zv), $dup_im(av)));
                    $add(za, $product_b(bv, u))
                };
                let $cells = |av: $v, bv: $v, zv: $v, w_ascending: $v| {
                    $product(av, bv, zv, $xor($reverse(w_ascending), $conj_mask))
                };
            };
        }

        /// # Safety
        /// The CPU must have AVX; shapes as checked by `check_mirror_shapes`.
        #[target_feature(enable = "avx")]
        pub(super) unsafe fn $name(
            a: &[Complex<$t>],
            b: &[Complex<$t>],
            src: &[Complex<$t>],
            dst: &mut [Complex<$t>],
            n: usize,
        ) {
            const L: usize = $lanes;
            vector_cells!(_product_b, _product, cells);
            let rows = dst.len() / n;
            for p in 0..rows {
                let pm = (n - p) % n;
                let row = |v: &[Complex<$t>], r: usize| -> *const $t {
                    v[r * n..r * n + n].as_ptr() as *const $t
                };
                let (zp, zm, ap, bp) = (row(src, p), row(src, pm), row(a, p), row(b, p));
                mirror_cells(&a[p * n..], &b[p * n..], &src[p * n..p * n + n],
                    &src[pm * n..pm * n + n], &mut dst[p * n..p * n + n], 0..1);
                if pm != p && pm < rows {
                    // Rows p and n − p together: each loaded block of one is the mirror block
                    // of the other, so the spectrum is read once. The pair is done at p < pm.
                    if pm < p {
                        continue;
                    }
                    mirror_cells(&a[pm * n..], &b[pm * n..], &src[pm * n..pm * n + n],
                        &src[p * n..p * n + n], &mut dst[pm * n..pm * n + n], 0..1);
                    let (am, bm) = (row(a, pm), row(b, pm));
                    let (dp, dm) = (
                        dst[p * n..].as_mut_ptr() as *mut $t,
                        dst[pm * n..].as_mut_ptr() as *mut $t,
                    );
                    let mut next = 1;
                    while next < n && n > L {
                        // The last block overlaps the one before it (cells computed twice,
                        // alike) rather than leaving a scalar tail.
                        let q = next.min(n - L);
                        next = q + L;
                        let r = n - q - L + 1;
                        // SAFETY: 1 ≤ q ≤ n − L and r ≥ 1 keep every block inside its row of
                        // n complex (2 scalars each); rows p ≠ pm of dst do not overlap.
                        unsafe {
                            let (x, y) = ($load(zp.add(2 * q)), $load(zm.add(2 * r)));
                            let fp = cells($load(ap.add(2 * q)), $load(bp.add(2 * q)), x, y);
                            let fm = cells($load(am.add(2 * r)), $load(bm.add(2 * r)), y, x);
                            $store(dp.add(2 * q), fp);
                            $store(dm.add(2 * r), fm);
                        }
                    }
                    let q = next;
                    mirror_cells(&a[p * n..], &b[p * n..], &src[p * n..p * n + n],
                        &src[pm * n..pm * n + n], &mut dst[p * n..p * n + n], q..n);
                    mirror_cells(&a[pm * n..], &b[pm * n..], &src[pm * n..pm * n + n],
                        &src[p * n..p * n + n], &mut dst[pm * n..pm * n + n], 1..n - q + 1);
                    continue;
                }
                let dp = dst[p * n..].as_mut_ptr() as *mut $t;
                let mut next = 1;
                while next < n && n > L {
                    let q = next.min(n - L);
                    next = q + L;
                    // SAFETY: 1 ≤ q ≤ n − L and n − q − L + 1 ≥ 1 keep every load and the
                    // store inside rows of n complex; unaligned loads and stores.
                    unsafe {
                        let w = $load(zm.add(2 * (n - q - L + 1)));
                        let f = cells($load(ap.add(2 * q)), $load(bp.add(2 * q)),
                            $load(zp.add(2 * q)), w);
                        $store(dp.add(2 * q), f);
                    }
                }
                let q = next;
                mirror_cells(&a[p * n..], &b[p * n..], &src[p * n..p * n + n],
                    &src[pm * n..pm * n + n], &mut dst[p * n..p * n + n], q..n);
            }
        }

        /// [`super::Kernels::mirror_filter_half`]: the rows `0 < p < n/2` by vectors of `L`
        /// cells read in step with their mirror cells (the same positions of row `n − p`, in
        /// mirror order: no reversal), the last vector overlapping the one before; the
        /// self-mirror rows `0` and `n/2` by the natural kernel, one row each.
        ///
        /// # Safety
        /// The CPU must have AVX; shapes as checked by `check_half_shapes`.
        #[target_feature(enable = "avx")]
        pub(super) unsafe fn $half(
            a: &[Complex<$t>],
            b: &[Complex<$t>],
            src: &[Complex<$t>],
            dst: &mut [Complex<$t>],
            n: usize,
        ) {
            const L: usize = $lanes;
            if n < L {
                return super::mirror_filter_half_scalar(a, b, src, dst, n);
            }
            vector_cells!(_product_b, product, _cells);
            let rows = dst.len() / n;
            let (ap, bp, zp) = (a.as_ptr() as *const $t, b.as_ptr() as *const $t,
                src.as_ptr() as *const $t);
            for p in 0..rows {
                let pm = (n - p) % n;
                if pm == p {
                    // Row p from itself, reversed: the natural kernel on that one row.
                    let row = p * n..(p + 1) * n;
                    // SAFETY: the CPU has AVX (this function's own requirement); one row of
                    // n complex in each, its own mirror row.
                    unsafe {
                        $name(&a[row.clone()], &b[row.clone()], &src[row.clone()],
                            &mut dst[row], n)
                    };
                    continue;
                }
                // Taken after the self-mirror rows' borrows of dst.
                let dp = dst.as_mut_ptr() as *mut $t;
                let mut q = 0;
                while q < n {
                    let q0 = q.min(n - L);
                    q = q0 + L;
                    let (at, mirror) = (2 * (p * n + q0), 2 * (pm * n + q0));
                    // SAFETY: 0 ≤ q0 ≤ n − L keeps every block inside rows p and pm of the
                    // n × n src and row p of dst (p < rows); unaligned loads and stores.
                    unsafe {
                        let u = $xor($load(zp.add(mirror)), $conj_mask);
                        let f = product($load(ap.add(at)), $load(bp.add(at)),
                            $load(zp.add(at)), u);
                        $store(dp.add(at), f);
                    }
                }
            }
        }

        /// [`super::Kernels::mirror_filter_in_place`]: rows `0 < p < n/2` with their mirror
        /// rows `n − p` in step (mirror order: the mirror of each cell at the same position,
        /// no reversal), each pair of blocks computed from the loaded values before either is
        /// stored, the overlapping last block computed first and stored last (its overlap
        /// rewritten with the same values); the self-mirror rows `0` and `n/2` each with
        /// itself, reversed, column 0 and the cells where the blocks would meet in scalar pairs.
        /// With `a_real` (`(Re a, Re a)` per cell, `a` real off the Nyquist row and column)
        /// `a·z` is one product per vector off the Nyquist row, the block of a row pair that
        /// holds the Nyquist column by the general formula.
        ///
        /// # Safety
        /// The CPU must have AVX; shapes as checked by `check_in_place_shapes`.
        #[target_feature(enable = "avx")]
        pub(super) unsafe fn $in_place(
            a: &[Complex<$t>],
            b: &[Complex<$t>],
            z: &mut [Complex<$t>],
            n: usize,
            a_real: Option<&[Complex<$t>]>,
        ) {
            const L: usize = $lanes;
            vector_cells!(product_b, product, _cells);
            if n <= 2 * L {
                return super::mirror_filter_in_place_scalar(a, b, z, n);
            }
            let (ap, bp) = (a.as_ptr() as *const $t, b.as_ptr() as *const $t);
            let adp = a_real.map_or(ap, |d| d.as_ptr() as *const $t);
            for p in 0..=n / 2 {
                let pm = (n - p) % n;
                let real = a_real.is_some() && 2 * p != n;
                let zp = z.as_mut_ptr() as *mut $t;
                // SAFETY (block): every offset below is a cell (row·n + column, 2 scalars)
                // of the n × n arrays, blocks of L inside one row (0 ≤ q ≤ n − L; 1 ≤ q, r
                // in the self-mirror rows).
                unsafe {
                    let at = |r: usize, q: usize| 2 * (r * n + q);
                    // Block q of row r with its conjugated mirror values u, by the general
                    // formula or, with a real `a`, by one product for `a·z`.
                    let one = |r: usize, q: usize, x: $v, u: $v, general: bool| {
                        let bv = $load(bp.add(at(r, q)));
                        if general {
                            product($load(ap.add(at(r, q))), bv, x, u)
                        } else {
                            $add($mul(x, $load(adp.add(at(r, q)))), product_b(bv, u))
                        }
                    };
                    if p != pm {
                        // Block q of rows p and pm.
                        let block = |q: usize, general: bool| {
                            let (x, y) = ($load(zp.add(at(p, q))), $load(zp.add(at(pm, q))));
                            let (u, v) = ($xor(y, $conj_mask), $xor(x, $conj_mask));
                            (one(p, q, x, u, general), one(pm, q, y, v, general))
                        };
                        let store = |q: usize, (fp, fm): ($v, $v)| {
                            $store(zp.add(at(p, q)), fp);
                            $store(zp.add(at(pm, q)), fm);
                        };
                        // The blocks at 0, L, 2L, … and the last one at n − L, overlapping
                        // the one before (computed first, stored last); with a real `a` the
                        // block holding the Nyquist cell n/2 (at n/2 rounded down to L, or
                        // the last) by the general formula, the others by the real one.
                        let last = n - L;
                        let tail = block(last, !real || last <= n / 2);
                        let end = if real { (n / 2 / L * L).min(last) } else { last };
                        let mut q = 0;
                        while q < end {
                            store(q, block(q, !real));
                            q += L;
                        }
                        if q < last {
                            store(q, block(q, true));
                            q += L;
                        }
                        while q < last {
                            store(q, block(q, false));
                            q += L;
                        }
                        store(last, tail);
                        continue;
                    }
                    super::mirror::in_place_pair(a, b, z, n, p, 0);
                    // Block q of row p with its mirror block r = n − q − L + 1, reversed.
                    let r_of = |q: usize| n - q - L + 1;
                    let pair = |q: usize, general: bool| {
                        let r = r_of(q);
                        let (x, y) = ($load(zp.add(at(p, q))), $load(zp.add(at(p, r))));
                        let u = |w: $v| $xor($reverse(w), $conj_mask);
                        (one(p, q, x, u(y), general), one(p, r, y, u(x), general))
                    };
                    let store = |q: usize, (fp, fm): ($v, $v)| {
                        $store(zp.add(at(p, q)), fp);
                        $store(zp.add(at(p, r_of(q))), fm);
                    };
                    // Even n: the cells up to n/2 that the blocks leave as one block pair
                    // meeting at n/2 (by the general formula: it holds the Nyquist cell),
                    // computed first and stored last over the blocks it overlaps.
                    let middle = n.is_multiple_of(2).then(|| pair(n / 2 + 1 - L, true));
                    let mut q = 1;
                    while q + L <= r_of(q) {
                        store(q, pair(q, !real));
                        q += L;
                    }
                    match middle {
                        Some(m) => store(n / 2 + 1 - L, m),
                        None => {
                            for c in q..=n / 2 {
                                super::mirror::in_place_pair(a, b, z, n, p, c);
                            }
                        }
                    }
                }
            }
        }
    };
}

mirror_filter_avx!(
    mirror_filter_f32,
    mirror_filter_in_place_f32,
    mirror_filter_half_f32,
    f32,
    4,
    __m256,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_mul_ps,
    _mm256_addsub_ps,
    _mm256_add_ps,
    _mm256_xor_ps,
    |v| _mm256_moveldup_ps(v),
    |v| _mm256_movehdup_ps(v),
    |v| _mm256_permute_ps::<0xB1>(v),
    // Four complex reversed: swap the 128-bit halves, then the two complex in each half.
    |v| _mm256_permute_ps::<0x4E>(_mm256_permute2f128_ps::<1>(v, v)),
    _mm256_setr_ps(0.0, -0.0, 0.0, -0.0, 0.0, -0.0, 0.0, -0.0)
);

mirror_filter_avx!(
    mirror_filter_f64,
    mirror_filter_in_place_f64,
    mirror_filter_half_f64,
    f64,
    2,
    __m256d,
    _mm256_loadu_pd,
    _mm256_storeu_pd,
    _mm256_mul_pd,
    _mm256_addsub_pd,
    _mm256_add_pd,
    _mm256_xor_pd,
    |v| _mm256_movedup_pd(v),
    |v| _mm256_permute_pd::<0b1111>(v),
    |v| _mm256_permute_pd::<0b0101>(v),
    // Two complex reversed: swap the 128-bit halves.
    |v| _mm256_permute2f128_pd::<1>(v, v),
    _mm256_setr_pd(0.0, -0.0, 0.0, -0.0)
);
