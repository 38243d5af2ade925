//! Runtime CPU dispatch for the hot element-wise loops: [`avx2`] runs a closure inside a function
//! compiled with AVX2 when the CPU has it, so the loops it inlines are vectorised 4 (f64) or 8
//! (f32) wide instead of SSE2's 2 or 4. Rust never fuses a multiply and an add, so both paths give
//! bit-identical results (tested where it matters).

/// Runs `f`, compiled for AVX2 when this CPU supports it.
#[inline(always)]
pub fn avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { run(f) };
    }
    f()
}

use num_complex::Complex;
use num_traits::Float;

/// Element kernels written out with x86-64 AVX intrinsics, one implementation per precision (a
/// supertrait of [`crate::fft::Real`], implemented for `f32` and `f64` only). Each gives exactly
/// the bits of its scalar reference: the same products and sums in the same order, no fused
/// multiply-add.
pub trait Kernels: Float {
    /// The mirror filter `dst[k] = a[k]·src[k] + b[k]·conj(src[−k])` on the first
    /// `dst.len() / n` rows of an `n × n` spectrum ([`mirror_filter_scalar`]).
    fn mirror_filter(
        a: &[Complex<Self>],
        b: &[Complex<Self>],
        src: &[Complex<Self>],
        dst: &mut [Complex<Self>],
        n: usize,
    );

    /// The mirror filter of a whole `n × n` transposed spectrum in place, its rows past `n/2` and
    /// the coefficients' in mirror order ([`crate::fft::RowOrder::Mirror`]): `z ← a·z + b·conj z(−k)`,
    /// each cell from the values before the call, with no second plane streamed
    /// ([`mirror_filter_in_place_scalar`]). `a_real`, when given, holds `(Re a, Re a)` per cell
    /// and `a` must be real (`Im a = 0`) off the Nyquist row and column: `a·z` is then one
    /// product per vector there (the same values, up to the sign of a zero).
    fn mirror_filter_in_place(
        a: &[Complex<Self>],
        b: &[Complex<Self>],
        z: &mut [Complex<Self>],
        n: usize,
        a_real: Option<&[Complex<Self>]>,
    );

    /// [`Self::mirror_filter`] on the first `dst.len() / n` rows (at most `n/2 + 1`: the half
    /// plane) of a transposed spectrum `src` whose rows past `n/2` are in mirror order
    /// ([`mirror_filter_half_scalar`]).
    fn mirror_filter_half(
        a: &[Complex<Self>],
        b: &[Complex<Self>],
        src: &[Complex<Self>],
        dst: &mut [Complex<Self>],
        n: usize,
    );

    /// `dst = srcᵀ` for square `n × n` row-major arrays (panics unless both are `n × n`): the
    /// `transpose` crate's unless a precision has its own.
    fn transpose(src: &[Complex<Self>], dst: &mut [Complex<Self>], n: usize) {
        ::transpose::transpose(src, dst, n, n);
    }

    /// `z ← zᵀ` for a square `n × n` row-major array, in place (AVX blocks of 4 × 4 complex in
    /// f32 and 2 × 2 in f64 when `n` is a multiple of the block; [`transpose_in_place_scalar`]).
    fn transpose_in_place(z: &mut [Complex<Self>], n: usize);

    /// The half-plane inverse's output row pairs packed from their half spectra
    /// ([`pack_row_pairs_scalar`]).
    fn pack_row_pairs(half: &[Complex<Self>], h: usize, start: usize, pairs: &mut [Complex<Self>]);
}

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

