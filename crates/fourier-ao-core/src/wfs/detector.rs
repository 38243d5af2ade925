//! The WFS detector (OOMAO `detector.readOut`): Poisson photon noise, then Gaussian read noise, per
//! pixel, in electrons (quantum efficiency 1, no background).
//!
//! The read-out runs in two passes that give exactly the bits of the one-pass reference
//! ([`Detector::read_out_reference`]): the random draws in the reference's order (one uniform or
//! one `rand_distr` Poisson sample, then one normal, per pixel) from the generator's own words
//! computed eight blocks at a time ([`WideStream`], taken up once per frame), then the inversion
//! searches of four pixels at once, each lane doing the reference's products and sums in its
//! order.

use crate::fastmath::exp_neg;
use crate::random::{SimRng, WideStream};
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

/// Buffers of one read-out, as long as its pixels (grown on demand).
#[derive(Debug, Clone, Default)]
pub struct ReadoutScratch {
    /// `e^{−λ}` of every pixel (the Poisson search's first term), computed vectorised.
    exp_neg: Vec<f64>,
    /// The uniform deviate of each searched pixel (0 elsewhere: its search stops at once).
    uniform: Vec<f64>,
    /// The photon count of each pixel not searched (`λ ≤ 0` or `λ ≥ 30`), NaN where searched.
    fixed: Vec<f64>,
    /// The normal deviate of each pixel's read noise.
    normal: Vec<f64>,
}

impl ReadoutScratch {
    fn fit(&mut self, n: usize) {
        for v in [
            &mut self.exp_neg,
            &mut self.uniform,
            &mut self.fixed,
            &mut self.normal,
        ] {
            v.resize(n, 0.0);
        }
    }
}

/// Below this mean the photon count is drawn by inversion (one uniform), above by `rand_distr`.
const INVERSION_MAX_LAMBDA: f64 = 30.0;

impl Detector {
    /// Replaces the intensities of `pixels` (photons) by a noisy read-out.
    pub fn read_out(&self, pixels: &mut [f64], s: &mut ReadoutScratch, rng: &mut SimRng) {
        if !self.noise {
            return;
        }
        let mut stream = WideStream::at(rng);
        self.read_out_from(pixels, s, &mut stream);
        stream.hand_back(rng);
    }

    /// [`Detector::read_out`] drawing from `stream` (a frame's spots read out in turn from one
    /// stream: the words the generator would give them).
    pub fn read_out_from(
        &self,
        pixels: &mut [f64],
        s: &mut ReadoutScratch,
        stream: &mut WideStream,
    ) {
        if !self.noise {
            return;
        }
        let n = pixels.len();
        s.fit(n);
        crate::simd::avx2(
            #[inline(always)]
            || {
                for (e, &l) in s.exp_neg.iter_mut().zip(pixels.iter()) {
                    *e = exp_neg(l);
                }
            },
        );
        // The draws, in the reference's order.
        for (i, &l) in pixels.iter().enumerate() {
            (s.uniform[i], s.fixed[i]) = if l <= 0.0 {
                (0.0, 0.0)
            } else if l >= INVERSION_MAX_LAMBDA {
                (0.0, poisson_rand_distr(l, stream))
            } else {
                (stream.random(), f64::NAN)
            };
            s.normal[i] = stream.sample(StandardNormal);
        }
        let quads = n / LANES * LANES;
        crate::simd::avx2(
            #[inline(always)]
            || {
                for q in (0..quads).step_by(LANES) {
                    let lane =
                        |v: &[f64]| -> [f64; LANES] { v[q..q + LANES].try_into().expect("LANES") };
                    let k = search_lanes(lane(pixels), lane(&s.exp_neg), lane(&s.uniform));
                    for (l, &k) in k.iter().enumerate() {
                        pixels[q + l] = k;
                    }
                }
            },
        );
        let tail = pixels[quads..].iter_mut().zip(&s.exp_neg[quads..]);
        for ((px, &p0), &u) in tail.zip(&s.uniform[quads..]) {
            *px = search(*px, p0, u);
        }
        for ((px, &fixed), &read) in pixels.iter_mut().zip(&s.fixed).zip(&s.normal) {
            let photons = if fixed.is_nan() { *px } else { fixed };
            *px = photons + self.read_noise_e * read;
        }
    }

