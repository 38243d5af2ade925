//! Diffractive Shack–Hartmann (OOMAO `shackHartmann` defaults, paper Table 1): per lenslet a
//! Nyquist-sampled spot (pixel `λ/2d`, `n_det × n_det` pixels, field of view `n_det·λ/2d`, centred
//! between the four central pixels), Poisson photon noise and Gaussian read noise, centre-of-gravity
//! centroiding, reference slopes from a flat wave-front and a gain calibration so that slopes are
//! phase differences across `d` in radians.
//!
//! Spot: `I[p][q] = |Σ_{j,k} E[j][k] e^{−2πi(ν_p j + ν_q k)}|²/M²` with `M = 2P` (a 2× zero-padded
//! FFT of the lenslet's `P × P` field, photon conserving before the crop) and
//! `ν_p = (p − (n_det − 1)/2)/M` cycles per pupil sample (rows = y).

use ndarray::Array2;
use num_complex::Complex64;
use rand::Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use std::f64::consts::PI;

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
    /// `n_det × P` DFT matrix.
    dft: Vec<Complex64>,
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
    field: Vec<Complex64>,
    tmp: Vec<Complex64>,
    pub spot: Vec<f64>,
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
        let m = 2.0 * p as f64;
        let mut dft = Vec::with_capacity(nd * p);
        for a in 0..nd {
            let nu = (a as f64 - (nd as f64 - 1.0) / 2.0) / m;
            for j in 0..p {
                dft.push(Complex64::from_polar(1.0, -2.0 * PI * nu * j as f64));
            }
        }
        let per_px = settings.photons_per_lenslet / (p * p) as f64;
        let amplitude = pupil.mapv(|t| (t * per_px).sqrt());
        let mut sh = Self {
            n_lenslets,
            pupil_px: npx,
            settings,
            dft,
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
        let p = self.pupil_px / self.n_lenslets;
        let nd = self.settings.detector_pixels;
        ShScratch {
            field: vec![Complex64::new(0.0, 0.0); p * p],
            tmp: vec![Complex64::new(0.0, 0.0); nd * p],
            spot: vec![0.0; nd * nd],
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
        for ((m, q), &v) in self.valid.indexed_iter() {
            if v {
                self.spot(phase, m, q, s);
                let (x, y) = centre_of_gravity(&s.spot, self.settings.detector_pixels, 0.0);
                cx[[m, q]] = x;
                cy[[m, q]] = y;
            }
        }
        (cx, cy)
    }

    /// Noise-free spot of lenslet `(m, q)` into `s.spot` (photons per pixel).
    pub fn spot(&self, phase_rad: &Array2<f64>, m: usize, q: usize, s: &mut ShScratch) {
        let p = self.pupil_px / self.n_lenslets;
        let nd = self.settings.detector_pixels;
        let npx = self.pupil_px;
        let amp = self.amplitude.as_slice().expect("standard layout");
        let ph = phase_rad.as_slice().expect("standard layout");
        for j in 0..p {
            let row = (m * p + j) * npx + q * p;
            for k in 0..p {
                let a = amp[row + k];
                let (sn, cs) = ph[row + k].sin_cos();
                s.field[j * p + k] = Complex64::new(a * cs, a * sn);
            }
        }
        // tmp[a][k] = Σ_j W[a][j] E[j][k]  (rows → detector y)
        for a in 0..nd {
            let w = &self.dft[a * p..a * p + p];
            for k in 0..p {
                let (mut re, mut im) = (0.0, 0.0);
                for (j, x) in w.iter().enumerate() {
                    let y = s.field[j * p + k];
                    re += x.re * y.re - x.im * y.im;
                    im += x.re * y.im + x.im * y.re;
                }
                s.tmp[a * p + k] = Complex64::new(re, im);
            }
        }
        let norm = 1.0 / (4.0 * (p * p) as f64);
        for a in 0..nd {
            let t = &s.tmp[a * p..a * p + p];
            for b in 0..nd {
                let w = &self.dft[b * p..b * p + p];
                let (mut re, mut im) = (0.0, 0.0);
                for k in 0..p {
                    re += t[k].re * w[k].re - t[k].im * w[k].im;
                    im += t[k].re * w[k].im + t[k].im * w[k].re;
                }
                s.spot[a * nd + b] = (re * re + im * im) * norm;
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
        for ((m, q), &v) in self.valid.indexed_iter() {
            if !v {
                sx[[m, q]] = 0.0;
                sy[[m, q]] = 0.0;
                continue;
            }
            self.spot(phase_rad, m, q, s);
            if self.settings.noise {
                for px in s.spot.iter_mut() {
                    let photons = poisson(*px, rng);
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
    if lambda <= 0.0 {
        return 0.0;
    }
    if lambda >= 30.0 {
        return Poisson::new(lambda)
            .map(|d| d.sample(rng))
            .unwrap_or(lambda);
    }
    let u: f64 = rng.random();
    let mut p = (-lambda).exp();
    let mut cdf = p;
    let mut k = 0.0;
    while u > cdf && k < 200.0 {
        k += 1.0;
        p *= lambda / k;
        cdf += p;
    }
    k
}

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
