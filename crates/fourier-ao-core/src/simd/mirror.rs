//! The mirror filter `a·z + b·conj z(−k)` of the Gerchberg iteration's spectra: its scalar
//! references (natural order out of place, mirror order in place and on the half plane) and the
//! cell formulas the AVX kernels (`mirror_avx`) reproduce bit for bit.

use num_complex::Complex;
use num_traits::Float;

/// The scalar reference of [`Kernels::mirror_filter`](super::Kernels::mirror_filter): row `p` of `dst` from rows `p` and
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

/// Where the mirror of cell `(p, q)` (row `p ≤ n/2`) of an `n × n` spectrum in mirror order is
/// stored ([`crate::fft::RowOrder::Mirror`]): position `(n − q) mod n` of the same row for the
/// self-mirror rows `0` and `n/2`, position `q` of row `n − p` for the others.
#[inline(always)]
pub(super) fn mirror_in_mirror_order(p: usize, q: usize, n: usize) -> usize {
    let pm = (n - p) % n;
    if pm == p {
        p * n + (n - q) % n
    } else {
        pm * n + q
    }
}

/// The scalar reference of [`Kernels::mirror_filter_in_place`](super::Kernels::mirror_filter_in_place): each cell with its mirror
/// (`in_place_pair`), every pair once.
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

/// The scalar reference of [`Kernels::mirror_filter_half`](super::Kernels::mirror_filter_half): row `p` of `dst` from row `p` of
/// `src` and the mirror cells (`mirror_in_mirror_order`).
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

pub(super) fn check_half_shapes<T>(a: &[T], b: &[T], src: &[T], dst: &[T], n: usize) {
    check_mirror_shapes(a, b, src, dst, n);
    assert!(
        dst.len() <= (n / 2 + 1) * n,
        "mirror filter: past the half plane"
    );
}

/// Cell `(p, q)` (`p ≤ n/2`) of the in-place mirror filter on a spectrum in mirror order and its
/// mirror (`mirror_in_mirror_order`), both from the values before (the cell of
/// [`mirror_cells`], the same operations).
#[inline(always)]
pub(super) fn in_place_pair<T: Float>(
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
pub(super) fn pair_values<T: Float>(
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

pub(super) fn check_in_place_shapes<T>(a: &[T], b: &[T], z: &[T], n: usize) {
    assert!(
        z.len() == n * n && a.len() == n * n && b.len() == n * n,
        "mirror filter in place: shapes"
    );
}

pub(super) fn check_mirror_shapes<T>(a: &[T], b: &[T], src: &[T], dst: &[T], n: usize) {
    assert!(
        src.len() == n * n && dst.len() == a.len() && a.len() == b.len() && a.len() <= n * n,
        "mirror filter: shapes"
    );
    assert!(dst.len().is_multiple_of(n), "mirror filter: partial row");
}

/// Columns `qs` of one row: `d[q] = a[q]·z[q] + b[q]·conj(m[(n − q) mod n])`, with num-complex's
/// operations of `a * z + b * w.conj()`.
#[inline(always)]
pub(super) fn mirror_cells<T: Float>(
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
pub(super) fn mirror_cell<T: Float>(
    a: Complex<T>,
    b: Complex<T>,
    z: Complex<T>,
    w: Complex<T>,
) -> Complex<T> {
    let (wr, wi) = (w.re, -w.im);
    Complex::new(
        (a.re * z.re - a.im * z.im) + (b.re * wr - b.im * wi),
        (a.re * z.im + a.im * z.re) + (b.re * wi + b.im * wr),
    )
}
