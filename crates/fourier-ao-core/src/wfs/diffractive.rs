//! Diffractive Shack–Hartmann (OOMAO `shackHartmann` defaults, paper Table 1): lenslet geometry,
//! spot optics, detector and centroid estimator composed, with the reference slopes of a flat
//! wave-front and a gain calibration so that slopes are phase differences across `d` in radians.

use super::centroid::{CentroidEstimator, centre_of_gravity};
use super::detector::{Detector, ReadoutScratch};
use super::lenslets::LensletGeometry;
use super::spots::{FieldScratch, MAX_SPOT_SIDE, SpotOptics};
use crate::param::{ParamError, require};
use crate::random::{SimRng, WideStream};
use ndarray::Array2;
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
    /// Pixels below this fraction of the frame's brightest pixel (over all lenslets, after the
    /// read-out) are set to zero before the centre of gravity (OOPAO `threshold_cog`; 0 = none).
    pub threshold_relative: f64,
    /// Nyquist samples per detector pixel along each axis: 1 = pixels of `λ/2d` (the paper), 2 =
    /// `λ/d` (OOPAO's default non-Shannon sampling).
    pub binning: usize,
}

impl ShSettings {
    /// The settings' own ranges (the spot kernel's sizes, non-negative finite noise and flux).
    pub fn validate(&self) -> Result<(), ParamError> {
        let nd = self.detector_pixels;
        require((2..=MAX_SPOT_SIDE).contains(&nd), "detector_pixels", || {
            format!("must be in 2..={MAX_SPOT_SIDE}, got {nd}")
        })?;
        let b = self.binning;
        require(
            b >= 1 && nd * b <= MAX_SPOT_SIDE,
            "pixel_scale_lambda_over_d",
            || {
                format!(
                    "{} λ/d pixels need {} Nyquist samples across the field, at most {MAX_SPOT_SIDE}",
                    b as f64 / 2.0,
                    nd * b
                )
            },
        )?;
        require(
            (0.0..1.0).contains(&self.threshold_relative),
            "threshold_relative",
            || format!("must be in [0, 1), got {}", self.threshold_relative),
        )?;
        require(
            self.photons_per_lenslet >= 0.0 && self.photons_per_lenslet.is_finite(),
            "magnitude",
            || {
                format!(
                    "photons per lenslet must be finite and ≥ 0, got {}",
                    self.photons_per_lenslet
                )
            },
        )?;
        require(
            self.read_noise_e >= 0.0 && self.read_noise_e.is_finite(),
            "read_noise_e",
            || format!("must be ≥ 0, got {}", self.read_noise_e),
        )?;
        require(
            self.threshold_e >= 0.0 && self.threshold_e.is_finite(),
            "threshold_e",
            || format!("must be ≥ 0, got {}", self.threshold_e),
        )
    }
}

/// Checks that a lenslet of `P` pupil samples fits the spot kernel.
pub fn check_samples(samples_per_lenslet: usize) -> Result<(), ParamError> {
    require(
        (2..=MAX_SPOT_SIDE).contains(&samples_per_lenslet),
        "pixels_per_lenslet",
        || format!("must be in 2..={MAX_SPOT_SIDE}, got {samples_per_lenslet}"),
    )
}

/// A planned diffractive SH for one pupil.
#[derive(Debug, Clone)]
pub struct DiffractiveSh {
    /// Lenslets: valid set, illumination.
    pub geometry: LensletGeometry,
    /// Detector and centroiding settings.
    pub settings: ShSettings,
    /// The lenslet optics (spot transforms).
    pub optics: SpotOptics,
    /// The detector (photon and read noise).
    pub detector: Detector,
    /// The centre-of-gravity estimator with its references.
    pub estimator: CentroidEstimator,
}

/// Per-frame buffers of the SH.
#[derive(Debug, Clone)]
pub struct ShScratch {
    /// The field and spot buffers.
    pub field: FieldScratch,
    /// The detector's read-out buffers.
    readout: ReadoutScratch,
    /// Every valid lenslet's read-out spot (the relative threshold needs the frame's maximum).
    spots: Vec<f64>,
}

