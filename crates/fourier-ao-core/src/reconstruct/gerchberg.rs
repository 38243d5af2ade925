//! The paper's modified Gerchberg routine (§3.3, Algorithm 1; OOMAO `GerchbergMethod`): alternating
//! projection between "slopes that are the gradient, under the forward model `G̃`, of a periodic
//! phase" and "slopes equal to the measurement inside the mask". Two iterates: the authors'
//! complex one (reference) and the packed real one of Algorithm 1 read literally.

use super::model::SampledModel;
use super::spectral::{MirrorFilter, pack};
use crate::aligned::AlignedVec;
use crate::fft::{Fft2, Fft2Scratch, Real, RowOrder, on_nyquist_line, transposed_index};
use num_complex::Complex;

/// How the Gerchberg iterate is carried from one iteration to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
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

/// Grid indices inside and outside a mask, and the same as runs of consecutive indices
/// (`start..end`; a pupil row is one or a few runs) for the loops that copy them.
#[derive(Debug, Clone)]
pub struct MaskIndex {
    pub inside: Vec<usize>,
    pub outside: Vec<usize>,
    pub inside_runs: Vec<std::ops::Range<usize>>,
    pub outside_runs: Vec<std::ops::Range<usize>>,
}

impl MaskIndex {
    pub fn new(mask: &[bool]) -> Self {
        let inside: Vec<usize> = (0..mask.len()).filter(|&k| mask[k]).collect();
        let outside: Vec<usize> = (0..mask.len()).filter(|&k| !mask[k]).collect();
        Self {
            inside_runs: index_runs(&inside),
            outside_runs: index_runs(&outside),
            inside,
            outside,
        }
    }
}

/// Ascending indices as runs of consecutive ones.
fn index_runs(ks: &[usize]) -> Vec<std::ops::Range<usize>> {
    runs(ks.iter().map(|&k| (k, k)))
        .into_iter()
        .map(|(k, _, len)| k..k + len)
        .collect()
}

/// Runs of consecutive index pairs `(from, to)` (both advancing by one) as `(from, to, length)`.
pub(crate) fn runs(pairs: impl Iterator<Item = (usize, usize)>) -> Vec<(usize, usize, usize)> {
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    for (a, b) in pairs {
        match out.last_mut() {
            Some((f, t, len)) if *f + *len == a && *t + *len == b => *len += 1,
            _ => out.push((a, b, 1)),
        }
    }
    out
}

/// `z[k] = x[k] + i·y[k]` over the runs (the measured slopes re-inserted into a packed iterate).
#[inline]
fn pack_runs<T: Real>(runs: &[std::ops::Range<usize>], x: &[T], y: &[T], z: &mut [Complex<T>]) {
    for r in runs {
        pack(&x[r.clone()], &y[r.clone()], &mut z[r.clone()]);
    }
}

/// Buffers of the Gerchberg routine: the two complex `N × N` iterates and their spectra
/// (transposed layout).
#[derive(Clone)]
pub struct GerchbergScratch<T: Real = f64> {
    pub ex: AlignedVec<Complex<T>>,
    pub ey: AlignedVec<Complex<T>>,
    tx: AlignedVec<Complex<T>>,
    ty: AlignedVec<Complex<T>>,
    /// The extrapolated slopes of the previous iteration (outside cells, x then y), for
    /// [`Stop::Converged`].
    previous: Vec<f64>,
    /// Whether `ex` holds the routine's result `s_x + i s_y` (the real iterate leaves it packed,
    /// so the reconstructor's forward transform need not pack it again).
    packed: bool,
}

impl<T: Real> GerchbergScratch<T> {
    pub fn new(n: usize) -> Self {
        let z = AlignedVec::filled(Complex::new(T::zero(), T::zero()), n * n);
        Self {
            ex: z.clone(),
            ey: z.clone(),
            tx: z.clone(),
            ty: z,
            previous: Vec::new(),
            packed: false,
        }
    }

