//! Boiling turbulence: the part of the phase that does not flow. A static, periodic von Kármán
//! screen of power `β` whose every Fourier coefficient evolves as a first-order autoregression,
//! `c_k(t+1) = a c_k(t) + √(1 − a²) w_k(t)`, `a = exp(−T/τ)`, with `w_k` drawn like a fresh
//! screen's coefficient (Srinath et al. 2015's model without the flow): at every frame the screen
//! has the von Kármán statistics, and each mode's temporal spectrum is a Lorentzian of width
//! `1/(2πτ)` centred on zero frequency — a peak with no velocity, which frozen-flow identification
//! cannot explain (fourier-control.md §3 failure modes, §6 E3). It spans `|fx|, |fy| <` twice the
//! lenslets' Nyquist frequency (the controlled band and its first alias; finer scales, fitting
//! error only, stay in the frozen layers), drawn on a grid of a quarter lenslet pitch over twice
//! the pupil and interpolated (bicubic) onto the pupil grid.

use super::layers::{AtmosphereSpec, screen_size};
use super::psd::von_karman_psd;
use crate::fft::{Fft2, Fft2Scratch, signed_index};
use crate::random::SimRng;
use ndarray::Array2;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rustfft::FftPlanner;

/// The boiling part's band edge for lenslets of pitch `pitch_m`: `|fx|, |fy| < 1/d` cycles/m.
pub fn band_edge_per_m(pitch_m: f64) -> f64 {
    1.0 / pitch_m
}

/// The boiling part of an atmosphere, advanced frame by frame.
pub struct Boiling {
    /// The bins in the band (FFT order) and their `√psd·df`.
    bins: Vec<(usize, f64)>,
    /// Per-frame memory `a`.
    a: f64,
    seed: u64,
    rng: SimRng,
    /// Coefficients of the bins in the band at frame `step`.
    coefficients: Vec<Complex64>,
    step: usize,
    /// The phase of frame `step` on the pupil grid, rad.
    phase_rad: Array2<f64>,
    fft: Fft2,
    scratch: Fft2Scratch,
    field: Vec<Complex64>,
    upsample: Bicubic,
}

impl Boiling {
    /// The boiling part of `spec` (power `spec.boiling_fraction`) over an `n_px` pupil grid of
    /// pitch `dx_m` under lenslets of pitch `pitch_m`, drawn from `seed`.
    pub fn new(
        spec: &AtmosphereSpec,
        n_px: usize,
        dx_m: f64,
        frame_s: f64,
        pitch_m: f64,
        seed: u64,
    ) -> Self {
        let q = ((pitch_m / (4.0 * dx_m)).round() as usize).max(1);
        let coarse_m = q as f64 * dx_m;
        let m = screen_size(2 * n_px.div_ceil(q) + 4);
        let df = 1.0 / (m as f64 * coarse_m);
        let r0_m = spec.r0_m * spec.boiling_fraction.powf(-3.0 / 5.0);
        let band = spec.band.at(pitch_m);
        let edge = band_edge_per_m(pitch_m);
        let bins = (1..m * m)
            .filter_map(|i| {
                let (fy, fx) = (
                    signed_index(i / m, m) as f64 * df,
                    signed_index(i % m, m) as f64 * df,
                );
                (fx.abs() < edge && fy.abs() < edge && band.keeps(fx, fy)).then(|| {
                    (
                        i,
                        von_karman_psd(fx.hypot(fy), r0_m, spec.outer_scale_m).sqrt() * df,
                    )
                })
            })
            .collect::<Vec<_>>();
        let fft = Fft2::new(m, &mut FftPlanner::new());
        let scratch = fft.make_scratch();
        let mut b = Self {
            coefficients: vec![Complex64::new(0.0, 0.0); bins.len()],
            bins,
            a: (-frame_s / spec.boiling_time_s).exp(),
            seed,
            rng: SimRng::seed_from_u64(seed),
            step: 0,
            phase_rad: Array2::zeros((n_px, n_px)),
            fft,
            scratch,
            field: vec![Complex64::new(0.0, 0.0); m * m],
            upsample: Bicubic::new(m, q, n_px),
        };
        b.restart();
        b
    }

    /// A complex normal draw.
    fn normal(rng: &mut SimRng) -> Complex64 {
        let (x, y): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        Complex64::new(x, y)
    }

    /// Frame 0: coefficients drawn from the stationary distribution.
    fn restart(&mut self) {
        self.rng = SimRng::seed_from_u64(self.seed);
        self.step = 0;
        for (c, (_, amp)) in self.coefficients.iter_mut().zip(&self.bins) {
            *c = Self::normal(&mut self.rng) * *amp;
        }
        self.transform();
    }

    /// One frame of the autoregression.
    fn advance(&mut self) {
        let innovation = (1.0 - self.a * self.a).sqrt();
        for (c, (_, amp)) in self.coefficients.iter_mut().zip(&self.bins) {
            *c = *c * self.a + Self::normal(&mut self.rng) * (innovation * amp);
        }
        self.step += 1;
    }

