//! Spectra of real pairs packed as one complex signal `z = x + i y`: the packing itself and the
//! mirror filter `z[k] ← a[k]·z[k] + b[k]·conj(z[−k])` that acts on both at once (the final filter
//! and the real Gerchberg iterate use it).

use crate::aligned::AlignedVec;
use crate::fft::{Real, mirror_order_position, on_nyquist_line};
use num_complex::Complex;

/// A mirror filter `z[k] ← a[k]·z[k] + b[k]·conj(z[−k])` on an `n × n` spectrum (either layout:
/// the mirror of `(p, q)` is `((n − p) mod n, (n − q) mod n)` in both), on all `n` rows or on the
/// first `rows` only (the half plane of a Hermitian result); the loop is
/// [`crate::simd::Kernels::mirror_filter`]. A whole-plane filter built by [`Self::in_mirror_order`]
/// acts in place on transposed spectra in mirror order ([`crate::fft::RowOrder::Mirror`]).
#[derive(Clone)]
pub struct MirrorFilter<T: Real = f64> {
    n: usize,
    a: AlignedVec<Complex<T>>,
    b: AlignedVec<Complex<T>>,
    /// `(Re a, Re a)` per cell when the filter is the whole plane and `a` is real off the Nyquist
    /// row and column (the real Gerchberg projector): the in-place kernel's one-product path.
    a_real: Option<AlignedVec<Complex<T>>>,
    /// Coefficients stored in mirror order (rows past `n/2` reversed): the in-place filter.
    mirror_order: bool,
}

impl<T: Real> MirrorFilter<T> {
    /// `a` and `b` hold the coefficients of the first `a.len() / n` rows (`n` rows: the whole plane).
    pub fn new(a: &[Complex<T>], b: &[Complex<T>], n: usize) -> Self {
        assert!(a.len() == b.len() && a.len().is_multiple_of(n) && a.len() <= n * n);
        let real_off_nyquist = a.len() == n * n
            && n.is_multiple_of(2)
            && a.iter()
                .enumerate()
                .all(|(k, a)| on_nyquist_line(k, n) || a.im == T::zero());
        let a_real = real_off_nyquist.then(|| {
            let dup: Vec<_> = a.iter().map(|a| Complex::new(a.re, a.re)).collect();
            AlignedVec::from_slice(&dup)
        });
        Self {
            n,
            a: AlignedVec::from_slice(a),
            b: AlignedVec::from_slice(b),
            a_real,
            mirror_order: false,
        }
    }

    /// A whole-plane filter (coefficients `a`, `b` in the transposed layout, natural order) for
    /// [`Self::apply_in_place`] on spectra in mirror order: its coefficients stored in that order.
    pub fn in_mirror_order(a: &[Complex<T>], b: &[Complex<T>], n: usize) -> Self {
        assert!(a.len() == n * n, "in mirror order: a whole plane");
        let natural = Self::new(a, b, n);
        let reorder = |v: &AlignedVec<Complex<T>>| {
            let mirrored: Vec<_> = (0..n * n).map(|k| v[mirror_order_position(k, n)]).collect();
            AlignedVec::from_slice(&mirrored)
        };
        Self {
            n,
            a: reorder(&natural.a),
            b: reorder(&natural.b),
            a_real: natural.a_real.as_ref().map(reorder),
            mirror_order: true,
        }
    }

    /// `dst = a·src + b·conj(src(−k))` on the filter's rows (out of place: no copy of the mirror
    /// rows needed); `src` is the whole `n × n` spectrum, `dst` the filter's rows.
    pub fn apply(&self, src: &[Complex<T>], dst: &mut [Complex<T>]) {
        assert!(!self.mirror_order, "mirror filter: built for mirror order");
        T::mirror_filter(&self.a, &self.b, src, dst, self.n);
    }

    /// [`Self::apply`] of a filter of at most the half plane (rows `q ≤ n/2`) to a transposed
    /// spectrum `src` in mirror order ([`crate::fft::RowOrder::Mirror`]).
    pub fn apply_from_mirror_order(&self, src: &[Complex<T>], dst: &mut [Complex<T>]) {
        assert!(
            !self.mirror_order,
            "mirror filter: the half plane is in natural order"
        );
        T::mirror_filter_half(&self.a, &self.b, src, dst, self.n);
    }

    /// Whether `a` is real off the Nyquist lines (the in-place kernel's one-product path).
    pub fn has_real_a(&self) -> bool {
        self.a_real.is_some()
    }

    /// [`Self::apply`] of a whole-plane filter in place, on a transposed spectrum in mirror order
    /// (the filter built by [`Self::in_mirror_order`]).
    pub fn apply_in_place(&self, z: &mut [Complex<T>]) {
        assert!(
            self.mirror_order,
            "mirror filter in place: spectra in mirror order"
        );
        T::mirror_filter_in_place(&self.a, &self.b, z, self.n, self.a_real.as_deref());
    }
}

/// `z[k] = x[k] + i·y[k]`.
#[inline(always)]
pub fn pack<T: Real>(x: &[T], y: &[T], z: &mut [Complex<T>]) {
    for ((z, &x), &y) in z.iter_mut().zip(x).zip(y) {
        *z = Complex::new(x, y);
    }
}
