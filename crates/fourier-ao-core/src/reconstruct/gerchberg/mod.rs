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
    /// Indices inside the mask.
    pub inside: Vec<usize>,
    /// Indices outside the mask.
    pub outside: Vec<usize>,
    /// `inside` as runs of consecutive indices.
    pub inside_runs: Vec<std::ops::Range<usize>>,
    /// `outside` as runs of consecutive indices.
    pub outside_runs: Vec<std::ops::Range<usize>>,
}

impl MaskIndex {
    /// The index of a row-major mask.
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
    /// The x iterate (or `s_x + i s_y` packed).
    pub ex: AlignedVec<Complex<T>>,
    /// The y iterate.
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
    /// Buffers for an `n × n` grid.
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
        /// Relative change below which the routine stops.
        tolerance: f64,
        /// The most iterations it runs.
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

mod iterate;
mod projector;
#[cfg(test)]
mod tests;

pub use iterate::{
    Scattered, gerchberg_complex, gerchberg_extend, gerchberg_extend_until, gerchberg_real,
    gerchberg_real_scattered, gerchberg_transforms,
};
pub use projector::{GerchbergPlan, GerchbergProjector};