    /// The phase of the current coefficients: the real part of the inverse transform on the
    /// coarse grid, interpolated onto the pupil window at the grid's corner.
    fn transform(&mut self) {
        self.field.fill(Complex64::new(0.0, 0.0));
        for ((i, _), c) in self.bins.iter().zip(&self.coefficients) {
            self.field[*i] = *c;
        }
        self.fft.inverse(&mut self.field, &mut self.scratch);
        self.upsample.apply(&self.field, &mut self.phase_rad);
    }

    /// Adds the boiling OPD of frame `step` (m, `opd_per_rad` metres per radian) to `out`. The
    /// frames are a sequence: asking for an earlier frame replays the stream from frame 0.
    pub fn add_opd_m(&mut self, step: usize, opd_per_rad: f64, out: &mut Array2<f64>) {
        if step < self.step {
            self.restart();
        }
        if step > self.step {
            while self.step < step {
                self.advance();
            }
            self.transform();
        }
        out.zip_mut_with(&self.phase_rad, |o, p| *o += p * opd_per_rad);
    }
}

/// Separable Keys bicubic interpolation of a periodic `m × m` coarse image onto an `n × n`
/// pupil grid, `q` pupil pixels per coarse pixel, pixel `(0, 0)` on coarse pixel `(1, 1)` (exact
/// at `q = 1`): the taps of every output column and row found once, the pass along x kept
/// between frames. Only the coarse pixels under the window are read.
struct Bicubic {
    m: usize,
    n: usize,
    /// Per output index `k`: the coarse index of its first tap and the four Keys weights.
    taps: Vec<(usize, [f64; 4])>,
    /// The pass along x: `n.div_ceil(q) + 4` coarse rows of `n` samples.
    along_x: Vec<f64>,
}

impl Bicubic {
    fn new(m: usize, q: usize, n: usize) -> Self {
        let taps = (0..n)
            .map(|k| {
                let (i, t) = (1 + k / q, (k % q) as f64 / q as f64);
                (i - 1, super::screen::keys_weights(t))
            })
            .collect();
        let rows = n.div_ceil(q) + 4;
        Self {
            m,
            n,
            taps,
            along_x: vec![0.0; rows * n],
        }
    }

    /// `out[k][j] = Σ_b w_k[b] Σ_c w_j[c] re(coarse[k₀ + b][j₀ + c])`, each sum over its four
    /// taps in order (`coarse` row-major `m × m`; `out` `n × n`).
    fn apply(&mut self, coarse: &[Complex64], out: &mut Array2<f64>) {
        let (m, n) = (self.m, self.n);
        for (r, row) in self.along_x.chunks_exact_mut(n).enumerate() {
            let src = &coarse[(r % m) * m..][..m];
            for (o, (i, w)) in row.iter_mut().zip(&self.taps) {
                let at = |b: usize| src[(i + b) % m].re;
                *o = w[0] * at(0) + w[1] * at(1) + w[2] * at(2) + w[3] * at(3);
            }
        }
        let out = out.as_slice_mut().expect("standard layout");
        for (row, (i, w)) in out.chunks_exact_mut(n).zip(&self.taps) {
            let x = |b: usize| &self.along_x[(i + b) * n..][..n];
            let (x0, x1, x2, x3) = (x(0), x(1), x(2), x(3));
            for (j, o) in row.iter_mut().enumerate() {
                *o = w[0] * x0[j] + w[1] * x1[j] + w[2] * x2[j] + w[3] * x3[j];
            }
        }
    }
}

