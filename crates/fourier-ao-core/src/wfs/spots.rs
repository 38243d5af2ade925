//! Shack–Hartmann spot optics (OOMAO `lensletArray` defaults, paper Table 1): per lenslet a
//! Nyquist-sampled spot, pixel `λ/2d`, `n_det × n_det` pixels (field of view `n_det·λ/2d`), centred
//! between the four central pixels. Coarser detector pixels of `b·λ/2d` (OOPAO's default
//! non-Shannon SH: `b = 2`, pixels of `λ/d`) integrate `b × b` Nyquist samples of a spot computed
//! on `b·n_det` pixels (OOPAO bins the same way).
//!
//! `I[p][q] = |Σ_{j,k} E[j][k] e^{−2πi(ν_p j + ν_q k)}|²/M²` with `M = 2P` (a 2× zero-padded FFT
//! of the lenslet's `P × P` field, photon conserving before the crop) and
//! `ν_p = (p − (n_det − 1)/2)/M` cycles per pupil sample (rows = y).

use crate::fastmath::{nonzero_runs, phasors};
use ndarray::Array2;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Largest lenslet field side `P` and detector side `n_det` the spot kernel takes (the paper: 6 and 6).
pub const MAX_SPOT_SIDE: usize = 32;

/// Planned spot optics for one pupil: DFT matrices and the field amplitude.
#[derive(Debug, Clone)]
pub struct SpotOptics {
    n_lenslets: usize,
    pupil_px: usize,
    detector_pixels: usize,
    /// Nyquist samples binned into one detector pixel along each axis (1: pixel `λ/2d`).
    binning: usize,
    /// `b·n_det × P` DFT matrix `W[a][j] = e^{−2πi ν_a j}`, real and imaginary parts.
    dft_re: Vec<f64>,
    dft_im: Vec<f64>,
    /// Its transpose (`P × n_det`), for the second (column) stage.
    dft_t_re: Vec<f64>,
    dft_t_im: Vec<f64>,
    /// Field amplitude per pupil pixel, `sqrt(photons per pixel)·transmission`.
    amplitude: Array2<f64>,
    /// The runs of lit pixels (non-zero amplitude); the field elsewhere stays zero.
    lit: Vec<std::ops::Range<usize>>,
}

/// The complex field `A e^{iφ}` on the whole pupil grid (real, imaginary parts) and one spot.
#[derive(Debug, Clone)]
pub struct FieldScratch {
    field_re: Vec<f64>,
    field_im: Vec<f64>,
    /// One lenslet's spot on the detector pixels.
    pub spot: Vec<f64>,
    /// The Nyquist-sampled spot before binning (empty without binning).
    fine: Vec<f64>,
}

impl SpotOptics {
    /// `pupil` on the `nL·P` grid; `photons_per_lenslet` of a fully lit lenslet; detector pixels
    /// of `binning·λ/2d`. Sizes `P` and `binning·n_det` must be in `1..=MAX_SPOT_SIDE` (checked by
    /// the sensor).
    pub fn new(
        pupil: &Array2<f64>,
        n_lenslets: usize,
        detector_pixels: usize,
        photons_per_lenslet: f64,
        binning: usize,
    ) -> Self {
        let npx = pupil.nrows();
        let p = npx / n_lenslets;
        let nd = detector_pixels * binning;
        assert!(
            (1..=MAX_SPOT_SIDE).contains(&p) && (1..=MAX_SPOT_SIDE).contains(&nd),
            "SH sizes P = {p}, n_det = {nd} outside 1..={MAX_SPOT_SIDE} (validated by the caller)"
        );
        let m = 2.0 * p as f64;
        let w = |a: usize, j: usize| {
            let nu = (a as f64 - (nd as f64 - 1.0) / 2.0) / m;
            Complex64::from_polar(1.0, -2.0 * PI * nu * j as f64)
        };
        let dft: Vec<Complex64> = (0..nd * p).map(|i| w(i / p, i % p)).collect();
        let dft_t: Vec<Complex64> = (0..p * nd).map(|i| w(i % nd, i / nd)).collect();
        let per_px = photons_per_lenslet / (p * p) as f64;
        let amplitude = pupil.mapv(|t| (t * per_px).sqrt());
        let lit = nonzero_runs(amplitude.as_slice().expect("standard layout"), usize::MAX);
        Self {
            n_lenslets,
            pupil_px: npx,
            detector_pixels,
            binning,
            dft_re: dft.iter().map(|z| z.re).collect(),
            dft_im: dft.iter().map(|z| z.im).collect(),
            dft_t_re: dft_t.iter().map(|z| z.re).collect(),
            dft_t_im: dft_t.iter().map(|z| z.im).collect(),
            amplitude,
            lit,
        }
    }

