//! Slope extension outside the pupil (paper §3.2–3.3) and the periodic condition (Eq. 5).
//!
//! All functions work in place on `N × N` row-major slope arrays (radians across `d`) whose values
//! outside the valid-lenslet mask `mask` (also `N × N`) are zero on entry. Measured slopes inside
//! the mask are never changed.

use super::filters::ForwardModel;
use crate::fft::{Fft2, Fft2Scratch, Real, real, transposed_index};
use num_complex::Complex;

/// How the slopes are extended before the final reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case", tag = "method")]
pub enum Extension {
    /// Zero padding only.
    None,
    /// Poyneer 2002 extension method ("Hudgin extension"): x slopes repeated up/down their column,
    /// y slopes left/right along their row.
    Hudgin,
    /// Poyneer & Véran 2005 edge correction: one pseudo-slope `−½ Σ` on each side of each row of
    /// `s_x` and each column of `s_y`.
    Edge,
    /// The paper's modified Gerchberg routine (Algorithm 1) with `iterations` iterations.
    Gerchberg { iterations: usize },
}

impl Extension {
    pub fn name(&self) -> &'static str {
        match self {
            Extension::None => "none",
            Extension::Hudgin => "hudgin",
            Extension::Edge => "edge",
            Extension::Gerchberg { .. } => "gerchberg",
        }
    }
}

/// First and last `true` index of an iterator of flags.
fn span(flags: impl Iterator<Item = bool>) -> Option<(usize, usize)> {
    let mut first = None;
    let mut last = 0;
    for (i, f) in flags.enumerate() {
        if f {
            first.get_or_insert(i);
            last = i;
        }
    }
    first.map(|f| (f, last))
}

/// Hudgin extension (Poyneer et al. 2002 "extension method"; OOMAO `'simple'`): for each column,
/// `s_x` above the first valid lenslet takes that lenslet's value and below the last, the last's;
/// for each row, `s_y` likewise to the left and right. Gaps inside the pupil are left alone.
pub fn hudgin_extension<T: Copy>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    for col in 0..n {
        if let Some((top, bot)) = span((0..n).map(|m| mask[m * n + col])) {
            let (a, b) = (sx[top * n + col], sx[bot * n + col]);
            (0..top).for_each(|m| sx[m * n + col] = a);
            (bot + 1..n).for_each(|m| sx[m * n + col] = b);
        }
    }
    for row in 0..n {
        if let Some((left, right)) = span((0..n).map(|q| mask[row * n + q])) {
            let (a, b) = (sy[row * n + left], sy[row * n + right]);
            (0..left).for_each(|q| sy[row * n + q] = a);
            (right + 1..n).for_each(|q| sy[row * n + q] = b);
        }
    }
}

/// Edge correction (Poyneer & Véran 2005): `t = −½ Σ_{valid in row} s_x` is written just left of
/// the first and just right of the last valid lenslet of the row; likewise `s_y` above/below each
/// column. Every row sum of `s_x` and column sum of `s_y` is then zero. Needs a window ≥ 1.
pub fn edge_correction<T: Real>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    for row in 0..n {
        if let Some((left, right)) = span((0..n).map(|q| mask[row * n + q])) {
            let t = -real::<T>(0.5)
                * (left..=right)
                    .filter(|&q| mask[row * n + q])
                    .fold(T::zero(), |acc, q| acc + sx[row * n + q]);
            sx[row * n + left - 1] = t;
            sx[row * n + right + 1] = t;
        }
    }
    for col in 0..n {
        if let Some((top, bot)) = span((0..n).map(|m| mask[m * n + col])) {
            let t = -real::<T>(0.5)
                * (top..=bot)
                    .filter(|&m| mask[m * n + col])
                    .fold(T::zero(), |acc, m| acc + sy[m * n + col]);
            sy[(top - 1) * n + col] = t;
            sy[(bot + 1) * n + col] = t;
        }
    }
}

