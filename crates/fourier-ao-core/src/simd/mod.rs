//! Runtime CPU dispatch for the hot element-wise loops: [`avx2`] runs a closure inside a function
//! compiled with AVX2 when the CPU has it, so the loops it inlines are vectorised 4 (f64) or 8
//! (f32) wide instead of SSE2's 2 or 4. Rust never fuses a multiply and an add, so both paths give
//! bit-identical results (tested where it matters).
//!
//! One file per kernel family, each beside its scalar reference: `pairs` (the half-plane
//! inverse's row pairs), `transpose`, `mirror` (the Gerchberg mirror filter's references and cell
//! formulas) with `mirror_avx` (its vector kernels); this file holds the dispatch and the
//! [`Kernels`] trait that picks a kernel per precision.

mod mirror;
#[cfg(target_arch = "x86_64")]
mod mirror_avx;
mod pairs;
mod transpose;

use mirror::{check_half_shapes, check_in_place_shapes, check_mirror_shapes};
pub use mirror::{mirror_filter_half_scalar, mirror_filter_in_place_scalar, mirror_filter_scalar};
use pairs::check_pair_shapes;
pub use pairs::pack_row_pairs_scalar;
pub use transpose::transpose_in_place_scalar;

/// The vector kernels of every family, under one name for the dispatch below.
#[cfg(target_arch = "x86_64")]
mod x86 {
    pub(super) use super::mirror_avx::*;
    pub(super) use super::pairs::x86::*;
    pub(super) use super::transpose::x86::*;
}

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

#[cfg(test)]
mod tests;
