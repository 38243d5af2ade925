//! The reconstruction grid (paper §2–3): `nL × nL` lenslets padded by an extension window of `n`
//! points on every side to `N = nL + 2n` (even, so the waffle frequency `−1/2d` is one bin).
//!
//! Conventions, stated once:
//! - arrays are row-major `[row = y][col = x]`;
//! - slope sample `(m, n)` is the phase difference across lenslet `(m, n)` in radians (at the WFS
//!   wavelength), centred on the lenslet; phase sample `(m, n)` sits at the lenslet's lower-left
//!   **corner**, half a pitch before the slope in x and y (the `e^{iπd(fx+fy)}` factor of every
//!   forward model);
//! - frequencies `f = k/(N d)` cycles/m with signed `k ∈ [−N/2, N/2)` in FFT order.

use super::ReconError;
use crate::fft::signed_index;
use ndarray::Array2;

/// Geometry of one reconstructor: lenslets, window and pitch (nothing of the sensor).
#[derive(Debug, Clone, PartialEq)]
pub struct ReconGrid {
    /// Lenslets across the pupil, `nL`.
    pub n_lenslets: usize,
    /// Extension window `n`: grid points added on each side.
    pub window: usize,
    /// Lenslet pitch `d` in metres.
    pub pitch_m: f64,
}

impl ReconGrid {
    /// The grid of `n_lenslets` per side, extension `window` on each side, lenslet pitch `pitch_m`.
    pub fn new(n_lenslets: usize, window: usize, pitch_m: f64) -> Result<Self, ReconError> {
        if n_lenslets < 2 {
            return Err(ReconError::TooFewLenslets(n_lenslets));
        }
        let n = n_lenslets + 2 * window;
        if !n.is_multiple_of(2) {
            return Err(ReconError::OddGrid {
                n_lenslets,
                window,
                n,
            });
        }
        if !(pitch_m.is_finite() && pitch_m > 0.0) {
            return Err(ReconError::BadPitch(pitch_m));
        }
        Ok(Self {
            n_lenslets,
            window,
            pitch_m,
        })
    }

    /// Grid size `N = nL + 2n`.
    pub fn n(&self) -> usize {
        self.n_lenslets + 2 * self.window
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
