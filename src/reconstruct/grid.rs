//! The reconstruction grid (paper §2–3): `nL × nL` lenslets padded by an extension window of `n`
//! points on every side to `N = nL + 2n` (even, so the waffle frequency `−1/2d` is one bin).
//!
//! Conventions, stated once:
//! - arrays are row-major `[row = y][col = x]`;
//! - slope sample `(m, n)` is the phase difference across lenslet `(m, n)` in radians (at the WFS
//!   wavelength), centred on the lenslet; phase sample `(m, n)` sits at the lenslet's lower-left
//!   **corner**, half a pitch before the slope in x and y (the `e^{iπd(fx+fy)}` factor of every filter);
//! - frequencies `f = k/(N d)` cycles/m with signed `k ∈ [−N/2, N/2)` in FFT order.

use super::ReconError;
use crate::fft::signed_index;
use ndarray::Array2;

/// Geometry of one reconstructor: lenslets, window, pitch and WFS pixels per lenslet.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconGrid {
    /// Lenslets across the pupil, `nL`.
    pub n_lenslets: usize,
    /// Extension window `n`: grid points added on each side.
    pub window: usize,
    /// Lenslet pitch `d` in metres.
    pub pitch_m: f64,
    /// WFS detector pixels per lenslet `P` (the Rigaut filter's `d_px = d/P`; the pupil-grid output
    /// has `P` samples per lenslet).
    pub pixels_per_lenslet: usize,
}

impl ReconGrid {
    pub fn new(
        n_lenslets: usize,
        window: usize,
        pitch_m: f64,
        pixels_per_lenslet: usize,
    ) -> Result<Self, ReconError> {
        if n_lenslets < 2 {
            return Err(ReconError::Invalid(format!(
                "need at least 2 lenslets, got {n_lenslets}"
            )));
        }
        if !(n_lenslets + 2 * window).is_multiple_of(2) {
            return Err(ReconError::Invalid(format!(
                "grid N = nL + 2·window = {} + 2·{} = {} is odd; the waffle frequency needs an even N \
                 (use an even number of lenslets)",
                n_lenslets,
                window,
                n_lenslets + 2 * window
            )));
        }
        if !(pitch_m.is_finite() && pitch_m > 0.0) {
            return Err(ReconError::Invalid(format!(
                "lenslet pitch must be > 0 m, got {pitch_m}"
            )));
        }
        if pixels_per_lenslet < 2 {
            return Err(ReconError::Invalid(format!(
                "pixels per lenslet must be ≥ 2 (the difference is taken over d − d/P), got {pixels_per_lenslet}"
            )));
        }
        Ok(Self {
            n_lenslets,
            window,
            pitch_m,
            pixels_per_lenslet,
        })
    }

    /// Grid size `N = nL + 2n`.
    pub fn n(&self) -> usize {
        self.n_lenslets + 2 * self.window
    }

    /// Averaging length of the Rigaut filter, `d_av = d − d/P` (metres).
    pub fn averaging_length_m(&self) -> f64 {
        self.pitch_m * (1.0 - 1.0 / self.pixels_per_lenslet as f64)
    }

    /// Spatial frequency (cycles/m) of FFT-order index `k`.
    pub fn freq_per_m(&self, k: usize) -> f64 {
        let n = self.n();
        signed_index(k, n) as f64 / (n as f64 * self.pitch_m)
    }

    /// Pads an `nL × nL` array into the `N × N` grid (zeros in the window).
    pub fn pad<T: Copy + Default>(&self, a: &Array2<T>) -> Array2<T> {
        let (nl, w, n) = (self.n_lenslets, self.window, self.n());
        let mut out = Array2::from_elem((n, n), T::default());
        for m in 0..nl {
            for q in 0..nl {
                out[[m + w, q + w]] = a[[m, q]];
            }
        }
        out
    }
}

/// Valid lenslets of a centred circular pupil of diameter `nL·d` (optional central obstruction
/// as a fraction of the diameter): a lenslet is valid when the fraction of its `P × P` pixels whose
/// centres fall inside the annulus is at least `min_fraction` (0.5 in the paper's set-up).
pub fn circular_valid_lenslets(
    n_lenslets: usize,
    pixels_per_lenslet: usize,
    obstruction: f64,
    min_fraction: f64,
) -> Array2<bool> {
    let pupil = crate::optics::circular_pupil(n_lenslets * pixels_per_lenslet, obstruction);
    valid_from_pupil(&pupil, n_lenslets, min_fraction)
}

/// Valid lenslets from a pupil transmission map sampled `P` pixels per lenslet.
pub fn valid_from_pupil(pupil: &Array2<f64>, n_lenslets: usize, min_fraction: f64) -> Array2<bool> {
    let p = pupil.nrows() / n_lenslets;
    let mut valid = Array2::from_elem((n_lenslets, n_lenslets), false);
    for m in 0..n_lenslets {
        for q in 0..n_lenslets {
            let mut s = 0.0;
            for i in 0..p {
                for j in 0..p {
                    s += pupil[[m * p + i, q * p + j]];
                }
            }
            valid[[m, q]] = s / (p * p) as f64 >= min_fraction;
        }
    }
    valid
}
