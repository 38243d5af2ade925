//! Residual-phase metrics: windowed radially averaged PSD (rad² m² against cycles/m) and rms.

pub mod budget;
pub mod petals;

pub use petals::PetalMetric;

use crate::fft::Fft2;
use ndarray::Array2;
use num_complex::Complex64;
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// Circular Hann window `½ + ½cos(2πR/N)` for `R ≤ N/2` (OOMAO `fourierReconstructor.window`).
pub fn circular_hann(n: usize) -> Array2<f64> {
    let c = n as f64 / 2.0;
    Array2::from_shape_fn((n, n), |(i, j)| {
        let r = ((i as f64 + 0.5 - c).powi(2) + (j as f64 + 0.5 - c).powi(2)).sqrt();
        if r <= c {
            0.5 + 0.5 * (2.0 * PI * r / n as f64).cos()
        } else {
            0.0
        }
    })
}

/// A planned PSD estimator for `n × n` maps of pitch `dx_m`.
#[derive(Clone)]
pub struct PsdEstimator {
    n: usize,
    dx_m: f64,
    window: Array2<f64>,
    window_power: f64,
    fft: Fft2,
}

impl PsdEstimator {
    /// An estimator for `n × n` maps of pixel pitch `dx_m`.
    pub fn new(n: usize, dx_m: f64) -> Self {
        let window = circular_hann(n);
        let window_power = window.iter().map(|w| w * w).sum();
        Self {
            n,
            dx_m,
            window,
            window_power,
            fft: Fft2::new(n, &mut FftPlanner::new()),
        }
    }

    /// 2-D PSD in FFT order, `W(f_k) = |DFT(φ·w)|² Δx² / Σw²` (rad² m²), so that
    /// `Σ_k W Δf² = Σ(φw)²/Σw²` (Parseval). The mean of `φ·w/⟨w⟩` is removed first.
    pub fn psd_2d(&self, phase: &Array2<f64>) -> Vec<f64> {
        let wsum: f64 = self.window.sum();
        let mean = phase
            .iter()
            .zip(&self.window)
            .map(|(p, w)| p * w)
            .sum::<f64>()
            / wsum;
        let mut buf: Vec<Complex64> = phase
            .iter()
            .zip(&self.window)
            .map(|(p, w)| Complex64::new((p - mean) * w, 0.0))
            .collect();
        let mut s = self.fft.make_scratch();
        self.fft.forward(&mut buf, &mut s);
        buf.iter()
            .map(|z| z.norm_sqr() * self.dx_m * self.dx_m / self.window_power)
            .collect()
    }

    /// Frequency step `Δf = 1/(N Δx)`.
    pub fn df(&self) -> f64 {
        1.0 / (self.n as f64 * self.dx_m)
    }

    /// Radial average of a 2-D PSD in rings of `Δf`: `(f cycles/m, W rad² m²)`, excluding `f = 0`.
    pub fn radial(&self, psd: &[f64]) -> Vec<(f64, f64)> {
        let n = self.n;
        let bins = n / 2;
        let mut sum = vec![0.0; bins + 1];
        let mut cnt = vec![0usize; bins + 1];
        for p in 0..n {
            let ky = crate::fft::signed_index(p, n) as f64;
            for q in 0..n {
                let kx = crate::fft::signed_index(q, n) as f64;
                let b = (kx * kx + ky * ky).sqrt().round() as usize;
                if b <= bins {
                    sum[b] += psd[p * n + q];
                    cnt[b] += 1;
                }
            }
        }
        (1..=bins)
            .filter(|&b| cnt[b] > 0)
            .map(|b| (b as f64 * self.df(), sum[b] / cnt[b] as f64))
            .collect()
    }
}

/// Variance of `values` over `mask` (> 0), mean removed.
pub fn masked_variance(values: &Array2<f64>, mask: &Array2<f64>) -> f64 {
    let (mut s, mut s2, mut c) = (0.0, 0.0, 0.0);
    let mut add = |v: f64, m: f64| {
        if m > 0.0 {
            s += v;
            s2 += v * v;
            c += 1.0;
        }
    };
    // Slices where the layouts allow (the same sums in the same order, without the iterator's
    // per-element layout dispatch).
    match (values.as_slice(), mask.as_slice()) {
        (Some(v), Some(m)) if v.len() == m.len() => {
            v.iter().zip(m).for_each(|(&v, &m)| add(v, m));
        }
        _ => values.iter().zip(mask).for_each(|(&v, &m)| add(v, m)),
    }
    mean_removed_variance(s, s2, c)
}

/// `⟨v²⟩ − ⟨v⟩²` from the sums `s = Σv`, `s2 = Σv²` over `c` pixels (0 over none).
fn mean_removed_variance(s: f64, s2: f64, c: f64) -> f64 {
    if c == 0.0 {
        0.0
    } else {
        s2 / c - (s / c).powi(2)
    }
}

/// [`masked_variance`] of `a` and of `b` over the same `mask`, in one pass: each variance's sums
/// take the same terms in the same order as alone (the same bits), the two chains of additions
/// side by side.
pub fn masked_variance_pair(a: &Array2<f64>, b: &Array2<f64>, mask: &Array2<f64>) -> (f64, f64) {
    let (Some(x), Some(y), Some(m)) = (a.as_slice(), b.as_slice(), mask.as_slice()) else {
        return (masked_variance(a, mask), masked_variance(b, mask));
    };
    if x.len() != m.len() || y.len() != m.len() {
        return (masked_variance(a, mask), masked_variance(b, mask));
    }
    let (mut s, mut s2, mut t, mut t2, mut c) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((&u, &v), &w) in x.iter().zip(y).zip(m) {
        if w > 0.0 {
            s += u;
            s2 += u * u;
            t += v;
            t2 += v * v;
            c += 1.0;
        }
    }
    (
        mean_removed_variance(s, s2, c),
        mean_removed_variance(t, t2, c),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pair in one pass has the bits of the two variances alone, on a mask with dark and
    /// fractional pixels.
    #[test]
    fn the_variance_pair_matches_the_two_alone_bit_for_bit() {
        let n = 53;
        let mask = Array2::from_shape_fn((n, n), |(i, j)| {
            let r = (i as f64 - 26.0).hypot(j as f64 - 26.0) / 26.0;
            if r < 1.0 && r > 0.2 {
                1.0 - 0.5 * r
            } else {
                0.0
            }
        });
        let a = Array2::from_shape_fn((n, n), |(i, j)| (0.31 * i as f64 + 0.17 * j as f64).sin());
        let b = Array2::from_shape_fn((n, n), |(i, j)| 1e-7 * (i * j) as f64 + 3e-8);
        let (va, vb) = masked_variance_pair(&a, &b, &mask);
        assert_eq!(va.to_bits(), masked_variance(&a, &mask).to_bits());
        assert_eq!(vb.to_bits(), masked_variance(&b, &mask).to_bits());
        let dark = Array2::zeros((n, n));
        assert_eq!(masked_variance_pair(&a, &b, &dark), (0.0, 0.0));
    }
}