fn check_pair_shapes(half_len: usize, h: usize, start: usize, pairs_len: usize) {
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
fn pair_cells<T: Float>(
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

/// The scalar reference of [`Kernels::mirror_filter`]: row `p` of `dst` from rows `p` and
/// `(n − p) mod n` of `src`, column `q` pairing with `(n − q) mod n`.
pub fn mirror_filter_scalar<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    src: &[Complex<T>],
    dst: &mut [Complex<T>],
    n: usize,
) {
    check_mirror_shapes(a, b, src, dst, n);
    for (p, d) in dst.chunks_exact_mut(n).enumerate() {
        let pm = (n - p) % n;
        let (z, m) = (&src[p * n..p * n + n], &src[pm * n..pm * n + n]);
        mirror_cells(&a[p * n..], &b[p * n..], z, m, d, 0..n);
    }
}

/// The scalar reference of [`Kernels::transpose_in_place`]: swaps across the diagonal.
pub fn transpose_in_place_scalar<T>(z: &mut [Complex<T>], n: usize) {
    assert!(z.len() == n * n, "transpose: not n×n");
    for i in 0..n {
        for j in i + 1..n {
            z.swap(i * n + j, j * n + i);
        }
    }
}

/// Where the mirror of cell `(p, q)` (row `p ≤ n/2`) of an `n × n` spectrum in mirror order is
/// stored ([`crate::fft::RowOrder::Mirror`]): position `(n − q) mod n` of the same row for the
/// self-mirror rows `0` and `n/2`, position `q` of row `n − p` for the others.
#[inline(always)]
fn mirror_in_mirror_order(p: usize, q: usize, n: usize) -> usize {
    let pm = (n - p) % n;
    if pm == p {
        p * n + (n - q) % n
    } else {
        pm * n + q
    }
}

/// The scalar reference of [`Kernels::mirror_filter_in_place`]: each cell with its mirror
/// ([`in_place_pair`]), every pair once.
pub fn mirror_filter_in_place_scalar<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    z: &mut [Complex<T>],
    n: usize,
) {
    check_in_place_shapes(a, b, z, n);
    for p in 0..=n / 2 {
        let pm = (n - p) % n;
        let columns = if p == pm { 0..n / 2 + 1 } else { 0..n };
        for q in columns {
            in_place_pair(a, b, z, n, p, q);
        }
    }
}

/// The scalar reference of [`Kernels::mirror_filter_half`]: row `p` of `dst` from row `p` of
/// `src` and the mirror cells ([`mirror_in_mirror_order`]).
pub fn mirror_filter_half_scalar<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    src: &[Complex<T>],
    dst: &mut [Complex<T>],
    n: usize,
) {
    check_half_shapes(a, b, src, dst, n);
    for (k, d) in dst.iter_mut().enumerate() {
        let m = mirror_in_mirror_order(k / n, k % n, n);
        *d = mirror_cell(a[k], b[k], src[k], src[m]);
    }
}

fn check_half_shapes<T>(a: &[T], b: &[T], src: &[T], dst: &[T], n: usize) {
    check_mirror_shapes(a, b, src, dst, n);
    assert!(
        dst.len() <= (n / 2 + 1) * n,
        "mirror filter: past the half plane"
    );
}

/// Cell `(p, q)` (`p ≤ n/2`) of the in-place mirror filter on a spectrum in mirror order and its
/// mirror ([`mirror_in_mirror_order`]), both from the values before (the cell of
/// [`mirror_cells`], the same operations).
#[inline(always)]
fn in_place_pair<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    z: &mut [Complex<T>],
    n: usize,
    p: usize,
    q: usize,
) {
    let (k, km) = (p * n + q, mirror_in_mirror_order(p, q, n));
    let (x, y) = (z[k], z[km]);
    let (at_k, at_km) = pair_values(a, b, k, km, x, y);
    z[k] = at_k;
    if km != k {
        z[km] = at_km;
    }
}

/// The filtered values at `k` (value `x`) and at its mirror `km` (value `y`).
#[inline(always)]
fn pair_values<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    k: usize,
    km: usize,
    x: Complex<T>,
    y: Complex<T>,
) -> (Complex<T>, Complex<T>) {
    (
        mirror_cell(a[k], b[k], x, y),
        mirror_cell(a[km], b[km], y, x),
    )
}

