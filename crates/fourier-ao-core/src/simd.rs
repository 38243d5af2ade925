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
        let (a, b, z, w) = (a[q], b[q], z[q], m[(n - q) % n]);
        let (wr, wi) = (w.re, -w.im);
        d[q] = Complex::new(
            (a.re * z.re - a.im * z.im) + (b.re * wr - b.im * wi),
            (a.re * z.im + a.im * z.re) + (b.re * wi + b.im * wr),
        );
    }
}

/// `Kernels` for one precision: the AVX kernel where the CPU has AVX, else the scalar reference.
macro_rules! impl_kernels {
    ($t:ty, $avx:ident) => {
        impl Kernels for $t {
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
        }
    };
}

impl_kernels!(f32, mirror_filter_f32);
impl_kernels!(f64, mirror_filter_f64);

/// The AVX mirror filter: `L` complex numbers per 256-bit vector (4 in f32, 2 in f64); column 0
/// and the columns past the last full vector go through [`mirror_cells`]. Per vector of columns
/// `q..q+L`: `z·a = addsub(z·re(a), swap(z)·im(a))`, `w` the mirror columns `n−q−L+1..=n−q`
/// loaded and reversed, `conj(w)·b` likewise, then one sum — the scalar order of operations.
/// Rows `p` and `n − p` are filtered together when both are wanted (each block read serves both).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::mirror_cells;
    use num_complex::Complex;
    use std::arch::x86_64::*;

    macro_rules! mirror_filter_avx {
        ($name:ident, $t:ty, $lanes:expr, $v:ty, $load:ident, $store:ident, $mul:ident,
         $addsub:ident, $add:ident, $xor:ident, $dup_re:expr, $dup_im:expr, $swap:expr,
         $reverse:expr, $conj_mask:expr) => {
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
                let conj: $v = $conj_mask;
                // a·z + b·conj(w) for L columns, w given in ascending mirror order (reversed here).
                let cells = |av: $v, bv: $v, zv: $v, w_ascending: $v| {
                    let u = $xor($reverse(w_ascending), conj);
                    let za = $addsub($mul(zv, $dup_re(av)), $mul($swap(zv), $dup_im(av)));
                    let ub = $addsub($mul(u, $dup_re(bv)), $mul($swap(u), $dup_im(bv)));
                    $add(za, ub)
                };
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
                        let mut q = 1;
                        while q + L <= n {
                            let r = n - q - L + 1;
                            // SAFETY: q + L ≤ n and r ≥ 1 keep every block inside its row of n
                            // complex (2 scalars each); rows p ≠ pm of dst do not overlap.
                            unsafe {
                                let (x, y) = ($load(zp.add(2 * q)), $load(zm.add(2 * r)));
                                let fp = cells($load(ap.add(2 * q)), $load(bp.add(2 * q)), x, y);
                                let fm = cells($load(am.add(2 * r)), $load(bm.add(2 * r)), y, x);
                                $store(dp.add(2 * q), fp);
                                $store(dm.add(2 * r), fm);
                            }
                            q += L;
                        }
                        mirror_cells(&a[p * n..], &b[p * n..], &src[p * n..p * n + n],
                            &src[pm * n..pm * n + n], &mut dst[p * n..p * n + n], q..n);
                        mirror_cells(&a[pm * n..], &b[pm * n..], &src[pm * n..pm * n + n],
                            &src[p * n..p * n + n], &mut dst[pm * n..pm * n + n], 1..n - q + 1);
                        continue;
                    }
                    let dp = dst[p * n..].as_mut_ptr() as *mut $t;
                    let mut q = 1;
                    while q + L <= n {
                        // SAFETY: q + L ≤ n and n − q − L + 1 ≥ 1 keep every load and the store
                        // inside rows of n complex; unaligned loads and stores.
                        unsafe {
                            let w = $load(zm.add(2 * (n - q - L + 1)));
                            let f = cells($load(ap.add(2 * q)), $load(bp.add(2 * q)),
                                $load(zp.add(2 * q)), w);
                            $store(dp.add(2 * q), f);
                        }
                        q += L;
                    }
                    mirror_cells(&a[p * n..], &b[p * n..], &src[p * n..p * n + n],
                        &src[pm * n..pm * n + n], &mut dst[p * n..p * n + n], q..n);
                }
            }
        };
    }

    mirror_filter_avx!(
        mirror_filter_f32,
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
        let bits = |v: &[Complex<T>]| -> Vec<(u64, u64)> {
            v.iter()
                .map(|c| {
                    (
                        c.re.to_f64().unwrap().to_bits(),
                        c.im.to_f64().unwrap().to_bits(),
                    )
                })
                .collect()
        };
        assert_eq!(bits(&fast), bits(&reference), "n = {n}, rows = {rows}");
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
}