    /// Detector pixels per lenslet side.
    pub fn detector_pixels(&self) -> usize {
        self.detector_pixels
    }

    /// Buffers for one frame.
    pub fn make_scratch(&self) -> FieldScratch {
        let nd = self.detector_pixels;
        let npx2 = self.pupil_px * self.pupil_px;
        let fine = if self.binning > 1 {
            (nd * self.binning).pow(2)
        } else {
            0
        };
        FieldScratch {
            field_re: vec![0.0; npx2],
            field_im: vec![0.0; npx2],
            spot: vec![0.0; nd * nd],
            fine: vec![0.0; fine],
        }
    }

    /// The field `A e^{iφ}` of a phase (radians at the WFS wavelength) on the whole pupil grid
    /// into `s` (vectorised passes over the lit pixels; the dark ones hold zeros, which give the
    /// spots the bits of `0·e^{iφ}`: a zero term never changes a sum that has a non-zero one).
    pub fn fill_field(&self, phase_rad: &Array2<f64>, s: &mut FieldScratch) {
        let amp = self.amplitude.as_slice().expect("standard layout");
        let ph = phase_rad.as_slice().expect("standard layout");
        for r in &self.lit {
            let (re, im) = (&mut s.field_re[r.clone()], &mut s.field_im[r.clone()]);
            phasors(&amp[r.clone()], &ph[r.clone()], 1.0, re, im);
        }
    }