impl DiffractiveSh {
    /// `pupil` is the transmission on the `nL·P` grid of `geometry`.
    pub fn new(
        pupil: &Array2<f64>,
        geometry: &LensletGeometry,
        settings: ShSettings,
    ) -> Result<Self, ParamError> {
        settings.validate()?;
        check_samples(geometry.samples_per_lenslet)?;
        let nl = geometry.n_lenslets;
        let mut sh = Self {
            geometry: geometry.clone(),
            settings,
            optics: SpotOptics::new(
                pupil,
                nl,
                settings.detector_pixels,
                settings.photons_per_lenslet,
                settings.binning,
            ),
            detector: Detector {
                noise: settings.noise,
                read_noise_e: settings.read_noise_e,
            },
            estimator: CentroidEstimator::new(
                nl,
                settings.threshold_e,
                PI * settings.binning as f64,
            ),
        };
        sh.calibrate();
        Ok(sh)
    }

    /// Lenslets per side.
    pub fn n_lenslets(&self) -> usize {
        self.geometry.n_lenslets
    }

    /// Pupil grid side, pixels.
    pub fn pupil_px(&self) -> usize {
        self.geometry.pupil_px()
    }

    /// The `nL × nL` valid-lenslet mask.
    pub fn valid(&self) -> &Array2<bool> {
        &self.geometry.valid
    }

    /// Radians of phase difference across `d` per pixel of centroid shift (after calibration).
    pub fn rad_per_px(&self) -> f64 {
        self.estimator.rad_per_px
    }

    /// Buffers for one frame.
    pub fn make_scratch(&self) -> ShScratch {
        let nd = self.settings.detector_pixels;
        let spots = if self.settings.threshold_relative > 0.0 {
            self.geometry.valid.iter().filter(|&&v| v).count() * nd * nd
        } else {
            0
        };
        ShScratch {
            field: self.optics.make_scratch(),
            readout: ReadoutScratch::default(),
            spots: vec![0.0; spots],
        }
    }

    /// Noise-free reference centroids for a flat wave-front, then the optical gain: the
    /// least-squares slope of the median x-centroid response to tilts of ±0.25 … ±1 rad across `d`
    /// (the linear operating range; OOMAO `gainCalibration` does the same with angle steps).
    fn calibrate(&mut self) {
        let npx = self.pupil_px();
        let flat = Array2::zeros((npx, npx));
        let mut s = self.make_scratch();
        let (cx, cy) = self.centroids_noise_free(&flat, &mut s);
        self.estimator.ref_x = cx;
        self.estimator.ref_y = cy;
        let p = self.geometry.samples_per_lenslet as f64;
        let (mut num, mut den) = (0.0, 0.0);
        for a in [-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0] {
            let tilt = Array2::from_shape_fn((npx, npx), |(_, j)| a * j as f64 / p);
            let (x, _) = self.centroids_noise_free(&tilt, &mut s);
            let mut resp: Vec<f64> = self
                .geometry
                .valid
                .indexed_iter()
                .filter(|(_, v)| **v)
                .map(|((m, q), _)| x[[m, q]] - self.estimator.ref_x[[m, q]])
                .collect();
            resp.sort_by(|u, v| u.total_cmp(v));
            num += a * resp[resp.len() / 2];
            den += a * a;
        }
        self.estimator.rad_per_px = den / num;
    }

    /// Noise-free centroids (pixels) of every valid lenslet, with the relative threshold of the
    /// frame applied as in [`DiffractiveSh::measure`] (the references and the gain are those of
    /// the estimator the loop uses).
    fn centroids_noise_free(
        &self,
        phase: &Array2<f64>,
        s: &mut ShScratch,
    ) -> (Array2<f64>, Array2<f64>) {
        let nl = self.n_lenslets();
        let nd = self.settings.detector_pixels;
        let mut cx = Array2::zeros((nl, nl));
        let mut cy = cx.clone();
        self.optics.fill_field(phase, &mut s.field);
        let mut spots = Vec::new();
        for ((m, q), &v) in self.geometry.valid.indexed_iter() {
            if v {
                self.optics.spot_from_field(m, q, &mut s.field);
                spots.extend_from_slice(&s.field.spot);
            }
        }
        let threshold = self.frame_threshold(&spots);
        for ((m, q), spot) in self.stored_spots(&spots) {
            let (x, y) = centre_of_gravity(spot, nd, threshold);
            cx[[m, q]] = x;
            cy[[m, q]] = y;
        }
        (cx, cy)
    }