fn check_in_place_shapes<T>(a: &[T], b: &[T], z: &[T], n: usize) {
    assert!(
        z.len() == n * n && a.len() == n * n && b.len() == n * n,
        "mirror filter in place: shapes"
    );
}

fn check_mirror_shapes<T>(a: &[T], b: &[T], src: &[T], dst: &[T], n: usize) {
    assert!(
        src.len() == n * n && dst.len() == a.len() && a.len() == b.len() && a.len() <= n * n,
        "mirror filter: shapes"
    );
    assert!(dst.len().is_multiple_of(n), "mirror filter: partial row");
}

/// Columns `qs` of one row: `d[q] = a[q]·z[q] + b[q]·conj(m[(n − q) mod n])`, with num-complex's
/// operations of `a * z + b * w.conj()`.
#[inline(always)]
fn mirror_cells<T: Float>(
    a: &[Complex<T>],
    b: &[Complex<T>],
    z: &[Complex<T>],
    m: &[Complex<T>],
    d: &mut [Complex<T>],
    qs: std::ops::Range<usize>,
) {
    let n = z.len();
    for q in qs {
        d[q] = mirror_cell(a[q], b[q], z[q], m[(n - q) % n]);
    }
}

/// One cell of the mirror filter, `a·z + b·conj(w)` with `w` the mirror cell's value (the scalar
/// order of operations every kernel reproduces).
#[inline(always)]
fn mirror_cell<T: Float>(a: Complex<T>, b: Complex<T>, z: Complex<T>, w: Complex<T>) -> Complex<T> {
    let (wr, wi) = (w.re, -w.im);
    Complex::new(
        (a.re * z.re - a.im * z.im) + (b.re * wr - b.im * wi),
        (a.re * z.im + a.im * z.re) + (b.re * wi + b.im * wr),
    )
}

/// `Kernels` for one precision: the AVX kernel where the CPU has AVX, else the scalar reference.
macro_rules! impl_kernels {
    ($t:ty, $avx:ident, $in_place:ident, $half:ident, $pairs:ident, $pairs_feature:tt, $transpose_in_place:ident,
     $transpose_block:expr $(, $extra:item)*) => {
        impl Kernels for $t {
            $($extra)*

            fn transpose_in_place(z: &mut [Complex<$t>], n: usize) {
                assert!(z.len() == n * n, "transpose: not n×n");
                #[cfg(target_arch = "x86_64")]
                if n.is_multiple_of($transpose_block) && std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX (checked just above); n × n, n a multiple of the
                    // kernel's block.
                    return unsafe { x86::$transpose_in_place(z, n) };
                }
                transpose_in_place_scalar(z, n);
            }

            fn pack_row_pairs(
                half: &[Complex<$t>],
                h: usize,
                start: usize,
                pairs: &mut [Complex<$t>],
            ) {
                check_pair_shapes(half.len(), h, start, pairs.len());
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!($pairs_feature) {
                    // SAFETY: the CPU has the kernel's feature (checked just above); the shapes
                    // are checked.
                    return unsafe { x86::$pairs(half, h, start, pairs) };
                }
                avx2(
                    #[inline(always)]
                    || pack_row_pairs_scalar(half, h, start, pairs),
                );
            }

            fn mirror_filter(
                a: &[Complex<$t>],
                b: &[Complex<$t>],
                src: &[Complex<$t>],
                dst: &mut [Complex<$t>],
                n: usize,
            ) {
                check_mirror_shapes(a, b, src, dst, n);
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX (checked just above); the shapes are checked.
                    return unsafe { x86::$avx(a, b, src, dst, n) };
                }
                mirror_filter_scalar(a, b, src, dst, n);
            }

            fn mirror_filter_half(
                a: &[Complex<$t>],
                b: &[Complex<$t>],
                src: &[Complex<$t>],
                dst: &mut [Complex<$t>],
                n: usize,
            ) {
                check_half_shapes(a, b, src, dst, n);
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX (checked just above); the shapes are checked.
                    return unsafe { x86::$half(a, b, src, dst, n) };
                }
                mirror_filter_half_scalar(a, b, src, dst, n);
            }

            fn mirror_filter_in_place(
                a: &[Complex<$t>],
                b: &[Complex<$t>],
                z: &mut [Complex<$t>],
                n: usize,
                a_real: Option<&[Complex<$t>]>,
            ) {
                check_in_place_shapes(a, b, z, n);
                assert!(a_real.is_none_or(|d| d.len() == n * n), "mirror filter: a_real shape");
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX (checked just above); the shapes are checked.
                    return unsafe { x86::$in_place(a, b, z, n, a_real) };
                }
                mirror_filter_in_place_scalar(a, b, z, n);
            }
        }
    };
}

