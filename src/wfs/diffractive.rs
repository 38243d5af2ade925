//! Diffractive Shack–Hartmann (OOMAO `shackHartmann` defaults, paper Table 1): per lenslet a
//! Nyquist-sampled spot (pixel `λ/2d`, `n_det × n_det` pixels, field of view `n_det·λ/2d`, centred
//! between the four central pixels), Poisson photon noise and Gaussian read noise, centre-of-gravity
//! centroiding, reference slopes from a flat wave-front and a gain calibration so that slopes are
//! phase differences across `d` in radians.
//!
//! Spot: `I[p][q] = |Σ_{j,k} E[j][k] e^{−2πi(ν_p j + ν_q k)}|²/M²` with `M = 2P` (a 2× zero-padded
//! FFT of the lenslet's `P × P` field, photon conserving before the crop) and
//! `ν_p = (p − (n_det − 1)/2)/M` cycles per pupil sample (rows = y).

use crate::fastmath::{exp_neg, phasors};
use ndarray::Array2;
use num_complex::Complex64;
use rand::Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use std::f64::consts::PI;

/// Largest lenslet field side `P` and detector side `n_det` the SH kernel takes (the paper: 6 and 6).
pub const MAX_SPOT_SIDE: usize = 32;

/// Detector and centroiding settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShSettings {
    /// Detector pixels across one lenslet (6: field of view 3λ/d).
    pub detector_pixels: usize,
    /// Photons per fully illuminated lenslet per frame (226 for magnitude 8 in V at 1 kHz).
    pub photons_per_lenslet: f64,
    /// Gaussian read noise, electrons rms per pixel.
    pub read_noise_e: f64,
    /// Add photon and read noise.
    pub noise: bool,
    /// Pixels below this many electrons are set to zero before the centre of gravity (0 = none).
    pub threshold_e: f64,
}

/// A planned diffractive SH for one pupil: DFT matrices, valid lenslets, calibration.
#[derive(Debug, Clone)]
pub struct DiffractiveSh {
    pub n_lenslets: usize,
    pub pupil_px: usize,
    pub settings: ShSettings,
    /// `n_det × P` DFT matrix `W[a][j] = e^{−2πi ν_a j}`, real and imaginary parts.
    dft_re: Vec<f64>,
    dft_im: Vec<f64>,
    /// Its transpose (`P × n_det`), for the second (column) stage.
    dft_t_re: Vec<f64>,
    dft_t_im: Vec<f64>,
    valid: Array2<bool>,
    /// Field amplitude per pupil pixel, `sqrt(photons per pixel)·transmission`.
    amplitude: Array2<f64>,
    ref_x: Array2<f64>,
    ref_y: Array2<f64>,
    /// Radians of phase difference across `d` per pixel of centroid shift (`π` ideally, times the
    /// optical-gain calibration).
    pub rad_per_px: f64,
}

/// Per-frame buffers of the SH.
#[derive(Debug, Clone)]
pub struct ShScratch {
    /// Complex field `A e^{iφ}` on the whole pupil grid (real, imaginary parts).
    field_re: Vec<f64>,
    field_im: Vec<f64>,
    pub spot: Vec<f64>,
    /// `e^{−λ}` of every spot pixel (the Poisson search's first term).
    exp_neg: Vec<f64>,
}

impl DiffractiveSh {
    /// `pupil` is the transmission on the `nL·P` grid; `valid` the lenslets to process.
    pub fn new(
        pupil: &Array2<f64>,
        valid: &Array2<bool>,
        n_lenslets: usize,
        settings: ShSettings,
    ) -> Self {
        let npx = pupil.nrows();
        let p = npx / n_lenslets;
        let nd = settings.detector_pixels;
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
        let per_px = settings.photons_per_lenslet / (p * p) as f64;
        let amplitude = pupil.mapv(|t| (t * per_px).sqrt());
        let mut sh = Self {
            n_lenslets,
            pupil_px: npx,
            settings,
            dft_re: dft.iter().map(|z| z.re).collect(),
            dft_im: dft.iter().map(|z| z.im).collect(),
            dft_t_re: dft_t.iter().map(|z| z.re).collect(),
            dft_t_im: dft_t.iter().map(|z| z.im).collect(),
            valid: valid.clone(),
            amplitude,
            ref_x: Array2::zeros((n_lenslets, n_lenslets)),
            ref_y: Array2::zeros((n_lenslets, n_lenslets)),
            rad_per_px: PI,
        };
        sh.calibrate();
        sh
    }

