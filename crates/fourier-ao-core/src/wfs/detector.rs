//! The WFS detector (OOMAO `detector.readOut`): Poisson photon noise, then Gaussian read noise, per
//! pixel, in electrons (quantum efficiency 1, no background).

use crate::fastmath::exp_neg;
use rand::Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};

/// Photon and read noise of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    /// Add photon and read noise (off: the noise-free intensity).
    pub noise: bool,
    /// Gaussian read noise, electrons rms per pixel.
    pub read_noise_e: f64,
}

impl Detector {
    /// Replaces the intensities of `pixels` (photons) by a noisy read-out; `exp_buf` is scratch
    /// of the same length (`e^{−λ}` of each pixel for the Poisson search, computed vectorised).
    pub fn read_out(&self, pixels: &mut [f64], exp_buf: &mut [f64], rng: &mut impl Rng) {
        if !self.noise {
            return;
        }
        crate::simd::avx2(
            #[inline(always)]
            || {
                for (e, &l) in exp_buf.iter_mut().zip(pixels.iter()) {
                    *e = exp_neg(l);
                }
            },
        );
        for (px, &p0) in pixels.iter_mut().zip(exp_buf.iter()) {
            let photons = poisson_from(*px, p0, rng);
            let read: f64 = rng.sample(StandardNormal);
            *px = photons + self.read_noise_e * read;
        }
    }
}

/// A Poisson deviate of mean `lambda`: inversion by sequential search for `λ < 30` (one uniform,
/// exact), `rand_distr`'s PTRS sampler above.
pub fn poisson(lambda: f64, rng: &mut impl Rng) -> f64 {
    poisson_from(lambda, (-lambda).exp(), rng)
}

/// [`poisson`] with `p0 = e^{−λ}` given (computed for a whole spot at once).
fn poisson_from(lambda: f64, p0: f64, rng: &mut impl Rng) -> f64 {
    if lambda <= 0.0 {
        return 0.0;
    }
    if lambda >= 30.0 {
        return Poisson::new(lambda)
            .map(|d| d.sample(rng))
            .unwrap_or(lambda);
    }
    let u: f64 = rng.random();
    let mut p = p0;
    let mut cdf = p;
    let mut k = 0;
    while u > cdf && k < POISSON_MAX_K {
        k += 1;
        p *= lambda * RECIPROCALS[k];
        cdf += p;
    }
    k as f64
}

/// Cut-off of the inversion search (unreachable in practice for `λ < 30`: `P(k > 200) < 10⁻⁹⁰`).
const POISSON_MAX_K: usize = 200;

/// `1/k` for the inversion search (a multiply instead of a divide per step).
const RECIPROCALS: [f64; POISSON_MAX_K + 1] = {
    let mut r = [0.0; POISSON_MAX_K + 1];
    let mut k = 1;
    while k <= POISSON_MAX_K {
        r[k] = 1.0 / k as f64;
        k += 1;
    }
    r
};