/// Periodic condition (Eq. 5): `s_x(m, N) = −Σ_{n<N} s_x(m, n)` on the last column and
/// `s_y(N, n) = −Σ_{m<N} s_y(m, n)` on the last row, so every row of `s_x` and column of `s_y`
/// sums to zero. With a window ≥ 1 these cells are padding.
pub fn periodic_condition<T: Real>(sx: &mut [T], sy: &mut [T], n: usize) {
    for row in 0..n {
        let s = sx[row * n..row * n + n - 1]
            .iter()
            .fold(T::zero(), |acc, &v| acc + v);
        sx[row * n + n - 1] = -s;
    }
    for col in 0..n {
        let s = (0..n - 1).fold(T::zero(), |acc, m| acc + sy[m * n + col]);
        sy[(n - 1) * n + col] = -s;
    }
}

/// How the Gerchberg iterate is carried from one iteration to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GerchbergIterate {
    /// The authors' code: the complex result of the inverse FFT is kept (its imaginary part comes
    /// from the Nyquist lines, where `G̃` is not Hermitian). Two complex FFTs forward and two back
    /// per iteration. The default, and what the test vectors check.
    #[default]
    Complex,
    /// The paper's Algorithm 1 read literally (slopes are real): the real part is kept, so
    /// `s_x + i s_y` packs into one complex FFT each way — the paper's operation count
    /// `n_iter(2N log N + 3N)` (Eq. 8). Half the transforms; differs from `Complex` only through
    /// the Nyquist lines.
    Real,
}

/// Grid indices inside and outside a mask.
#[derive(Debug, Clone)]
pub struct MaskIndex {
    pub inside: Vec<usize>,
    pub outside: Vec<usize>,
}

impl MaskIndex {
    pub fn new(mask: &[bool]) -> Self {
        Self {
            inside: (0..mask.len()).filter(|&k| mask[k]).collect(),
            outside: (0..mask.len()).filter(|&k| !mask[k]).collect(),
        }
    }
}

/// Buffers of the Gerchberg routine: the two complex `N × N` iterates and their spectra
/// (transposed layout).
#[derive(Clone)]
pub struct GerchbergScratch<T: Real = f64> {
    pub ex: Vec<Complex<T>>,
    pub ey: Vec<Complex<T>>,
    tx: Vec<Complex<T>>,
    ty: Vec<Complex<T>>,
}

impl<T: Real> GerchbergScratch<T> {
    pub fn new(n: usize) -> Self {
        let z = vec![Complex::new(T::zero(), T::zero()); n * n];
        Self {
            ex: z.clone(),
            ey: z.clone(),
            tx: z.clone(),
            ty: z,
        }
    }
}

/// Precomputed projector of the Gerchberg routine: `G̃` of the chosen filter and the least-squares
/// weight `w = 1/(N² max(|G̃|², 10⁻⁶))` (no noise term inside the loop, paper §3.3), stored in the
/// transposed layout of [`Fft2::forward_transposed`]. `c = G̃* w` gives the phase
/// `φ̃ = c_x s̃_x + c_y s̃_y`.
///
/// Real iterate, packed: with `Z = DFT(s_x + i s_y)`, `s̃_x = ½(Z + conj Z(−k))` and
/// `s̃_y = −½i(Z − conj Z(−k))`, so `φ̃ = αZ + β conj Z(−k)` with `α = ½(c_x − i c_y)`,
/// `β = ½(c_x + i c_y)`; the real parts of the projected slopes `G̃φ̃` pack back as
/// `DFT(s'_x + i s'_y) = u φ̃ + v̄(−k) conj φ̃(−k)` with `u = ½(G̃_x + i G̃_y)`, `v = ½(G̃_x − i G̃_y)`.
/// Together, one mirror filter `Z ← A Z + B conj Z(−k)`:
/// `A = u α + v̄(−k) β̄(−k)`, `B = u β + v̄(−k) ᾱ(−k)`.
#[derive(Clone)]
pub struct GerchbergProjector<T: Real = f64> {
    gx: Vec<Complex<T>>,
    gy: Vec<Complex<T>>,
    cx: Vec<Complex<T>>,
    cy: Vec<Complex<T>>,
    packed: MirrorFilter<T>,
}