/// The interpolation as first written (each output sample's taps found where it is computed,
/// every sum `Σ` over an iterator): the reference [`Bicubic`] reproduces bit for bit.
#[cfg(test)]
fn upsample_bicubic(
    coarse: impl Fn(usize, usize) -> f64,
    m: usize,
    q: usize,
    n: usize,
) -> Array2<f64> {
    let taps = |k: usize| {
        let (i, t) = (1 + k / q, (k % q) as f64 / q as f64);
        (i, super::screen::keys_weights(t))
    };
    let at = |i: usize| i % m;
    let rows = n.div_ceil(q) + 4;
    let mut along_x = Array2::zeros((rows, n));
    for r in 0..rows {
        for j in 0..n {
            let (i, w) = taps(j);
            along_x[[r, j]] = (0..4)
                .map(|b| w[b] * coarse(r % m, at(i + b - 1)))
                .sum::<f64>();
        }
    }
    Array2::from_shape_fn((n, n), |(k, j)| {
        let (i, w) = taps(k);
        (0..4).map(|b| w[b] * along_x[[i + b - 1, j]]).sum::<f64>()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn spec(beta: f64, tau_s: f64) -> AtmosphereSpec {
        AtmosphereSpec {
            boiling_fraction: beta,
            boiling_time_s: tau_s,
            ..AtmosphereSpec::default()
        }
    }

    /// The correlation of the boiling phase between frames `lag` apart, over many frames:
    /// `a^lag`, and replaying an earlier frame gives the same phase.
    #[test]
    fn frames_correlate_as_a_to_the_lag_and_replay_exactly() {
        let (n, frame_s, tau) = (16, 1e-3, 5e-3);
        let mut b = Boiling::new(&spec(0.5, tau), n, 0.1, frame_s, 0.2, 7);
        let frames: Vec<Array2<f64>> = (0..4000)
            .map(|t| {
                let mut o = Array2::zeros((n, n));
                b.add_opd_m(t, 1.0, &mut o);
                o
            })
            .collect();
        let dot = |x: &Array2<f64>, y: &Array2<f64>| (x * y).sum();
        let corr = |lag: usize| {
            let (mut xy, mut xx) = (0.0, 0.0);
            for t in 0..frames.len() - lag {
                xy += dot(&frames[t], &frames[t + lag]);
                xx += dot(&frames[t], &frames[t]);
            }
            xy / xx
        };
        let a = (-frame_s / tau).exp();
        for lag in [1, 3] {
            let (got, want) = (corr(lag), a.powi(lag as i32));
            assert!((got - want).abs() < 0.03, "lag {lag}: {got} vs {want}");
        }
        let mut again = Array2::zeros((n, n));
        b.add_opd_m(5, 1.0, &mut again);
        assert_eq!(again, frames[5]);
    }

    /// A β = 1 boiling screen has, frame by frame, the variance of a frozen screen of the same
    /// r0 and band drawn by the FFT method on the same grid (no sub-harmonics).
    #[test]
    fn a_boiling_frame_has_the_variance_of_a_frozen_screen_of_its_band() {
        let (n, dx, pitch) = (24, 0.1, 0.2);
        let s = spec(1.0, 1e-3);
        let window_var = |o: &Array2<f64>| {
            let mean = o.mean().unwrap_or(0.0);
            o.mapv(|v| (v - mean).powi(2)).mean().unwrap_or(0.0)
        };
        let mut b = Boiling::new(&s, n, dx, 1e-3, pitch, 11);
        // one pupil pixel per coarse pixel: every tap is the coarse sample itself
        assert!(
            b.upsample
                .taps
                .iter()
                .all(|(_, w)| *w == [0.0, 1.0, 0.0, 0.0])
        );
        let mut boiling = 0.0;
        for t in 0..300 {
            let mut o = Array2::zeros((n, n));
            b.add_opd_m(t * 20, 1.0, &mut o); // 20 τ apart: independent draws
            boiling += window_var(&o) / 300.0;
        }
        let m = screen_size(2 * n + 4);
        let band = super::super::SpatialBand::Below(band_edge_per_m(pitch));
        let mut rng = SimRng::seed_from_u64(3);
        let mut frozen = 0.0;
        for _ in 0..300 {
            let sc = super::super::PhaseScreen::von_karman_band(
                m,
                dx,
                s.r0_m,
                s.outer_scale_m,
                false,
                band,
                &mut rng,
            );
            let o = sc.phase_rad.slice(ndarray::s![..n, ..n]).to_owned();
            frozen += window_var(&o) / 300.0;
        }
        assert!(
            (boiling / frozen - 1.0).abs() < 0.1,
            "boiling {boiling} frozen {frozen}"
        );
    }

    /// The coarse grid's interpolation reproduces a smooth periodic field.
    #[test]
    fn the_bicubic_upsampling_follows_a_smooth_field() {
        let (m, q, n) = (32, 4, 48);
        let f = |x: f64, y: f64| {
            (2.0 * PI * 2.0 * x / m as f64).cos() + (2.0 * PI * y / m as f64).sin()
        };
        let coarse = Array2::from_shape_fn((m, m), |(i, j)| f(j as f64, i as f64));
        let at = |i: usize, j: usize| coarse[[i, j]];
        let fine = upsample_bicubic(at, m, q, n);
        let worst = fine
            .indexed_iter()
            .map(|((k, j), v)| (v - f(1.0 + j as f64 / q as f64, 1.0 + k as f64 / q as f64)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "worst {worst}");
        assert_eq!(upsample_bicubic(at, m, 1, 8)[[2, 3]], coarse[[3, 4]]);
    }

    /// The interpolation with its taps found once has the bits of the reference, for coarse
    /// grids the window wraps around and for `q = 1`, over two frames through the same buffers.
    #[test]
    fn the_planned_upsampling_matches_the_reference_bit_for_bit() {
        for (m, q, n) in [(32, 4, 48), (16, 3, 50), (12, 1, 12), (20, 5, 37)] {
            let mut plan = Bicubic::new(m, q, n);
            let mut out = Array2::zeros((n, n));
            for frame in 0..2 {
                let coarse: Vec<Complex64> = (0..m * m)
                    .map(|k| Complex64::new((0.7 * k as f64 + frame as f64).sin() * 1e3, 0.5))
                    .collect();
                plan.apply(&coarse, &mut out);
                let want = upsample_bicubic(|i, j| coarse[i * m + j].re, m, q, n);
                let bits = |a: &Array2<f64>| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert!(bits(&out) == bits(&want), "m {m} q {q} n {n} frame {frame}");
            }
        }
    }
}