impl_kernels!(
    f32,
    mirror_filter_f32,
    mirror_filter_in_place_f32,
    mirror_filter_half_f32,
    pack_row_pairs_f32,
    "avx",
    transpose_in_place_f32,
    4,
    fn transpose(src: &[Complex<f32>], dst: &mut [Complex<f32>], n: usize) {
        assert!(
            src.len() == n * n && dst.len() == n * n,
            "transpose: not n×n"
        );
        #[cfg(target_arch = "x86_64")]
        if n.is_multiple_of(4) && std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above); n × n arrays, n a multiple of 4.
            return unsafe { x86::transpose_f32(src, dst, n) };
        }
        ::transpose::transpose(src, dst, n, n);
    }
);
impl_kernels!(
    f64,
    mirror_filter_f64,
    mirror_filter_in_place_f64,
    mirror_filter_half_f64,
    pack_row_pairs_f64,
    "avx2",
    transpose_in_place_f64,
    2
);

/// The AVX mirror filter: `L` complex numbers per 256-bit vector (4 in f32, 2 in f64); column 0
/// (and rows shorter than a vector) go through [`mirror_cells`], and the last vector of a row
/// overlaps the one before it instead of leaving a scalar tail (measured 2–3 % of the f32
/// Gerchberg-2 frame). Per vector of columns
/// `q..q+L`: `z·a = addsub(z·re(a), swap(z)·im(a))`, `w` the mirror columns `n−q−L+1..=n−q`
/// loaded and reversed, `conj(w)·b` likewise, then one sum — the scalar order of operations.
/// Rows `p` and `n − p` are filtered together when both are wanted (each block read serves both).
/// On spectra in mirror order (the in-place and half-plane kernels) the rows `0 < p < n/2` read
/// their mirror cells at the same positions of row `n − p`: no reversal and no scalar column 0.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{mirror_cells, pair_cells};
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
    pub(super) unsafe fn pack_row_pairs_f32(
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
    pub(super) unsafe fn pack_row_pairs_f64(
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

    /// The transpose of square complex f32 arrays in 4 × 4 blocks: a complex f32 moved as the 64
    /// bits of an f64 (no arithmetic, so the same bits), four rows of a block loaded, exchanged
    /// in registers and stored as four rows of the transposed block; for the 48² spectra of the
    /// 40 × 40 frame (measured faster in the frame than the `transpose` crate's loop, in f32 only).
    ///
    /// # Safety
    /// The CPU must have AVX; `src` and `dst` `n × n` with `n` a multiple of 4.
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn transpose_f32(src: &[Complex<f32>], dst: &mut [Complex<f32>], n: usize) {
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
    pub(super) unsafe fn transpose_in_place_f32(z: &mut [Complex<f32>], n: usize) {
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
    pub(super) unsafe fn transpose_in_place_f64(z: &mut [Complex<f64>], n: usize) {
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
                        super::in_place_pair(a, b, z, n, p, 0);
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
                                    super::in_place_pair(a, b, z, n, p, c);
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled<T: Float>(len: usize, seed: usize) -> Vec<Complex<T>> {
        (0..len)
            .map(|k| {
                let x = ((k * 7919 + seed * 104729) % 1009) as f64 / 1009.0 - 0.5;
                let y = ((k * 6007 + seed * 3571) % 997) as f64 / 997.0 - 0.5;
                Complex::new(T::from(x).unwrap(), T::from(y).unwrap())
            })
            .collect()
    }

    /// Every number's bits (the f32 ones widened exactly).
    fn bits<T: Float>(v: &[Complex<T>]) -> Vec<(u64, u64)> {
        v.iter()
            .map(|c| {
                (
                    c.re.to_f64().unwrap().to_bits(),
                    c.im.to_f64().unwrap().to_bits(),
                )
            })
            .collect()
    }

    fn same_bits<T: Kernels>(n: usize, rows: usize) {
        let (a, b, src) = (
            filled::<T>(rows * n, 1),
            filled::<T>(rows * n, 2),
            filled::<T>(n * n, 3),
        );
        let z = Complex::new(T::zero(), T::zero());
        let (mut fast, mut reference) = (vec![z; rows * n], vec![z; rows * n]);
        T::mirror_filter(&a, &b, &src, &mut fast, n);
        mirror_filter_scalar(&a, &b, &src, &mut reference, n);
        assert_eq!(bits(&fast), bits(&reference), "n = {n}, rows = {rows}");
    }

    /// `v` (`n × n`) with its rows past `n/2` reversed as in mirror order (its own inverse).
    fn in_mirror_order<T: Copy>(v: &[T], n: usize) -> Vec<T> {
        (0..n * n)
            .map(|k| v[crate::fft::mirror_order_position(k, n)])
            .collect()
    }

    #[test]
    fn the_mirror_filter_in_place_gives_the_out_of_place_bits() {
        // The in-place kernels on a spectrum and coefficients in mirror order, put back in
        // natural order, against the natural out-of-place reference.
        fn same<T: Kernels>(n: usize, real: bool) {
            let mut a = filled::<T>(n * n, 4);
            let (b, src) = (filled::<T>(n * n, 5), filled::<T>(n * n, 6));
            if real {
                // Real off the Nyquist lines, as the real Gerchberg projector's A.
                for (k, a) in a.iter_mut().enumerate() {
                    if !crate::fft::on_nyquist_line(k, n) {
                        a.im = T::zero();
                    }
                }
            }
            let dup: Vec<_> = a.iter().map(|a| Complex::new(a.re, a.re)).collect();
            let mut reference = vec![Complex::new(T::zero(), T::zero()); n * n];
            mirror_filter_scalar(&a, &b, &src, &mut reference, n);
            let (a, b, dup) = (
                in_mirror_order(&a, n),
                in_mirror_order(&b, n),
                in_mirror_order(&dup, n),
            );
            let a_real = real.then_some(&dup[..]);
            let (mut fast, mut scalar) = (in_mirror_order(&src, n), in_mirror_order(&src, n));
            T::mirror_filter_in_place(&a, &b, &mut fast, n, a_real);
            mirror_filter_in_place_scalar(&a, &b, &mut scalar, n);
            let (fast, scalar) = (in_mirror_order(&fast, n), in_mirror_order(&scalar, n));
            assert_eq!(
                bits(&fast),
                bits(&reference),
                "vector, n = {n}, real {real}"
            );
            assert_eq!(bits(&scalar), bits(&reference), "scalar, n = {n}");
        }
        // Below, at and above the vector threshold (2L), tails of every length, the bench sizes.
        for n in [2, 4, 6, 8, 10, 12, 14, 16, 18, 22, 46, 48, 50, 86, 88, 90] {
            for real in [false, true] {
                same::<f32>(n, real);
                same::<f64>(n, real);
            }
        }
    }

    #[test]
    fn the_vector_mirror_filter_gives_the_scalar_bits() {
        // Full vectors, vectors with a tail, rows too short for a vector, the half plane.
        for n in [2, 4, 6, 10, 48, 88] {
            for rows in [n, n / 2 + 1] {
                same_bits::<f32>(n, rows);
                same_bits::<f64>(n, rows);
            }
        }
    }

    #[test]
    fn the_half_plane_filter_of_mirror_order_gives_the_natural_bits() {
        fn same<T: Kernels>(n: usize, rows: usize) {
            let (a, b, src) = (
                filled::<T>(rows * n, 8),
                filled::<T>(rows * n, 9),
                filled::<T>(n * n, 10),
            );
            let z = Complex::new(T::zero(), T::zero());
            let (mut reference, mut fast, mut scalar) =
                (vec![z; rows * n], vec![z; rows * n], vec![z; rows * n]);
            mirror_filter_scalar(&a, &b, &src, &mut reference, n);
            let mirrored = in_mirror_order(&src, n);
            T::mirror_filter_half(&a, &b, &mirrored, &mut fast, n);
            mirror_filter_half_scalar(&a, &b, &mirrored, &mut scalar, n);
            assert_eq!(bits(&fast), bits(&reference), "vector, n {n} rows {rows}");
            assert_eq!(bits(&scalar), bits(&reference), "scalar, n {n} rows {rows}");
        }
        // Shorter than a vector, tails of every length, the bench sizes; the half plane and less.
        for n in [2, 4, 6, 8, 10, 14, 48, 88, 90] {
            for rows in [1, n / 2, n / 2 + 1] {
                same::<f32>(n, rows);
                same::<f64>(n, rows);
            }
        }
    }

    #[test]
    fn the_vector_row_pairs_give_the_scalar_bits() {
        fn same<T: Kernels>(n: usize, start: usize, rows: usize) {
            let h = n / 2 + 1;
            let half = filled::<T>(h * n, 5);
            let n_pairs = rows.div_ceil(2);
            let z = Complex::new(T::zero(), T::zero());
            let (mut fast, mut reference) = (vec![z; n_pairs * n], vec![z; n_pairs * n]);
            T::pack_row_pairs(&half, h, start, &mut fast);
            pack_row_pairs_scalar(&half, h, start, &mut reference);
            assert_eq!(
                bits(&fast),
                bits(&reference),
                "n {n} start {start} rows {rows}"
            );
        }
        // Even and odd row counts (the last pair of an odd count has one row), any start.
        for n in [2usize, 4, 6, 10, 48, 88] {
            for start in [0, 1, 3] {
                for rows in 1..=n.saturating_sub(start) {
                    same::<f32>(n, start, rows);
                    same::<f64>(n, start, rows);
                }
            }
        }
    }

    #[test]
    fn the_transpose_in_place_equals_the_out_of_place_one() {
        fn same<T: Kernels>(n: usize) {
            let src = filled::<T>(n * n, 7);
            let mut reference = vec![Complex::new(T::zero(), T::zero()); n * n];
            for i in 0..n {
                for j in 0..n {
                    reference[j * n + i] = src[i * n + j];
                }
            }
            let mut z = src.clone();
            T::transpose_in_place(&mut z, n);
            assert!(z == reference, "n = {n}");
        }
        for n in [1, 2, 3, 4, 6, 8, 10, 46, 48, 86, 88, 90] {
            same::<f32>(n);
            same::<f64>(n);
        }
    }

    #[test]
    fn the_vector_transpose_moves_every_bit() {
        for n in [4usize, 8, 48, 6, 10] {
            let src = filled::<f32>(n * n, 7);
            let z = Complex::new(0.0f32, 0.0);
            let mut dst = vec![z; n * n];
            f32::transpose(&src, &mut dst, n);
            for (i, j) in (0..n).flat_map(|i| (0..n).map(move |j| (i, j))) {
                let (a, b) = (src[i * n + j], dst[j * n + i]);
                assert_eq!(
                    (a.re.to_bits(), a.im.to_bits()),
                    (b.re.to_bits(), b.im.to_bits())
                );
            }
        }
    }
}