impl<T: Real> GerchbergProjector<T> {
    pub fn new(g: &ForwardModel) -> Self {
        use num_complex::Complex64;
        let n2 = g.gx.len();
        let n = (n2 as f64).sqrt().round() as usize;
        let power = g.power();
        let i = Complex64::i();
        let mirror = |k: usize| ((n - k / n) % n) * n + (n - k % n) % n;
        // Transposed position kt holds normal position transposed_index(kt).
        let make = |f: &dyn Fn(usize) -> Complex64| -> Vec<Complex<T>> {
            (0..n2)
                .map(|kt| crate::fft::complex(f(transposed_index(kt, n))))
                .collect()
        };
        let w = |k: usize| 1.0 / (n2 as f64 * power[k].max(1e-6));
        let cx = |k: usize| g.gx[k].conj() * w(k);
        let cy = |k: usize| g.gy[k].conj() * w(k);
        let alpha = |k: usize| (cx(k) - i * cy(k)) * 0.5;
        let beta = |k: usize| (cx(k) + i * cy(k)) * 0.5;
        let u = |k: usize| (g.gx[k] + i * g.gy[k]) * 0.5;
        let v_mirror_conj = |k: usize| ((g.gx[mirror(k)] - i * g.gy[mirror(k)]) * 0.5).conj();
        Self {
            gx: make(&|k| g.gx[k]),
            gy: make(&|k| g.gy[k]),
            cx: make(&cx),
            cy: make(&cy),
            packed: MirrorFilter::new(
                &make(&|k| u(k) * alpha(k) + v_mirror_conj(k) * beta(mirror(k)).conj()),
                &make(&|k| u(k) * beta(k) + v_mirror_conj(k) * alpha(mirror(k)).conj()),
                n,
            ),
        }
    }

    /// `(s̃_x, s̃_y) ← G̃ (c_x s̃_x + c_y s̃_y)`: the least-squares phase of the slopes and the
    /// slopes of that phase, in place on the transposed spectra.
    #[inline(always)]
    fn project(&self, tx: &mut [Complex<T>], ty: &mut [Complex<T>]) {
        for k in 0..tx.len() {
            let phi = self.cx[k] * tx[k] + self.cy[k] * ty[k];
            tx[k] = self.gx[k] * phi;
            ty[k] = self.gy[k] * phi;
        }
    }
}

/// A mirror filter `z[k] ← a[k]·z[k] + b[k]·conj(z[−k])` on an `n × n` spectrum (either layout:
/// the mirror of `(p, q)` is `((n − p) mod n, (n − q) mod n)` in both). The coefficients are kept
/// as separate real and imaginary arrays so that only the data needs de-interleaving in the
/// vectorised loop.
#[derive(Clone)]
pub struct MirrorFilter<T: Real = f64> {
    n: usize,
    a_re: Vec<T>,
    a_im: Vec<T>,
    b_re: Vec<T>,
    b_im: Vec<T>,
}

impl<T: Real> MirrorFilter<T> {
    pub fn new(a: &[Complex<T>], b: &[Complex<T>], n: usize) -> Self {
        assert!(a.len() == n * n && b.len() == n * n);
        Self {
            n,
            a_re: a.iter().map(|z| z.re).collect(),
            a_im: a.iter().map(|z| z.im).collect(),
            b_re: b.iter().map(|z| z.re).collect(),
            b_im: b.iter().map(|z| z.im).collect(),
        }
    }