    pub fn make_scratch(&self) -> ShScratch {
        let nd = self.settings.detector_pixels;
        let npx2 = self.pupil_px * self.pupil_px;
        ShScratch {
            field_re: vec![0.0; npx2],
            field_im: vec![0.0; npx2],
            spot: vec![0.0; nd * nd],
            exp_neg: vec![0.0; nd * nd],
        }
    }

    pub fn valid(&self) -> &Array2<bool> {
        &self.valid
    }

    /// Noise-free reference centroids for a flat wave-front, then the optical gain: the
    /// least-squares slope of the median x-centroid response to tilts of ±0.25 … ±1 rad across `d`
    /// (the linear operating range; OOMAO `gainCalibration` does the same with angle steps).
    fn calibrate(&mut self) {
        let flat = Array2::zeros((self.pupil_px, self.pupil_px));
        let mut s = self.make_scratch();
        let (cx, cy) = self.centroids_noise_free(&flat, &mut s);
        self.ref_x = cx;
        self.ref_y = cy;
        let p = (self.pupil_px / self.n_lenslets) as f64;
        let (mut num, mut den) = (0.0, 0.0);
        for a in [-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0] {
            let tilt =
                Array2::from_shape_fn((self.pupil_px, self.pupil_px), |(_, j)| a * j as f64 / p);
            let (x, _) = self.centroids_noise_free(&tilt, &mut s);
            let mut resp: Vec<f64> = self
                .valid
                .indexed_iter()
                .filter(|(_, v)| **v)
                .map(|((m, q), _)| x[[m, q]] - self.ref_x[[m, q]])
                .collect();
            resp.sort_by(|u, v| u.total_cmp(v));
            num += a * resp[resp.len() / 2];
            den += a * a;
        }
        self.rad_per_px = den / num;
    }

    fn centroids_noise_free(
        &self,
        phase: &Array2<f64>,
        s: &mut ShScratch,
    ) -> (Array2<f64>, Array2<f64>) {
        let mut cx = Array2::zeros((self.n_lenslets, self.n_lenslets));
        let mut cy = cx.clone();
        self.fill_field(phase, s);
        for ((m, q), &v) in self.valid.indexed_iter() {
            if v {
                self.spot_from_field(m, q, s);
                let (x, y) = centre_of_gravity(&s.spot, self.settings.detector_pixels, 0.0);
                cx[[m, q]] = x;
                cy[[m, q]] = y;
            }
        }
        (cx, cy)
    }

    /// The field `A e^{iφ}` on the whole pupil grid into `s.field_*` (one vectorised pass).
    fn fill_field(&self, phase_rad: &Array2<f64>, s: &mut ShScratch) {
        let amp = self.amplitude.as_slice().expect("standard layout");
        let ph = phase_rad.as_slice().expect("standard layout");
        phasors(amp, ph, 1.0, &mut s.field_re, &mut s.field_im);
    }

    /// Noise-free spot of lenslet `(m, q)` into `s.spot` (photons per pixel).
    pub fn spot(&self, phase_rad: &Array2<f64>, m: usize, q: usize, s: &mut ShScratch) {
        self.fill_field(phase_rad, s);
        self.spot_from_field(m, q, s);
    }

    /// Spot of lenslet `(m, q)` from the field already in `s`. The usual geometry (6 samples,
    /// 6 pixels) gets a copy of the kernel with constant sizes, which the compiler unrolls.
    fn spot_from_field(&self, m: usize, q: usize, s: &mut ShScratch) {
        let p = self.pupil_px / self.n_lenslets;
        let nd = self.settings.detector_pixels;
        crate::simd::avx2(|| self.spot_sized(p, nd, m, q, s));
    }

    #[inline(always)]
    fn spot_sized(&self, p: usize, nd: usize, m: usize, q: usize, s: &mut ShScratch) {
        if (p, nd) == (6, 6) {
            self.spot_kernel::<6, 6>(p, nd, m, q, s);
        } else {
            self.spot_kernel::<MAX_SPOT_SIDE, MAX_SPOT_SIDE>(p, nd, m, q, s);
        }
    }

