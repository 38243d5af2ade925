//! Fourier (Shannon) interpolation of a phase spectrum on the `N × N` corner grid onto the pupil
//! pixel grid (`P` samples per lenslet; OOMAO's `interpolationFactor`), shifted half a pixel so the
//! samples sit at the pixel centres, piston removed over the pixels of valid lenslets.

use crate::fft::{Real, fft_position, real};
use ndarray::Array2;
use num_complex::{Complex, Complex64};
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

use super::grid::ReconGrid;

/// A planned interpolation from one grid onto its `nL·P × nL·P` pupil grid.
#[derive(Clone)]
pub struct PupilInterpolator<T: Real = f64> {
    n: usize,
    window: usize,
    samples: usize,
    side: usize,
    /// Inverse 1-D FFT of the interpolation size `nh = N·P`.
    ifft_hr: Arc<dyn Fft<T>>,
    /// Half-pixel shift onto pupil pixel centres, `e^{2πi(f_x+f_y)d/(2P)}` (symmetric in the axes,
    /// so one array serves both layouts).
    hr_shift: Vec<Complex<T>>,
    /// Pupil-grid indices of the pixels of valid lenslets.
    valid_pixels: Vec<usize>,
}

/// Buffers of one interpolation.
#[derive(Clone)]
pub struct InterpolationScratch<T: Real = f64> {
    /// Rows `0..=N/2` of the zero-padded spectrum after the row transforms (`(N/2 + 1) × nh`).
    hr_rows: Vec<Complex<T>>,
    /// The `nL·P` needed columns, transposed and packed in pairs (`nL·P/2 × nh`).
    hr_cols: Vec<Complex<T>>,
    hr_scratch: Vec<Complex<T>>,
}

impl<T: Real> PupilInterpolator<T> {
    /// `samples_per_lenslet ≥ 1` (checked by the caller); `valid` is the `nL × nL` mask.
    pub fn new(grid: &ReconGrid, valid: &Array2<bool>, samples_per_lenslet: usize) -> Self {
        let (nl, n, p) = (grid.n_lenslets, grid.n(), samples_per_lenslet);
        let ifft_hr = FftPlanner::new().plan_fft_inverse(n * p);
        let delta = grid.pitch_m / (2.0 * p as f64);
        let mut hr_shift = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                let f = grid.freq_per_m(a) + grid.freq_per_m(b);
                hr_shift.push(crate::fft::complex(Complex64::from_polar(
                    1.0,
                    2.0 * PI * f * delta,
                )));
            }
        }
        let side = nl * p;
        let valid_pixels = (0..side * side)
            .filter(|&k| valid[[(k / side) / p, (k % side) / p]])
            .collect();
        Self {
            n,
            window: grid.window,
            samples: p,
            side,
            ifft_hr,
            hr_shift,
            valid_pixels,
        }
    }

    /// Side of the pupil pixel grid, `nL·P`.
    pub fn side(&self) -> usize {
        self.side
    }

    /// Buffers for one frame.
    pub fn make_scratch(&self) -> InterpolationScratch<T> {
        let (n, nh) = (self.n, self.n * self.samples);
        let z = Complex::new(T::zero(), T::zero());
        InterpolationScratch {
            hr_rows: vec![z; (n / 2 + 1) * nh],
            hr_cols: vec![z; self.side / 2 * nh],
            hr_scratch: vec![z; self.ifft_hr.get_inplace_scratch_len()],
        }
    }

    /// Phase on the pupil grid from `spectrum` (the phase spectrum scaled so the grid phase is
    /// `Re(IDFT(spectrum))`, transposed layout), piston removed over the pixels of valid lenslets.
    ///
    /// # Panics
    /// If `out` is not `(nL·P)²` long.
    pub fn interpolate(
        &self,
        spectrum: &[Complex<T>],
        s: &mut InterpolationScratch<T>,
        out: &mut [T],
    ) {
        let (n, p) = (self.n, self.samples);
        let nh = n * p;
        let side = self.side;
        let off = self.window * p;
        assert_eq!(out.len(), side * side, "pupil phase must be (nL·P)²");
        // Zero-padded interpolation `Re(IDFT_nh(E))`, `E = embed(φ̃·shift)`, computed as the
        // IDFT of the Hermitian part `E_h(k) = ½(E(k) + conj(E(−k)))` (equal to it: Re takes the
        // Hermitian part; only the Nyquist lines are not Hermitian already). Its sparsity and
        // symmetry: only rows |u| ≤ N/2 are non-zero and rows −u are conjugates of rows u
        // (N/2 + 1 row transforms); every pupil column is Hermitian, so two real columns share one
        // complex transform (nL·P/2 column transforms) — instead of 2·nh transforms of the square.
        let h = (n / 2) as i64;
        let zero = Complex::new(T::zero(), T::zero());
        let half: T = real(0.5);
        let x = |u: i64, v: i64| -> Complex<T> {
            if u < -h || u >= h || v < -h || v >= h {
                return zero;
            }
            let k = fft_position(v, n) * n + fft_position(u, n); // transposed layout
            spectrum[k] * self.hr_shift[k]
        };
        s.hr_rows.fill(zero);
        for u in 0..=h {
            let row = &mut s.hr_rows[u as usize * nh..(u as usize + 1) * nh];
            for v in -h..=h {
                row[fft_position(v, nh)] = (x(u, v) + x(-u, -v).conj()) * half;
            }
        }
        self.ifft_hr
            .process_with_scratch(&mut s.hr_rows, &mut s.hr_scratch);
        let t = |u: i64, col: usize| -> Complex<T> {
            let z = s.hr_rows[u.unsigned_abs() as usize * nh + col];
            if u >= 0 { z } else { z.conj() }
        };
        // N = nL + 2n is even, so nL and the pupil side nL·P are even: columns pair up exactly.
        let pairs = side / 2;
        s.hr_cols.fill(zero);
        let i = Complex::new(T::zero(), T::one());
        for j in 0..pairs {
            let (c1, c2) = (off + 2 * j, off + 2 * j + 1);
            let col = &mut s.hr_cols[j * nh..(j + 1) * nh];
            for u in -h..=h {
                col[fft_position(u, nh)] = t(u, c1) + i * t(u, c2);
            }
        }
        self.ifft_hr
            .process_with_scratch(&mut s.hr_cols, &mut s.hr_scratch);
        // Eight output rows at a time: the writes fill eight cache lines in step instead of
        // touching one line per element.
        for i0 in (0..side).step_by(8) {
            let i1 = (i0 + 8).min(side);
            for j in 0..pairs {
                let col = &s.hr_cols[j * nh + off + i0..j * nh + off + i1];
                for (a, z) in col.iter().enumerate() {
                    let o = (i0 + a) * side + 2 * j;
                    let pair = &mut out[o..o + 2];
                    pair[0] = z.re;
                    pair[1] = z.im;
                }
            }
        }
        self.remove_piston(out);
    }

    /// Subtracts the mean over the pixels of valid lenslets from a pupil-grid phase.
    pub fn remove_piston(&self, out: &mut [T]) {
        let sum = self
            .valid_pixels
            .iter()
            .fold(T::zero(), |acc, &k| acc + out[k]);
        let mean = sum / real(self.valid_pixels.len() as f64);
        out.iter_mut().for_each(|v| *v = *v - mean);
    }

    /// Pupil samples per lenslet `P`.
    pub fn samples_per_lenslet(&self) -> usize {
        self.samples
    }
}
