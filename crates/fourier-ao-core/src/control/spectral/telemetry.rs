//! Pseudo-open-loop telemetry (fourier-control.md §1–2): the loop-independent disturbance plus
//! noise of each mode, `z(t) = e(t) + u(t − d)` (this frame's reconstruction plus the command that
//! shaped the residual it saw), kept for the last `frames` frames of each canonical mode, and its
//! temporal PSDs — Hann-windowed, half-overlapped periodograms whose bins sum to the variance —
//! with the white-noise floor split from the atmosphere.

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

/// The last `frames` POL frames of `modes` modes (a ring, oldest overwritten).
#[derive(Debug, Clone)]
pub struct Telemetry {
    modes: usize,
    frames: usize,
    /// `frames × modes`, frame-major ring.
    z: Vec<Complex64>,
    next: usize,
    filled: usize,
}

impl Telemetry {
    /// Room for `frames` frames of `modes` modes.
    pub fn new(modes: usize, frames: usize) -> Self {
        Self {
            modes,
            frames,
            z: vec![Complex64::new(0.0, 0.0); modes * frames],
            next: 0,
            filled: 0,
        }
    }

    /// Appends one frame (`modes` values).
    pub fn push(&mut self, frame: impl Iterator<Item = Complex64>) {
        let row = &mut self.z[self.next * self.modes..(self.next + 1) * self.modes];
        for (r, v) in row.iter_mut().zip(frame) {
            *r = v;
        }
        self.next = (self.next + 1) % self.frames;
        self.filled = (self.filled + 1).min(self.frames);
    }

    /// Whether `frames` frames have been recorded.
    pub fn full(&self) -> bool {
        self.filled == self.frames
    }

    /// Frames recorded (at most the capacity).
    pub fn len(&self) -> usize {
        self.filled
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.filled == 0
    }

    /// Modes per frame.
    pub fn modes(&self) -> usize {
        self.modes
    }

    /// The time series of mode `m`, oldest first, into `out` (length [`Self::len`]).
    pub fn series(&self, m: usize, out: &mut Vec<Complex64>) {
        out.clear();
        let start = (self.next + self.frames - self.filled) % self.frames;
        for t in 0..self.filled {
            out.push(self.z[((start + t) % self.frames) * self.modes + m]);
        }
    }
}

/// Welch periodograms of complex time series: segments of `bins` frames, half overlap, Hann
/// window, mean removed per segment; two-sided, FFT order (bin `j` is `j/bins` cycles per frame,
/// negative frequencies above `bins/2`), scaled so the bins sum to the series' variance.
pub struct Welch {
    bins: usize,
    window: Vec<f64>,
    norm: f64,
    fft: Arc<dyn Fft<f64>>,
    buf: Vec<Complex64>,
}

impl Welch {
    /// Periodograms of `bins` bins (≥ 8).
    pub fn new(bins: usize) -> Self {
        let window: Vec<f64> = (0..bins)
            .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / bins as f64).cos())
            .collect();
        let norm = 1.0 / (bins as f64 * window.iter().map(|w| w * w).sum::<f64>());
        Self {
            bins,
            window,
            norm,
            fft: FftPlanner::new().plan_fft_forward(bins),
            buf: vec![Complex64::new(0.0, 0.0); bins],
        }
    }

    /// Bins per periodogram.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// The averaged periodogram of `x` into `psd` (`bins` values); `x` shorter than one segment
    /// gives zeros.
    pub fn psd(&mut self, x: &[Complex64], psd: &mut [f64]) {
        psd.iter_mut().for_each(|p| *p = 0.0);
        let (l, hop) = (self.bins, self.bins / 2);
        if x.len() < l {
            return;
        }
        let segments = (x.len() - l) / hop + 1;
        for s in 0..segments {
            let seg = &x[s * hop..s * hop + l];
            let mean = seg.iter().sum::<Complex64>() / l as f64;
            for ((b, &v), &w) in self.buf.iter_mut().zip(seg).zip(&self.window) {
                *b = (v - mean) * w;
            }
            self.fft.process(&mut self.buf);
            for (p, b) in psd.iter_mut().zip(&self.buf) {
                *p += b.norm_sqr();
            }
        }
        let k = self.norm / segments as f64;
        psd.iter_mut().for_each(|p| *p *= k);
    }
}

/// The white-noise level of a periodogram (per bin): the median of the `bins/4` bins centred on
/// the Nyquist bin (`|f| ≥ 3/8` cycles per frame, where the atmosphere of a loop at a realistic
/// rate has no power; Poyneer's split). The noise variance is `bins ×` this level.
pub fn noise_floor(psd: &[f64]) -> f64 {
    let mut band = high_band(psd).to_vec();
    band.sort_by(f64::total_cmp);
    band[band.len() / 2]
}

/// The bins of a periodogram (FFT order) centred on the Nyquist bin, a quarter of them
/// (`|f| ≥ 3/8` cycles per frame).
pub fn high_band(psd: &[f64]) -> &[f64] {
    let l = psd.len();
    &psd[3 * l / 8..=(l - 3 * l / 8).min(l - 1)]
}

/// Frequency of FFT-order bin `j` of `bins`, cycles per frame, in `[−½, ½)`.
pub fn bin_frequency(j: usize, bins: usize) -> f64 {
    let s = if j < bins.div_ceil(2) {
        j as f64
    } else {
        j as f64 - bins as f64
    };
    s / bins as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SimRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn bins_sum_to_the_variance_and_a_rotation_peaks_at_its_frequency() {
        let mut rng = SimRng::seed_from_u64(3);
        let n = 8192;
        let x: Vec<Complex64> = (0..n)
            .map(|_| {
                let a: f64 = StandardNormal.sample(&mut rng);
                let b: f64 = StandardNormal.sample(&mut rng);
                Complex64::new(a, b) * (0.5f64).sqrt() * 0.3
            })
            .collect();
        let mut w = Welch::new(128);
        let mut p = vec![0.0; 128];
        w.psd(&x, &mut p);
        let total: f64 = p.iter().sum();
        assert!(
            (total / 0.09 - 1.0).abs() < 0.03,
            "white: Σ bins {total} vs 0.09"
        );
        assert!((noise_floor(&p) * 128.0 / 0.09 - 1.0).abs() < 0.1);
        // e^{−i2π f0 t}: the forward transform puts it at −f0
        let f0 = 10.0 / 128.0;
        let y: Vec<Complex64> = (0..n)
            .map(|t| Complex64::from_polar(2.0, -2.0 * PI * f0 * t as f64))
            .collect();
        w.psd(&y, &mut p);
        let jmax = (0..128).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
        assert!((bin_frequency(jmax, 128) + f0).abs() < 1e-12);
        assert!((p.iter().sum::<f64>() / 4.0 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_ring_returns_the_newest_frames_oldest_first() {
        let mut t = Telemetry::new(2, 3);
        for k in 0..5 {
            t.push(
                [
                    Complex64::new(k as f64, 0.0),
                    Complex64::new(-(k as f64), 0.0),
                ]
                .into_iter(),
            );
        }
        let mut s = Vec::new();
        t.series(1, &mut s);
        assert_eq!(
            s.iter().map(|c| c.re).collect::<Vec<_>>(),
            vec![-2.0, -3.0, -4.0]
        );
        assert!(t.full());
    }
}