    /// `S = W E Wᵀ` (separable 2-D DFT of the lenslet's `P × P` field), `spot = |S|²/(4P²)`, with
    /// `p ≤ MP`, `nd ≤ MD`. The intermediate lives in local arrays (no aliasing: the compiler keeps
    /// it in registers and vectorises when the sizes are constants).
    #[inline(always)]
    fn spot_kernel<const MP: usize, const MD: usize>(
        &self,
        p: usize,
        nd: usize,
        m: usize,
        q: usize,
        s: &mut ShScratch,
    ) {
        let npx = self.pupil_px;
        let origin = m * p * npx + q * p;
        // T[a][k] = Σ_j W[a][j] E[j][k]  (rows → detector y)
        let mut tr = [[0.0; MP]; MD];
        let mut ti = [[0.0; MP]; MD];
        for j in 0..p {
            let row = origin + j * npx;
            let (er, ei) = (&s.field_re[row..row + p], &s.field_im[row..row + p]);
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
                s.spot[a * nd + b] = (sr[b] * sr[b] + si[b] * si[b]) * norm;
            }
        }
    }

    /// Slopes (radians of phase difference across `d`, at the WFS wavelength) of a phase given in
    /// radians at the WFS wavelength on the pupil grid. Zero at invalid lenslets.
    pub fn measure(
        &self,
        phase_rad: &Array2<f64>,
        rng: &mut impl Rng,
        s: &mut ShScratch,
        sx: &mut Array2<f64>,
        sy: &mut Array2<f64>,
    ) {
        let nd = self.settings.detector_pixels;
        self.fill_field(phase_rad, s);
        for ((m, q), &v) in self.valid.indexed_iter() {
            if !v {
                sx[[m, q]] = 0.0;
                sy[[m, q]] = 0.0;
                continue;
            }
            self.spot_from_field(m, q, s);
            if self.settings.noise {
                let (spot, e) = (&s.spot, &mut s.exp_neg);
                crate::simd::avx2(|| {
                    for (e, &l) in e.iter_mut().zip(spot) {
                        *e = exp_neg(l);
                    }
                });
                for (px, &p0) in s.spot.iter_mut().zip(&s.exp_neg) {
                    let photons = poisson_from(*px, p0, rng);
                    let read: f64 = rng.sample(StandardNormal);
                    *px = photons + self.settings.read_noise_e * read;
                }
            }
            let (x, y) = centre_of_gravity(&s.spot, nd, self.settings.threshold_e);
            sx[[m, q]] = (x - self.ref_x[[m, q]]) * self.rad_per_px;
            sy[[m, q]] = (y - self.ref_y[[m, q]]) * self.rad_per_px;
        }
    }

    /// Linearised CoG noise variance (rad²) of one full lenslet: photon term `⟨(x−c)²⟩/n_ph` from
    /// the noise-free flat-wave-front spot and read term `σ_ron² Σ(x_j−c)²/n_ph²` over all pixels.
    pub fn analytic_noise_var_rad2(&self) -> f64 {
        let mut s = self.make_scratch();
        let flat = Array2::zeros((self.pupil_px, self.pupil_px));
        let (m, q) = (self.n_lenslets / 2, self.n_lenslets / 2);
        self.spot(&flat, m, q, &mut s);
        let nd = self.settings.detector_pixels;
        let total: f64 = s.spot.iter().sum();
        let (cx, _) = centre_of_gravity(&s.spot, nd, 0.0);
        let second: f64 = (0..nd * nd)
            .map(|k| s.spot[k] * ((k % nd) as f64 - cx).powi(2))
            .sum::<f64>()
            / total;
        let geometry: f64 = (0..nd * nd).map(|k| ((k % nd) as f64 - cx).powi(2)).sum();
        let var_px = second / total + self.settings.read_noise_e.powi(2) * geometry / total.powi(2);
        var_px * self.rad_per_px.powi(2)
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

/// Centre of gravity `(x, y)` in pixels (0 = centre of the first pixel) of an `n × n` spot, after
/// setting pixels below `threshold` to zero. Returns the geometric centre for an empty spot.
pub fn centre_of_gravity(spot: &[f64], n: usize, threshold: f64) -> (f64, f64) {
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (k, &v) in spot.iter().enumerate() {
        let v = if threshold > 0.0 && v < threshold {
            0.0
        } else {
            v
        };
        s += v;
        sx += v * (k % n) as f64;
        sy += v * (k / n) as f64;
    }
    if s.abs() < 1e-300 {
        ((n as f64 - 1.0) / 2.0, (n as f64 - 1.0) / 2.0)
    } else {
        (sx / s, sy / s)
    }
}