    /// Spot of lenslet `(m, q)` (photons per pixel) from the field already in `s`, into `s.spot`.
    /// The usual geometries (6 samples, 6 pixels of λ/2d or of λ/d) get copies of the kernel
    /// with constant sizes, which the compiler unrolls.
    pub fn spot_from_field(&self, m: usize, q: usize, s: &mut FieldScratch) {
        let p = self.pupil_px / self.n_lenslets;
        let nd = self.detector_pixels;
        let b = self.binning;
        if b == 1 {
            crate::simd::avx2(
                #[inline(always)]
                || self.spot_sized(p, nd, m, q, &s.field_re, &s.field_im, &mut s.spot),
            );
            return;
        }
        let nf = nd * b;
        crate::simd::avx2(
            #[inline(always)]
            || self.spot_sized(p, nf, m, q, &s.field_re, &s.field_im, &mut s.fine),
        );
        // Each detector pixel integrates its b × b Nyquist samples: rows of the fine spot summed
        // in groups of b, then columns.
        for (a, row) in s.spot.chunks_exact_mut(nd).enumerate() {
            row.fill(0.0);
            for fine_row in s.fine[a * b * nf..(a + 1) * b * nf].chunks_exact(nf) {
                for (v, cell) in row.iter_mut().zip(fine_row.chunks_exact(b)) {
                    for x in cell {
                        *v += x;
                    }
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)] // the kernel's sizes, lenslet and buffers
    #[inline(always)]
    fn spot_sized(
        &self,
        p: usize,
        nd: usize,
        m: usize,
        q: usize,
        field_re: &[f64],
        field_im: &[f64],
        spot: &mut [f64],
    ) {
        if (p, nd) == (6, 6) {
            self.spot_kernel::<6, 6>(p, nd, m, q, field_re, field_im, spot);
        } else if (p, nd) == (6, 12) {
            // 6 pixels of λ/d (OOPAO's default): the Nyquist spot before binning.
            self.spot_kernel::<6, 12>(p, nd, m, q, field_re, field_im, spot);
        } else {
            self.spot_kernel::<MAX_SPOT_SIDE, MAX_SPOT_SIDE>(p, nd, m, q, field_re, field_im, spot);
        }
    }

    /// `S = W E Wᵀ` (separable 2-D DFT of the lenslet's `P × P` field), `spot = |S|²/(4P²)`, with
    /// `p ≤ MP`, `nd ≤ MD`. The intermediate lives in local arrays (no aliasing: the compiler keeps
    /// it in registers and vectorises when the sizes are constants).
    #[allow(clippy::too_many_arguments)] // the kernel's sizes, lenslet and buffers
    #[inline(always)]
    fn spot_kernel<const MP: usize, const MD: usize>(
        &self,
        p: usize,
        nd: usize,
        m: usize,
        q: usize,
        field_re: &[f64],
        field_im: &[f64],
        spot: &mut [f64],
    ) {
        let npx = self.pupil_px;
        let origin = m * p * npx + q * p;
        // T[a][k] = Σ_j W[a][j] E[j][k]  (rows → detector y)
        let mut tr = [[0.0; MP]; MD];
        let mut ti = [[0.0; MP]; MD];
        for j in 0..p {
            let row = origin + j * npx;
            let (er, ei) = (&field_re[row..row + p], &field_im[row..row + p]);
            for a in 0..nd {
                let (wr, wi) = (self.dft_re[a * p + j], self.dft_im[a * p + j]);
                for k in 0..p {
                    tr[a][k] += wr * er[k] - wi * ei[k];
                    ti[a][k] += wr * ei[k] + wi * er[k];
                }
            }
        }
        // S[a][b] = Σ_k T[a][k] W[b][k]
        let norm = 1.0 / (4.0 * (p * p) as f64);
        for a in 0..nd {
            let mut sr = [0.0; MD];
            let mut si = [0.0; MD];
            for k in 0..p {
                let (t_r, t_i) = (tr[a][k], ti[a][k]);
                let wr = &self.dft_t_re[k * nd..k * nd + nd];
                let wi = &self.dft_t_im[k * nd..k * nd + nd];
                for b in 0..nd {
                    sr[b] += t_r * wr[b] - t_i * wi[b];
                    si[b] += t_r * wi[b] + t_i * wr[b];
                }
            }
            for b in 0..nd {
                spot[a * nd + b] = (sr[b] * sr[b] + si[b] * si[b]) * norm;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spots from the field over the lit pixels have the bits of spots from the field over every
    /// pixel (`0·e^{iφ}` where dark), with and without binning.
    #[test]
    fn spots_from_the_lit_field_match_the_full_field_bit_for_bit() {
        let (nl, p) = (10, 6);
        let npx = nl * p;
        let pupil = Array2::from_shape_fn((npx, npx), |(i, j)| {
            let r = ((j as f64 - 29.5).powi(2) + (i as f64 - 29.5).powi(2)).sqrt();
            if !(5.0..=29.0).contains(&r) {
                0.0
            } else if r > 28.0 {
                0.3
            } else {
                1.0
            }
        });
        let phase = Array2::from_shape_fn((npx, npx), |(i, j)| {
            ((i * 7919 + j * 104_729) % 1000) as f64 * 0.006 - 3.0
        });
        for binning in [1, 2] {
            let optics = SpotOptics::new(&pupil, nl, 6, 226.0, binning);
            let (mut lit, mut full) = (optics.make_scratch(), optics.make_scratch());
            optics.fill_field(&phase, &mut lit);
            let amp = optics.amplitude.as_slice().expect("standard layout");
            let ph = phase.as_slice().expect("standard layout");
            phasors(amp, ph, 1.0, &mut full.field_re, &mut full.field_im);
            for (m, q) in (0..nl).flat_map(|m| (0..nl).map(move |q| (m, q))) {
                optics.spot_from_field(m, q, &mut lit);
                optics.spot_from_field(m, q, &mut full);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&lit.spot), bits(&full.spot), "lenslet ({m}, {q})");
            }
        }
    }
}