    /// Whether `ex` holds the last routine's result packed (then forgotten: the next change of the
    /// slopes would make it stale).
    pub(crate) fn take_packed(&mut self) -> bool {
        std::mem::take(&mut self.packed)
    }
}

/// When the Gerchberg routine stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// After this many iterations (the paper's fixed count).
    After(usize),
    /// When one iteration moves the extrapolated slopes by less than `tolerance` times the rms of
    /// the measured slopes (both rms over their cells), or after `max_iterations`.
    Converged {
        tolerance: f64,
        max_iterations: usize,
    },
}

impl Stop {
    fn cap(&self) -> usize {
        match *self {
            Stop::After(n) => n,
            Stop::Converged { max_iterations, .. } => max_iterations,
        }
    }
}

/// After iteration `it` (0-based): whether `stop` is met, given the extrapolation now in
/// `(x(k), y(k))` over the outside cells (remembered in `previous` for the next call).
fn converged<T: Real>(
    stop: Stop,
    it: usize,
    plan: &GerchbergPlan<T>,
    measured_rms: f64,
    previous: &mut Vec<f64>,
    now: impl Fn(usize) -> (T, T),
) -> bool {
    let Stop::Converged { tolerance, .. } = stop else {
        return false;
    };
    let out = &plan.mask.outside;
    previous.resize(2 * out.len(), 0.0);
    let mut moved = 0.0;
    for (i, &k) in out.iter().enumerate() {
        let (x, y) = now(k);
        let (x, y) = (x.to_f64().unwrap_or(0.0), y.to_f64().unwrap_or(0.0));
        moved += (x - previous[2 * i]).powi(2) + (y - previous[2 * i + 1]).powi(2);
        previous[2 * i] = x;
        previous[2 * i + 1] = y;
    }
    let moved_rms = (moved / (2 * out.len().max(1)) as f64).sqrt();
    it > 0 && moved_rms <= tolerance * measured_rms
}

