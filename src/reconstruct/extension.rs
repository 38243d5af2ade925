//! Slope extension outside the pupil (paper §3.2–3.3) and the periodic condition (Eq. 5).
//!
//! All functions work in place on `N × N` row-major slope arrays (radians across `d`) whose values
//! outside the valid-lenslet mask `mask` (also `N × N`) are zero on entry. Measured slopes inside
//! the mask are never changed.

use super::filters::ForwardModel;
use crate::fft::{Fft2, Fft2Scratch};
use num_complex::Complex64;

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
pub fn hudgin_extension(sx: &mut [f64], sy: &mut [f64], mask: &[bool], n: usize) {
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
pub fn edge_correction(sx: &mut [f64], sy: &mut [f64], mask: &[bool], n: usize) {
    for row in 0..n {
        if let Some((left, right)) = span((0..n).map(|q| mask[row * n + q])) {
            let t = -0.5
                * (left..=right)
                    .filter(|&q| mask[row * n + q])
                    .map(|q| sx[row * n + q])
                    .sum::<f64>();
            sx[row * n + left - 1] = t;
            sx[row * n + right + 1] = t;
        }
    }
    for col in 0..n {
        if let Some((top, bot)) = span((0..n).map(|m| mask[m * n + col])) {
            let t = -0.5
                * (top..=bot)
                    .filter(|&m| mask[m * n + col])
                    .map(|m| sy[m * n + col])
                    .sum::<f64>();
            sy[(top - 1) * n + col] = t;
            sy[(bot + 1) * n + col] = t;
        }
    }
}

/// Periodic condition (Eq. 5): `s_x(m, N) = −Σ_{n<N} s_x(m, n)` on the last column and
/// `s_y(N, n) = −Σ_{m<N} s_y(m, n)` on the last row, so every row of `s_x` and column of `s_y`
/// sums to zero. With a window ≥ 1 these cells are padding.
pub fn periodic_condition(sx: &mut [f64], sy: &mut [f64], n: usize) {
    for row in 0..n {
        let s: f64 = sx[row * n..row * n + n - 1].iter().sum();
        sx[row * n + n - 1] = -s;
    }
    for col in 0..n {
        let s: f64 = (0..n - 1).map(|m| sy[m * n + col]).sum();
        sy[(n - 1) * n + col] = -s;
    }
}

/// Buffers of the Gerchberg routine (two complex `N × N` iterates).
#[derive(Clone)]
pub struct GerchbergScratch {
    pub ex: Vec<Complex64>,
    pub ey: Vec<Complex64>,
}

impl GerchbergScratch {
    pub fn new(n: usize) -> Self {
        Self {
            ex: vec![Complex64::new(0.0, 0.0); n * n],
            ey: vec![Complex64::new(0.0, 0.0); n * n],
        }
    }
}

/// Precomputed projector of the Gerchberg routine: `G̃` of the chosen filter and the least-squares
/// weight `1/(N² max(|G̃|², 10⁻⁶))` (no noise term inside the loop, paper §3.3).
#[derive(Clone)]
pub struct GerchbergProjector {
    gx: Vec<Complex64>,
    gy: Vec<Complex64>,
    inv_power: Vec<f64>,
}

impl GerchbergProjector {
    pub fn new(g: &ForwardModel) -> Self {
        let n2 = g.gx.len() as f64;
        let inv_power = g
            .power()
            .into_iter()
            .map(|p| 1.0 / (n2 * p.max(1e-6)))
            .collect();
        Self {
            gx: g.gx.clone(),
            gy: g.gy.clone(),
            inv_power,
        }
    }
}

/// The modified Gerchberg extension (Algorithm 1; OOMAO `GerchbergMethod`). Each iteration:
/// re-insert the measured slopes inside `mask`, FFT, least-squares phase
/// `φ̃ = (G̃_x* s̃_x + G̃_y* s̃_y)/|G̃|²`, slopes `G̃ φ̃`, inverse FFT. The complex iterate is kept
/// between iterations; on exit `sx, sy` hold the measured slopes inside the mask and the real part
/// of the extrapolation outside. The periodic condition is not applied here.
#[allow(clippy::too_many_arguments)] // slopes, mask, count, plan and three caller-owned buffers
pub fn gerchberg_extend(
    sx: &mut [f64],
    sy: &mut [f64],
    mask: &[bool],
    iterations: usize,
    proj: &GerchbergProjector,
    fft: &Fft2,
    g: &mut GerchbergScratch,
    fs: &mut Fft2Scratch,
) {
    if iterations == 0 {
        return;
    }
    for k in 0..sx.len() {
        g.ex[k] = Complex64::new(sx[k], 0.0);
        g.ey[k] = Complex64::new(sy[k], 0.0);
    }
    for _ in 0..iterations {
        for k in 0..sx.len() {
            if mask[k] {
                g.ex[k] = Complex64::new(sx[k], 0.0);
                g.ey[k] = Complex64::new(sy[k], 0.0);
            }
        }
        fft.forward(&mut g.ex, fs);
        fft.forward(&mut g.ey, fs);
        for k in 0..sx.len() {
            let phi =
                (proj.gx[k].conj() * g.ex[k] + proj.gy[k].conj() * g.ey[k]) * proj.inv_power[k];
            g.ex[k] = proj.gx[k] * phi;
            g.ey[k] = proj.gy[k] * phi;
        }
        fft.inverse(&mut g.ex, fs);
        fft.inverse(&mut g.ey, fs);
    }
    for k in 0..sx.len() {
        if !mask[k] {
            sx[k] = g.ex[k].re;
            sy[k] = g.ey[k].re;
        }
    }
}