    /// The valid lenslets `(m, q)`, row-major, beside their spots stored one after another in
    /// `spots`.
    fn stored_spots<'a>(
        &'a self,
        spots: &'a [f64],
    ) -> impl Iterator<Item = ((usize, usize), &'a [f64])> + 'a {
        let nd = self.settings.detector_pixels;
        let valid = self.geometry.valid.indexed_iter().filter(|(_, v)| **v);
        valid.map(|(k, _)| k).zip(spots.chunks_exact(nd * nd))
    }

    /// The relative threshold's level for a frame of `spots` (0 without it).
    fn frame_threshold(&self, spots: &[f64]) -> f64 {
        let r = self.settings.threshold_relative;
        if r > 0.0 {
            r * spots.iter().copied().fold(0.0, f64::max)
        } else {
            0.0
        }
    }

    /// Noise-free spot of lenslet `(m, q)` into `s.field.spot` (photons per pixel).
    pub fn spot(&self, phase_rad: &Array2<f64>, m: usize, q: usize, s: &mut ShScratch) {
        self.optics.fill_field(phase_rad, &mut s.field);
        self.optics.spot_from_field(m, q, &mut s.field);
    }

    /// Slopes (radians of phase difference across `d`, at the WFS wavelength) of a phase given in
    /// radians at the WFS wavelength on the pupil grid. Zero at invalid lenslets. The lenslets
    /// are read out in turn from one [`WideStream`] of `rng` (the words `rng` would give).
    pub fn measure(
        &self,
        phase_rad: &Array2<f64>,
        rng: &mut SimRng,
        s: &mut ShScratch,
        sx: &mut Array2<f64>,
        sy: &mut Array2<f64>,
    ) {
        let nd = self.settings.detector_pixels;
        self.optics.fill_field(phase_rad, &mut s.field);
        let relative = self.settings.threshold_relative > 0.0;
        let mut n = 0;
        let mut stream = WideStream::at(rng);
        for ((m, q), &v) in self.geometry.valid.indexed_iter() {
            if !v {
                sx[[m, q]] = 0.0;
                sy[[m, q]] = 0.0;
                continue;
            }
            self.optics.spot_from_field(m, q, &mut s.field);
            self.detector
                .read_out_from(&mut s.field.spot, &mut s.readout, &mut stream);
            if relative {
                // Centroided below, once the frame's maximum is known.
                s.spots[n * nd * nd..(n + 1) * nd * nd].copy_from_slice(&s.field.spot);
                n += 1;
                continue;
            }
            let (x, y) = self.estimator.slopes(&s.field.spot, nd, m, q, 0.0);
            sx[[m, q]] = x;
            sy[[m, q]] = y;
        }
        stream.hand_back(rng);
        if relative {
            let threshold = self.frame_threshold(&s.spots);
            for ((m, q), spot) in self.stored_spots(&s.spots) {
                let (x, y) = self.estimator.slopes(spot, nd, m, q, threshold);
                sx[[m, q]] = x;
                sy[[m, q]] = y;
            }
        }
    }

    /// The lenslet of largest illumination nearest the array's centre `(nL/2, nL/2)`.
    fn brightest_central_lenslet(&self) -> (usize, usize) {
        let c = (self.n_lenslets() / 2) as i64;
        let ill = &self.geometry.illumination;
        let max = ill.iter().copied().fold(0.0, f64::max);
        ill.indexed_iter()
            .filter(|(_, f)| **f == max)
            .map(|(k, _)| k)
            .min_by_key(|&(m, q)| (m as i64 - c).pow(2) + (q as i64 - c).pow(2))
            .unwrap_or((c as usize, c as usize))
    }

    /// Linearised CoG noise variance (rad²) of one full lenslet: photon term `⟨(x−c)²⟩/n_ph` from
    /// the noise-free flat-wave-front spot and read term `σ_ron² Σ(x_j−c)²/n_ph²` over all pixels.
    /// The lenslet is the brightest one nearest the centre (the centre one of a clear pupil; an
    /// obstructed centre is dark).
    pub fn analytic_noise_var_rad2(&self) -> f64 {
        let mut s = self.make_scratch();
        let npx = self.pupil_px();
        let flat = Array2::zeros((npx, npx));
        let (m, q) = self.brightest_central_lenslet();
        self.spot(&flat, m, q, &mut s);
        let spot = &s.field.spot;
        let nd = self.settings.detector_pixels;
        let total: f64 = spot.iter().sum();
        let (cx, _) = centre_of_gravity(spot, nd, 0.0);
        let second: f64 = (0..nd * nd)
            .map(|k| spot[k] * ((k % nd) as f64 - cx).powi(2))
            .sum::<f64>()
            / total;
        let geometry: f64 = (0..nd * nd).map(|k| ((k % nd) as f64 - cx).powi(2)).sum();
        let var_px = second / total + self.settings.read_noise_e.powi(2) * geometry / total.powi(2);
        var_px * self.estimator.rad_per_px.powi(2)
    }
}