    /// The one-pass read-out [`Detector::read_out`] reproduces bit for bit (`exp_buf` as long as
    /// `pixels`).
    pub fn read_out_reference(&self, pixels: &mut [f64], exp_buf: &mut [f64], rng: &mut impl Rng) {
        if !self.noise {
            return;
        }
        for (e, &l) in exp_buf.iter_mut().zip(pixels.iter()) {
            *e = exp_neg(l);
        }
        for (px, &p0) in pixels.iter_mut().zip(exp_buf.iter()) {
            let photons = poisson_from(*px, p0, rng);
            let read: f64 = rng.sample(StandardNormal);
            *px = photons + self.read_noise_e * read;
        }
    }
}

/// A Poisson deviate of mean `lambda`: inversion by sequential search for `λ < 30` (one uniform,
/// exact), `rand_distr`'s sampler above.
pub fn poisson(lambda: f64, rng: &mut impl Rng) -> f64 {
    poisson_from(lambda, (-lambda).exp(), rng)
}

/// [`poisson`] with `p0 = e^{−λ}` given (computed for a whole spot at once).
fn poisson_from(lambda: f64, p0: f64, rng: &mut impl Rng) -> f64 {
    if lambda <= 0.0 {
        return 0.0;
    }
    if lambda >= INVERSION_MAX_LAMBDA {
        return poisson_rand_distr(lambda, rng);
    }
    search(lambda, p0, rng.random())
}

/// `rand_distr`'s Poisson sample of mean `lambda` (`λ` itself where it refuses one).
fn poisson_rand_distr(lambda: f64, rng: &mut impl Rng) -> f64 {
    Poisson::new(lambda)
        .map(|d| d.sample(rng))
        .unwrap_or(lambda)
}

/// The inversion: the least `k` with `u ≤ Σ_{j≤k} p_j`, `p_0 = e^{−λ}`, `p_j = p_{j−1}·λ/j`.
#[inline(always)]
fn search(lambda: f64, p0: f64, u: f64) -> f64 {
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

/// [`search`] of [`LANES`] pixels in step: every lane that has not stopped takes the same step
/// `k` (the same products and sums as alone), so the lanes run until the longest search ends. A
/// stopped lane goes on adding non-negative terms to its sum, which keeps it stopped; only its
/// count is held.
#[inline(always)]
fn search_lanes(lambda: [f64; LANES], p0: [f64; LANES], u: [f64; LANES]) -> [f64; LANES] {
    let (mut p, mut cdf, mut k) = (p0, p0, [0.0; LANES]);
    for &r in &RECIPROCALS[1..] {
        let on: [bool; LANES] = std::array::from_fn(|l| u[l] > cdf[l]);
        if on == [false; LANES] {
            break;
        }
        for l in 0..LANES {
            p[l] *= lambda[l] * r;
            cdf[l] += p[l];
            k[l] += if on[l] { 1.0 } else { 0.0 };
        }
    }
    k
}

/// Pixels searched in step (one AVX2 register of f64).
const LANES: usize = 4;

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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The two-pass read-out gives the one-pass reference's bits and leaves the stream where the
    /// reference leaves it, over faint, bright, zero, NaN and odd-length frames.
    #[test]
    fn read_out_matches_its_reference_bit_for_bit() {
        let det = Detector {
            noise: true,
            read_noise_e: 1.3,
        };
        let mut s = ReadoutScratch::default();
        let mut draw = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for len in [1, 3, 4, 8, 36, 37, 144] {
            for scale in [0.01, 0.7, 5.0, 29.9, 30.0, 80.0] {
                let lambda: Vec<f64> = (0..len)
                    .map(|i| match i % 11 {
                        0 => 0.0,
                        5 => -1.0,
                        7 if len > 36 => f64::NAN,
                        _ => scale * draw.random::<f64>() * 2.0,
                    })
                    .collect();
                let mut a = lambda.clone();
                let mut b = lambda.clone();
                let mut exp = vec![0.0; len];
                let mut ra = rand_chacha::ChaCha8Rng::seed_from_u64(len as u64);
                let mut rb = ra.clone();
                det.read_out(&mut a, &mut s, &mut ra);
                det.read_out_reference(&mut b, &mut exp, &mut rb);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "len {len}, scale {scale}");
                assert_eq!(ra.random::<u64>(), rb.random::<u64>(), "stream position");
            }
        }
    }
}
