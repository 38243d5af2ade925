//! The FTR phase at arbitrary actuator positions straight from its spectrum: the spectrum
//! zero-padded to `M ≥ 2N`, the smallest `2^a 3^b 5^c` (one inverse transform of `M × M`, exact
//! Fourier interpolation of the periodic grid to `N d/M`, at most half the lenslet pitch), then
//! Keys' cubic convolution at each actuator. It
//! skips the interpolation to the pupil pixel grid, which at 80×80 costs 50× the reconstructor's
//! own transforms; collocation and sampling need the phase at the actuators only.

use crate::atmosphere::screen::keys_weights;
use crate::fft::{Fft2, Fft2Scratch, signed_index};
use num_complex::Complex64;
use rustfft::FftPlanner;

/// Samples an `N × N` grid spectrum (transposed layout) at fixed positions.
pub struct SpectrumSampler {
    fft: Fft2<f64>,
    scratch: Fft2Scratch<f64>,
    buf: Vec<Complex64>,
    out: Vec<Complex64>,
    n: usize,
    /// The padded grid side `M`.
    fine: usize,
    /// Each position in fine-grid units (column, row), `0..M`.
    coords: Vec<(f64, f64)>,
}

/// `m = 2^a 3^b 5^c`.
fn is_smooth(mut m: usize) -> bool {
    for p in [2, 3, 5] {
        while m.is_multiple_of(p) {
            m /= p;
        }
    }
    m == 1
}

impl SpectrumSampler {
    /// A sampler of the reconstructor's `n × n` grid (window `window`: lenslet corner `(m, q)`
    /// is grid point `(m + window, q + window)`, at `(q d − L/2, m d − L/2)` for lenslet pitch
    /// `d` and array side `L`) at `positions_m` (metres about the pupil centre).
    pub fn new(
        n: usize,
        window: usize,
        pitch_m: f64,
        extent_m: f64,
        positions_m: &[(f64, f64)],
    ) -> Self {
        let fine = (2 * n..)
            .find(|&m| is_smooth(m))
            .expect("a smooth size exists");
        let fft = Fft2::new(fine, &mut FftPlanner::new());
        let step = fine as f64 / n as f64;
        let to_fine = |c: f64| step * ((c + extent_m / 2.0) / pitch_m + window as f64);
        Self {
            scratch: fft.make_scratch(),
            fft,
            buf: vec![Complex64::new(0.0, 0.0); fine * fine],
            out: vec![Complex64::new(0.0, 0.0); fine * fine],
            n,
            fine,
            coords: positions_m
                .iter()
                .map(|&(x, y)| (to_fine(x), to_fine(y)))
                .collect(),
        }
    }

    /// The phase of `spectrum_t` (transposed layout, as
    /// [`crate::reconstruct::Reconstructor::spectrum`]) at each position, times `scale`.
    pub fn sample(&mut self, spectrum_t: &[Complex64], scale: f64, out: &mut [f64]) {
        let (n, fine) = (self.n, self.fine);
        self.buf.fill(Complex64::new(0.0, 0.0));
        // Each coarse bin to its signed place on the fine grid; an even grid's Nyquist bin is
        // split between +N/2 and −N/2 so that the interpolated phase stays real.
        let targets = |k: usize| -> ([usize; 2], usize, f64) {
            let s = signed_index(k, n);
            let wrap = |s: i64| s.rem_euclid(fine as i64) as usize;
            if n.is_multiple_of(2) && s.unsigned_abs() as usize == n / 2 {
                ([wrap(s), wrap(-s)], 2, 0.5)
            } else {
                ([wrap(s), 0], 1, 1.0)
            }
        };
        for q in 0..n {
            let (cols, nc, wc) = targets(q);
            for p in 0..n {
                let (rows, nr, wr) = targets(p);
                let v = spectrum_t[q * n + p] * (wc * wr);
                for &c in &cols[..nc] {
                    for &r in &rows[..nr] {
                        self.buf[c * fine + r] += v;
                    }
                }
            }
        }
        self.fft
            .inverse_transposed(&mut self.buf, &mut self.out, &mut self.scratch);
        let f = fine as i64;
        for (o, &(u, v)) in out.iter_mut().zip(&self.coords) {
            let (j0, i0) = (u.floor() as i64, v.floor() as i64);
            let (wu, wv) = (keys_weights(u - j0 as f64), keys_weights(v - i0 as f64));
            let mut acc = 0.0;
            for (di, wi) in (-1..=2i64).zip(wv) {
                let row = (i0 + di).rem_euclid(f) as usize * fine;
                for (dj, wj) in (-1..=2i64).zip(wu) {
                    let col = (j0 + dj).rem_euclid(f) as usize;
                    acc += wi * wj * self.out[row + col].re;
                }
            }
            *o = acc * scale;
        }
    }
}