/// The rms of the measured slopes (inside the mask), the scale of [`Stop::Converged`] (not
/// computed for a fixed count).
fn measured_rms<T: Real>(
    stop: Stop,
    slope: impl Fn(usize) -> (T, T),
    plan: &GerchbergPlan<T>,
) -> f64 {
    if let Stop::After(_) = stop {
        return 0.0;
    }
    let inside = &plan.mask.inside;
    let sum: f64 = inside
        .iter()
        .map(|&k| {
            let (x, y) = slope(k);
            let (x, y) = (x.to_f64().unwrap_or(0.0), y.to_f64().unwrap_or(0.0));
            x * x + y * y
        })
        .sum();
    (sum / (2 * inside.len().max(1)) as f64).sqrt()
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
/// `A = u α + v̄(−k) β̄(−k)`, `B = u β + v̄(−k) ᾱ(−k)`, applied in place to spectra in mirror order
/// ([`RowOrder::Mirror`]: each cell's mirror read in step with it).
#[derive(Clone)]
pub struct GerchbergProjector<T: Real = f64> {
    gx: AlignedVec<Complex<T>>,
    gy: AlignedVec<Complex<T>>,
    cx: AlignedVec<Complex<T>>,
    cy: AlignedVec<Complex<T>>,
    packed: MirrorFilter<T>,
}

impl<T: Real> GerchbergProjector<T> {
    pub fn new(g: &SampledModel) -> Self {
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
        let a: Vec<Complex64> = (0..n2)
            .map(|k| u(k) * alpha(k) + v_mirror_conj(k) * beta(mirror(k)).conj())
            .collect();
        let a = real_off_nyquist(a, n);
        Self {
            gx: AlignedVec::from_slice(&make(&|k| g.gx[k])),
            gy: AlignedVec::from_slice(&make(&|k| g.gy[k])),
            cx: AlignedVec::from_slice(&make(&cx)),
            cy: AlignedVec::from_slice(&make(&cy)),
            packed: MirrorFilter::in_mirror_order(
                &make(&|k| a[k]),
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

/// `A` of the packed projector with its imaginary part set to zero off the Nyquist row and column
/// when it is zero there up to rounding (`≤ 10⁻⁹` of the largest `|A|`): for a Hermitian forward
/// model `A = ½w|G̃_x + iG̃_y|²` is real off those lines (every model the reconstructor offers;
/// README, Speed), and a real `A` lets the in-place kernel use one product for `A·Z`
/// ([`crate::simd::Kernels::mirror_filter_in_place`]). Left as it is otherwise.
fn real_off_nyquist(mut a: Vec<num_complex::Complex64>, n: usize) -> Vec<num_complex::Complex64> {
    let largest = a.iter().map(|a| a.norm()).fold(0.0, f64::max);
    let real_up_to_rounding = a
        .iter()
        .enumerate()
        .all(|(k, a)| on_nyquist_line(k, n) || a.im.abs() <= 1e-9 * largest);
    if real_up_to_rounding {
        for (k, a) in a.iter_mut().enumerate() {
            if !on_nyquist_line(k, n) {
                a.im = 0.0;
            }
        }
    }
    a
}

/// What the Gerchberg routine needs besides the slopes and its buffers: the mask of measured
/// slopes, the projector and the transform plan, all built once per reconstructor.
pub struct GerchbergPlan<'a, T: Real = f64> {
    pub mask: &'a MaskIndex,
    /// Grid rows outside which the slopes are zero on entry (`0..N` if unknown): the first
    /// forward transform skips the others.
    pub input_rows: std::ops::Range<usize>,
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
    // With one iteration the two iterates coincide (the imaginary part is only ever dropped at
    // the end), so the packed path serves both.
    gerchberg_extend_until(sx, sy, Stop::After(iterations), iterate, plan, g, fs);
}

/// [`gerchberg_extend`] until `stop`: returns the iterations done (a fixed count stops after
/// exactly that many, computing what [`gerchberg_extend`] computes).
pub fn gerchberg_extend_until<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    iterate: GerchbergIterate,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    match (stop, iterate) {
        (Stop::After(0), _) => 0,
        (Stop::After(1), _) | (_, GerchbergIterate::Real) => {
            gerchberg_real(sx, sy, stop, plan, g, fs)
        }
        (_, GerchbergIterate::Complex) => gerchberg_complex(sx, sy, stop, plan, g, fs),
    }
}

/// The complex-iterate routine (what [`gerchberg_extend`] runs for `Complex` from two
/// iterations on): two forward and two inverse FFTs per iteration. Returns the iterations done.
pub fn gerchberg_complex<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    let (fft, zero) = (plan.fft, T::zero());
    for k in 0..sx.len() {
        g.ex[k] = Complex::new(sx[k], zero);
        g.ey[k] = Complex::new(sy[k], zero);
    }
    let scale = measured_rms(stop, |k| (sx[k], sy[k]), plan);
    let mut done = stop.cap();
    for it in 0..stop.cap() {
        if it > 0 {
            for r in &plan.mask.inside_runs {
                for ((e, f), (&x, &y)) in g.ex[r.clone()]
                    .iter_mut()
                    .zip(&mut g.ey[r.clone()])
                    .zip(sx[r.clone()].iter().zip(&sy[r.clone()]))
                {
                    *e = Complex::new(x, zero);
                    *f = Complex::new(y, zero);
                }
            }
        }
        let rows = nonzero_rows(it, &plan.input_rows, fft.n());
        fft.forward_transposed_rows(&mut g.ex, &mut g.tx, fs, &rows);
        fft.forward_transposed_rows(&mut g.ey, &mut g.ty, fs, &rows);
        crate::simd::avx2(
            #[inline(always)]
            || plan.projector.project(&mut g.tx, &mut g.ty),
        );
        fft.inverse_transposed(&mut g.tx, &mut g.ex, fs);
        fft.inverse_transposed(&mut g.ty, &mut g.ey, fs);
        let (ex, ey) = (&g.ex, &g.ey);
        if converged(stop, it, plan, scale, &mut g.previous, |k| {
            (ex[k].re, ey[k].re)
        }) {
            done = it + 1;
            break;
        }
    }
    for r in &plan.mask.outside_runs {
        for (x, e) in sx[r.clone()].iter_mut().zip(&g.ex[r.clone()]) {
            *x = e.re;
        }
        for (y, e) in sy[r.clone()].iter_mut().zip(&g.ey[r.clone()]) {
            *y = e.re;
        }
    }
    done
}

/// The real-iterate (packed) routine on slopes already on the grid: the iterate starts as
/// `s_x + i s_y` on every cell, the measured slopes are re-inserted from `sx, sy` inside the mask,
/// and the extrapolation is written back outside it ([`real_iterations`]).
pub fn gerchberg_real<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    crate::simd::avx2(
        #[inline(always)]
        || pack(sx, sy, &mut g.ex),
    );
    let inside = &plan.mask.inside_runs;
    let done = real_iterations(stop, plan, g, fs, |ex| {
        crate::simd::avx2(
            #[inline(always)]
            || pack_runs(inside, sx, sy, ex),
        )
    });
    // The extrapolation back into sx, sy (the final re-insertion wrote only the inside cells).
    for r in &plan.mask.outside_runs {
        for ((x, y), e) in sx[r.clone()]
            .iter_mut()
            .zip(&mut sy[r.clone()])
            .zip(&g.ex[r.clone()])
        {
            *x = e.re;
            *y = e.im;
        }
    }
    done
}

/// Measured slopes not yet on the grid (for example the `nL × nL` lenslets of a frame), with
/// where they go: runs `(source index, grid index, length)`.
pub struct Scattered<'a, T> {
    pub x: &'a [T],
    pub y: &'a [T],
    /// Every measured slope: the iterate starts from these, zero on `zero_runs` (the other cells).
    pub all: &'a [(usize, usize, usize)],
    pub zero_runs: &'a [std::ops::Range<usize>],
    /// The slopes re-inserted each iteration: `all`, or the trusted ones of a Gerchberg mask (the
    /// cells of `plan.mask.inside`).
    pub reinserted: &'a [(usize, usize, usize)],
}