    /// `dst = a·src + b·conj(src(−k))` (out of place: no copy of the mirror rows needed).
    pub fn apply(&self, src: &[Complex<T>], dst: &mut [Complex<T>]) {
        let n = self.n;
        assert!(src.len() == n * n && dst.len() == n * n);
        crate::simd::avx2(|| {
            for (p, d) in dst.chunks_exact_mut(n).enumerate() {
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
        });
    }
}

/// What the Gerchberg routine needs besides the slopes and its buffers: the mask of measured
/// slopes, the projector and the transform plan, all built once per reconstructor.
pub struct GerchbergPlan<'a, T: Real = f64> {
    pub mask: &'a MaskIndex,
    pub projector: &'a GerchbergProjector<T>,
    pub fft: &'a Fft2<T>,
}

/// The modified Gerchberg extension (Algorithm 1; OOMAO `GerchbergMethod`). Each iteration:
/// re-insert the measured slopes inside the mask, FFT, least-squares phase
/// `φ̃ = (G̃_x* s̃_x + G̃_y* s̃_y)/|G̃|²`, slopes `G̃ φ̃`, inverse FFT. `iterate` says whether the
/// complex result is kept between iterations (the reference code) or only its real part (packed,
/// half the transforms). On exit `sx, sy` hold the measured slopes inside the mask and the real
/// part of the extrapolation outside. The periodic condition is not applied here.
pub fn gerchberg_extend<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    iterations: usize,
    iterate: GerchbergIterate,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    if iterations == 0 {
        return;
    }
    // With one iteration the two iterates coincide (the imaginary part is only ever dropped at
    // the end), so the packed path serves both.
    match iterate {
        GerchbergIterate::Complex if iterations > 1 => {
            gerchberg_complex(sx, sy, iterations, plan, g, fs)
        }
        _ => gerchberg_real(sx, sy, iterations, plan, g, fs),
    }
}

/// The complex-iterate routine at any iteration count (what [`gerchberg_extend`] runs for
/// `Complex` from two iterations on): two forward and two inverse FFTs per iteration.
pub fn gerchberg_complex<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    iterations: usize,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    let (fft, zero) = (plan.fft, T::zero());
    for k in 0..sx.len() {
        g.ex[k] = Complex::new(sx[k], zero);
        g.ey[k] = Complex::new(sy[k], zero);
    }
    for it in 0..iterations {
        if it > 0 {
            for &k in &plan.mask.inside {
                g.ex[k] = Complex::new(sx[k], zero);
                g.ey[k] = Complex::new(sy[k], zero);
            }
        }
        fft.forward_transposed(&mut g.ex, &mut g.tx, fs);
        fft.forward_transposed(&mut g.ey, &mut g.ty, fs);
        crate::simd::avx2(|| plan.projector.project(&mut g.tx, &mut g.ty));
        fft.inverse_transposed(&mut g.tx, &mut g.ex, fs);
        fft.inverse_transposed(&mut g.ty, &mut g.ey, fs);
    }
    for &k in &plan.mask.outside {
        sx[k] = g.ex[k].re;
        sy[k] = g.ey[k].re;
    }
}

/// The real-iterate (packed) routine: per iteration one forward and one inverse FFT of
/// `s_x + i s_y` and one mirror filter.
pub fn gerchberg_real<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    iterations: usize,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    crate::simd::avx2(|| pack(sx, sy, &mut g.ex));
    for it in 0..iterations {
        if it > 0 {
            for &k in &plan.mask.inside {
                g.ex[k] = Complex::new(sx[k], sy[k]);
            }
        }
        plan.fft.forward_transposed(&mut g.ex, &mut g.tx, fs);
        plan.projector.packed.apply(&g.tx, &mut g.ty);
        plan.fft.inverse_transposed(&mut g.ty, &mut g.ex, fs);
    }
    for &k in &plan.mask.outside {
        sx[k] = g.ex[k].re;
        sy[k] = g.ex[k].im;
    }
}

/// `z[k] = x[k] + i·y[k]`.
#[inline(always)]
pub fn pack<T: Real>(x: &[T], y: &[T], z: &mut [Complex<T>]) {
    for ((z, &x), &y) in z.iter_mut().zip(x).zip(y) {
        *z = Complex::new(x, y);
    }
}
