//! Spectra of real pairs packed as one complex signal `z = x + i y`: the packing itself and the
//! mirror filter `z[k] ← a[k]·z[k] + b[k]·conj(z[−k])` that acts on both at once (the final filter
//! and the real Gerchberg iterate use it).

use crate::fft::Real;
use num_complex::Complex;

/// A mirror filter `z[k] ← a[k]·z[k] + b[k]·conj(z[−k])` on an `n × n` spectrum (either layout:
/// the mirror of `(p, q)` is `((n − p) mod n, (n − q) mod n)` in both), on all `n` rows or on the
/// first `rows` only (the half plane of a Hermitian result). The coefficients are kept as separate
/// real and imaginary arrays so that only the data needs de-interleaving in the vectorised loop.
#[derive(Clone)]
pub struct MirrorFilter<T: Real = f64> {
    n: usize,
    a_re: Vec<T>,
    a_im: Vec<T>,
    b_re: Vec<T>,
    b_im: Vec<T>,
}

impl<T: Real> MirrorFilter<T> {
    /// `a` and `b` hold the coefficients of the first `a.len() / n` rows (`n` rows: the whole plane).
    pub fn new(a: &[Complex<T>], b: &[Complex<T>], n: usize) -> Self {
        assert!(a.len() == b.len() && a.len().is_multiple_of(n) && a.len() <= n * n);
        Self {
            n,
            a_re: a.iter().map(|z| z.re).collect(),
            a_im: a.iter().map(|z| z.im).collect(),
            b_re: b.iter().map(|z| z.re).collect(),
            b_im: b.iter().map(|z| z.im).collect(),
        }
    }

    /// `dst = a·src + b·conj(src(−k))` on the filter's rows (out of place: no copy of the mirror
    /// rows needed); `src` is the whole `n × n` spectrum, `dst` the filter's rows.
    pub fn apply(&self, src: &[Complex<T>], dst: &mut [Complex<T>]) {
        let n = self.n;
        assert!(src.len() == n * n && dst.len() == self.a_re.len());
        crate::simd::avx2(
            #[inline(always)]
            || {
                for (p, d) in dst.chunks_exact_mut(n).enumerate() {
                    self.row(src, p, d);
                }
            },
        );
    }

    /// Row `p` of [`Self::apply`] into `d` (`n` long).
    #[inline(always)]
    fn row(&self, src: &[Complex<T>], p: usize, d: &mut [Complex<T>]) {
        let n = self.n;
        let pm = (n - p) % n;
        let (z, m) = (&src[p * n..p * n + n], &src[pm * n..pm * n + n]);
        let r = p * n..(p + 1) * n;
        let (ar, ai) = (&self.a_re[r.clone()], &self.a_im[r.clone()]);
        let (br, bi) = (&self.b_re[r.clone()], &self.b_im[r]);
        // Column 0 is its own mirror column; columns 1.. pair with n − q.
        let one = |k: usize, z: Complex<T>, w: Complex<T>| {
            // (a·z) + (b·conj w), the operations of num-complex's `a * z + b * w.conj()`.
            let (wr, wi) = (w.re, -w.im);
            let re = (ar[k] * z.re - ai[k] * z.im) + (br[k] * wr - bi[k] * wi);
            let im = (ar[k] * z.im + ai[k] * z.re) + (br[k] * wi + bi[k] * wr);
            Complex::new(re, im)
        };
        assert!(z.len() == n && m.len() == n && d.len() == n && ar.len() == n);
        assert!(ai.len() == n && br.len() == n && bi.len() == n);
        // The mirror row, reversed, into d first: then both inputs are contiguous.
        d[0] = m[0];
        for (o, v) in d[1..].iter_mut().zip(m[1..].iter().rev()) {
            *o = *v;
        }
        for q in 0..n {
            d[q] = one(q, z[q], d[q]);
        }
    }
}

/// `z[k] = x[k] + i·y[k]`.
#[inline(always)]
pub fn pack<T: Real>(x: &[T], y: &[T], z: &mut [Complex<T>]) {
    for ((z, &x), &y) in z.iter_mut().zip(x).zip(y) {
        *z = Complex::new(x, y);
    }
}