/// [`gerchberg_real`] straight from slopes off the grid: the same iterate, packed from `src` on
/// the cells it fills (zeros elsewhere) and re-inserted from it, with no grid copy of the slopes
/// made, read or written back; the result is left only in the packed iterate (`g.ex`, for the
/// reconstructor's forward transform). The same bits as scattering onto zeroed grids first.
pub fn gerchberg_real_scattered<T: Real>(
    src: &Scattered<'_, T>,
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    let scatter = |runs: &[(usize, usize, usize)], ex: &mut [Complex<T>]| {
        for &(k, to, len) in runs {
            pack(
                &src.x[k..k + len],
                &src.y[k..k + len],
                &mut ex[to..to + len],
            );
        }
    };
    crate::simd::avx2(
        #[inline(always)]
        || {
            for r in src.zero_runs {
                g.ex[r.clone()].fill(Complex::new(T::zero(), T::zero()));
            }
            scatter(src.all, &mut g.ex);
        },
    );
    real_iterations(stop, plan, g, fs, |ex| {
        crate::simd::avx2(
            #[inline(always)]
            || scatter(src.reinserted, ex),
        )
    })
}

/// The iterations of the real iterate on `g.ex` (holding the starting iterate): per iteration the
/// measured slopes re-inserted (`reinsert`, from the second on), one forward and one inverse FFT
/// of `s_x + i s_y` and one mirror filter, all in place on one plane (the transposes in place, the
/// projector in place), so the iteration streams one plane and the projector's coefficients.
/// Returns the iterations done; `g.ex` is left as the next iteration would start (the last
/// inverse transform with the measured slopes re-inserted) and marked packed.
fn real_iterations<T: Real>(
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
    reinsert: impl Fn(&mut [Complex<T>]),
) -> usize {
    let ex = &g.ex;
    let scale = measured_rms(stop, |k| (ex[k].re, ex[k].im), plan);
    let mut done = stop.cap();
    for it in 0..stop.cap() {
        if it > 0 {
            reinsert(&mut g.ex);
        }
        let rows = nonzero_rows(it, &plan.input_rows, plan.fft.n());
        // The spectrum's rows past n/2 in mirror order: the projector reads each cell's mirror
        // in step with it.
        let (fft, order) = (plan.fft, RowOrder::Mirror);
        fft.forward_transposed_rows_in_place(&mut g.ex, fs, &rows, order);
        plan.projector.packed.apply_in_place(&mut g.ex);
        fft.inverse_transposed_in_place(&mut g.ex, fs, order);
        let ex = &g.ex;
        if converged(stop, it, plan, scale, &mut g.previous, |k| {
            (ex[k].re, ex[k].im)
        }) {
            done = it + 1;
            break;
        }
    }
    reinsert(&mut g.ex);
    g.packed = true;
    done
}

/// The rows of the iterate that can be non-zero before iteration `it`'s forward transform: the
/// input's rows at first, every row once the extension has filled the grid.
fn nonzero_rows(
    it: usize,
    input_rows: &std::ops::Range<usize>,
    n: usize,
) -> [std::ops::Range<usize>; 1] {
    [if it == 0 { input_rows.clone() } else { 0..n }]
}

/// The transforms alone of [`gerchberg_extend`] with `iterations` and `iterate` (row FFTs and the
/// transposes between them, the first forward transform on `input_rows` as in
/// [`GerchbergPlan::input_rows`], on whatever the buffers hold; nothing else): the bench's split
/// of a frame into transforms and the rest.
pub fn gerchberg_transforms<T: Real>(
    iterations: usize,
    iterate: GerchbergIterate,
    input_rows: std::ops::Range<usize>,
    fft: &Fft2<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    let complex = iterate == GerchbergIterate::Complex && iterations >= 2;
    let n = fft.n();
    for it in 0..iterations {
        let rows = nonzero_rows(it, &input_rows, n);
        if complex {
            fft.forward_transposed_rows(&mut g.ex, &mut g.tx, fs, &rows);
            fft.forward_transposed_rows(&mut g.ey, &mut g.ty, fs, &rows);
            fft.inverse_transposed(&mut g.tx, &mut g.ex, fs);
            fft.inverse_transposed(&mut g.ty, &mut g.ey, fs);
        } else {
            fft.forward_transposed_rows_in_place(&mut g.ex, fs, &rows, RowOrder::Mirror);
            fft.inverse_transposed_in_place(&mut g.ex, fs, RowOrder::Mirror);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reconstruct::grid::ReconGrid;
    use crate::reconstruct::model::{
        FriedModel, HudginModel, ModifiedHudginModel, SampledModel, ShackHartmannModel,
    };

    /// The real iterate from slopes off the grid gives the bits of the grid routine run on those
    /// slopes scattered onto zeroed grids, with every slope re-inserted or a trusted subset, for a
    /// fixed count and at convergence.
    #[test]
    fn the_scattered_real_iterate_gives_the_grid_bits() {
        let (nl, w) = (12, 2);
        let grid = ReconGrid::new(nl, w, 0.2).unwrap();
        let n = grid.n();
        let valid = |i: usize, j: usize| {
            let (y, x) = (i as f64 - 5.5, j as f64 - 5.5);
            (1.5..6.2).contains(&(x * x + y * y).sqrt())
        };
        let trusted = |i: usize, j: usize| valid(i, j) && !(i + 2 * j).is_multiple_of(5);
        let (x, y): (Vec<f32>, Vec<f32>) = (0..nl * nl)
            .map(|k| (((k * 37) % 11) as f32 - 5.0, ((k * 53) % 13) as f32 - 6.0))
            .unzip();
        let to_grid = |k: usize| (k / nl + w) * n + k % nl + w;
        let cells = |keep: &dyn Fn(usize, usize) -> bool| -> Vec<(usize, usize)> {
            (0..nl * nl)
                .filter(|&k| keep(k / nl, k % nl))
                .map(|k| (k, to_grid(k)))
                .collect()
        };
        let model = ShackHartmannModel {
            samples_per_lenslet: 4,
        };
        let projector = GerchbergProjector::<f32>::new(&SampledModel::new(&model, &grid));
        let fft = Fft2::new(n, &mut rustfft::FftPlanner::new());
        let all = cells(&valid);
        let mut zero_cells = vec![true; n * n];
        all.iter().for_each(|&(_, g)| zero_cells[g] = false);
        let zero_runs: Vec<_> = MaskIndex::new(&zero_cells).inside_runs;
        for subset in [false, true] {
            let reinserted = if subset { cells(&trusted) } else { all.clone() };
            let mut mask = vec![false; n * n];
            reinserted.iter().for_each(|&(_, g)| mask[g] = true);
            let plan = GerchbergPlan {
                mask: &MaskIndex::new(&mask),
                input_rows: w..w + nl,
                projector: &projector,
                fft: &fft,
            };
            for stop in [
                Stop::After(3),
                Stop::Converged {
                    tolerance: 1e-3,
                    max_iterations: 40,
                },
            ] {
                let (mut sx, mut sy) = (vec![0.0f32; n * n], vec![0.0f32; n * n]);
                for &(k, g) in &all {
                    (sx[g], sy[g]) = (x[k], y[k]);
                }
                let mut on_grid = GerchbergScratch::new(n);
                let mut fs = fft.make_scratch();
                let done = gerchberg_real(&mut sx, &mut sy, stop, &plan, &mut on_grid, &mut fs);
                let mut off_grid = GerchbergScratch::new(n);
                // A scratch holding another frame's values, as in a loop.
                off_grid.ex.fill(Complex::new(1.0, -2.0));
                let src = Scattered {
                    x: &x,
                    y: &y,
                    all: &runs(all.iter().copied()),
                    zero_runs: &zero_runs,
                    reinserted: &runs(reinserted.iter().copied()),
                };
                let done_off = gerchberg_real_scattered(&src, stop, &plan, &mut off_grid, &mut fs);
                assert_eq!(done, done_off, "{stop:?} subset {subset}: iterations");
                let bits = |g: &GerchbergScratch<f32>| -> Vec<(u32, u32)> {
                    g.ex.iter()
                        .map(|z| (z.re.to_bits(), z.im.to_bits()))
                        .collect()
                };
                assert!(
                    bits(&on_grid) == bits(&off_grid),
                    "{stop:?} subset {subset}"
                );
                assert!(on_grid.packed && off_grid.packed);
            }
        }
    }

    #[test]
    fn the_packed_projector_is_real_off_the_nyquist_lines_for_every_model() {
        let grid = ReconGrid::new(40, 4, 0.2).unwrap();
        let models: [&dyn crate::reconstruct::model::ForwardModel; 5] = [
            &ShackHartmannModel {
                samples_per_lenslet: 4,
            },
            &ShackHartmannModel {
                samples_per_lenslet: 7,
            },
            &HudginModel,
            &ModifiedHudginModel,
            &FriedModel,
        ];
        for model in models {
            let g = SampledModel::new(model, &grid);
            let p = GerchbergProjector::<f32>::new(&g);
            assert!(p.packed.has_real_a(), "the one-product path is taken");
        }
    }
}
