//! The pyramid's optics: modulation, focal mask, detector, the four pupil images and their
//! slopes-maps (reference `pyramid.md` §1.1–1.5).

use super::focal::{Focal, FocalPath, Modulation};
use super::{
    PyramidNormalisation, PyramidPrecision, PyramidSettings, modulation_points, realised_modulation,
};
use crate::param::{ParamError, require};
use crate::random::SimRng;
use crate::wfs::Slopes;
use crate::wfs::detector::poisson;
use crate::wfs::lenslets::LensletGeometry;
use ndarray::Array2;
use num_complex::Complex64;
use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

/// A modulated pyramid on a pupil of `nL·p` pixels.
#[derive(Clone)]
pub struct Pyramid {
    n_sub: usize,
    p: usize,
    m: usize,
    n_det: usize,
    lo: usize,
    hi: usize,
    settings: PyramidSettings,
    /// Pupil field → the four pupil images, in the settings' precision.
    focal: Focal,
    pupil: Array2<f64>,
    /// Modulation points in use.
    n_points: usize,
    geometry: LensletGeometry,
    /// Reference slopes-maps (OOPAO signs), flat wavefront at the working modulation.
    reference: (Array2<f64>, Array2<f64>),
    /// Mean `I1 + … + I4` over the valid pixels per incident subaperture flux, flat wavefront.
    eta: f64,
    /// Per-frame work space: the intensity behind the pyramid (transposed layout) and the binned
    /// detector frame.
    intensity_t: Vec<f64>,
    detector: Vec<f64>,
}

/// The four pupil images `I1…I4` of a detector frame.
type Quadrants = [Array2<f64>; 4];

impl Pyramid {
    /// The pyramid of `n_sub × n_sub` subapertures on `pupil` (`nL·p` square transmission).
    pub fn new(
        pupil: &Array2<f64>,
        n_sub: usize,
        settings: PyramidSettings,
    ) -> Result<Self, ParamError> {
        let n = pupil.nrows();
        settings.check(n, n_sub)?;
        let (p, s) = (n / n_sub, settings.separation_px);
        let e = settings.edge_px.unwrap_or(s / 2);
        let n_det = 2 * n_sub + s + 2 * e;
        let m = n_det * p;
        let c = n_det / 2;
        let (lo, hi) = (c - s / 2 - n_sub, c + s / 2);
        let mask = pyramid_mask_phase(m, p, n_sub, s, settings.psf_centering);
        let focal = match settings.precision {
            PyramidPrecision::F64 => Focal::F64(FocalPath::new(m, n, &mask)),
            PyramidPrecision::F32 => Focal::F32(FocalPath::new(m, n, &mask)),
        };
        let calibration = settings.calibration_modulation.min(n as f64 / 2.0 - 1.0);
        let mut pyr = Self {
            n_sub,
            p,
            m,
            n_det,
            lo,
            hi,
            focal,
            pupil: pupil.clone(),
            n_points: 0,
            geometry: LensletGeometry {
                n_lenslets: n_sub,
                samples_per_lenslet: p,
                illumination: Array2::zeros((n_sub, n_sub)),
                valid: Array2::from_elem((n_sub, n_sub), true),
            },
            reference: (Array2::zeros((n_sub, n_sub)), Array2::zeros((n_sub, n_sub))),
            eta: 0.0,
            intensity_t: vec![0.0; m * m],
            detector: vec![0.0; n_det * n_det],
            settings,
        };
        // Valid pixels from the flat wavefront at the calibration modulation (OOPAO's order).
        pyr.set_modulation(calibration, None);
        let flat = Array2::zeros((n, n));
        pyr.image(&flat);
        let sum = quadrant_sum(&pyr.quadrants());
        let max = sum.iter().cloned().fold(0.0, f64::max);
        pyr.geometry.illumination = sum.mapv(|v| v / max);
        pyr.geometry.valid = sum.mapv(|v| v >= pyr.settings.light_ratio * max);
        require(pyr.n_valid() > 0, "light_ratio", || {
            "leaves no valid pixel".into()
        })?;
        // The working modulation, its reference and η.
        pyr.set_modulation(
            pyr.settings.modulation_lambda_over_d,
            pyr.settings.modulation_points,
        );
        pyr.image(&flat);
        let q = pyr.quadrants();
        let sum = quadrant_sum(&q);
        pyr.eta = pyr.valid_mean(&sum) / pyr.settings.photons_per_subaperture;
        pyr.reference = pyr.slopes_maps(&q, &sum);
        Ok(pyr)
    }

    /// The valid pixels and their light, as a lenslet geometry (one "lenslet" per pupil pixel).
    pub fn geometry(&self) -> &LensletGeometry {
        &self.geometry
    }

    /// Number of valid pixels per pupil image.
    pub fn n_valid(&self) -> usize {
        self.geometry.valid.iter().filter(|&&v| v).count()
    }

    /// Mean `I1 + … + I4` over the valid pixels per incident subaperture flux, flat wavefront.
    pub fn eta(&self) -> f64 {
        self.eta
    }

    /// Modulation points in use.
    pub fn n_points(&self) -> usize {
        self.n_points
    }

    /// Pupil pixels across, `N = nL·p`.
    pub fn pupil_px(&self) -> usize {
        self.pupil.nrows()
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &PyramidSettings {
        &self.settings
    }

    /// The modulation radius the tilts realise, `R·N/(N − 1)` λ/D (OOPAO's ramp spans `N − 1`).
    pub fn realised_modulation(&self) -> f64 {
        realised_modulation(self.settings.modulation_lambda_over_d, self.pupil.nrows())
    }

    /// FFT side `M` and detector side `nD`.
    pub fn sizes(&self) -> (usize, usize) {
        (self.m, self.n_det)
    }

    /// Photon and read noise on (the settings' `noise`).
    pub fn noise(&self) -> bool {
        self.settings.noise
    }

    /// Switches the detector's noise (pokes are noise-free).
    pub fn set_noise(&mut self, on: bool) {
        self.settings.noise = on;
    }

    /// The reference slopes-maps (OOPAO signs), zero at invalid pixels.
    pub fn reference(&self) -> (&Array2<f64>, &Array2<f64>) {
        (&self.reference.0, &self.reference.1)
    }

    /// Slopes-maps of `phase_rad` (the pupil grid, radians at the WFS wavelength) in OOPAO's signs
    /// (`Sx ∝ −∂φ/∂x`), reference subtracted, zero at invalid pixels.
    pub fn measure_oopao(&mut self, phase_rad: &Array2<f64>, rng: &mut SimRng) -> Slopes {
        self.image(phase_rad);
        if self.settings.noise {
            self.read_out(rng);
        }
        let q = self.quadrants();
        let (mut sx, mut sy) = self.slopes_maps(&q, &quadrant_sum(&q));
        sx -= &self.reference.0;
        sy -= &self.reference.1;
        Slopes { x: sx, y: sy }
    }

    /// [`Pyramid::measure_oopao`] in the harness's sign convention (`Sx > 0` for `∂φ/∂x > 0`).
    pub fn measure(&mut self, phase_rad: &Array2<f64>, rng: &mut SimRng, out: &mut Slopes) {
        let s = self.measure_oopao(phase_rad, rng);
        out.x.zip_mut_with(&s.x, |o, &v| *o = -v);
        out.y.zip_mut_with(&s.y, |o, &v| *o = -v);
    }

    /// Sets the modulation. Point `i`'s pupil field factor is `√(flux/n)·e^{i TTᵢ}` times the
    /// centring phasor; the tilt `R(cos θᵢ Tx + sin θᵢ Ty)` and the centring phasor are products of
    /// a factor per column and one per row, which [`Modulation`] keeps apart. Points `i` and
    /// `n − i` share `cos θ` exactly (the second takes the first's cosine and negated sine).
    fn set_modulation(&mut self, r: f64, points: Option<usize>) {
        let n = self.pupil.nrows();
        let count = points.unwrap_or_else(|| modulation_points(r)).max(1);
        let flux_px = self.settings.photons_per_subaperture / (self.p * self.p) as f64;
        let off = self.m / 2 - n / 2;
        let ramp = |k: usize| -PI + 2.0 * PI * k as f64 / (n.max(2) - 1) as f64;
        // `e^{−iπ(M+1)(j+k)/M}` puts the focal plane's zero frequency on the corner of four pixels
        // at the array's centre (OOPAO `psfCentering`); `e^{−iπ(j+k)}` on the centre pixel (its
        // `fftshift`).
        let per_px = if self.settings.psf_centering {
            PI * (self.m as f64 + 1.0) / self.m as f64
        } else {
            PI
        };
        let centring = |j: usize| -per_px * (j + off) as f64;
        let amplitude: Vec<f64> = self
            .pupil
            .iter()
            .map(|t| (flux_px * t / count as f64).sqrt())
            .collect();
        let factor = |trig: f64| -> Vec<Complex64> {
            (0..n)
                .map(|k| Complex64::from_polar(1.0, r * trig * ramp(k) + centring(k)))
                .collect()
        };
        let tilts: Vec<(f64, f64)> = (0..count)
            .map(|i| {
                let j = if 2 * i > count { count - i } else { i };
                let theta = 2.0 * PI * j as f64 / count as f64;
                let sign = if j == i { 1.0 } else { -1.0 };
                (theta.cos(), sign * theta.sin())
            })
            .collect();
        let mut groups: Vec<(f64, Vec<f64>)> = Vec::new();
        for &(c, s) in &tilts {
            match groups.iter_mut().find(|g| g.0 == c) {
                Some(g) => g.1.push(s),
                None => groups.push((c, vec![s])),
            }
        }
        let modulation = Modulation {
            amplitude,
            groups: groups
                .iter()
                .map(|(c, sines)| (factor(*c), sines.iter().map(|&s| factor(s)).collect()))
                .collect(),
        };
        self.n_points = count;
        self.focal.set_modulation(&modulation);
    }

    /// The modulation camera: the focal-plane intensity of `phase_rad` summed over the modulation
    /// points, before the pyramid (`M × M`, unit sum), in the mask's layout (apex at
    /// [`Pyramid::apex_px`]).
    pub fn modulation_camera(&mut self, phase_rad: &Array2<f64>) -> Array2<f64> {
        let omega = self.focal.modulation_camera(phase_rad);
        let total = omega.sum();
        omega / total
    }

    /// The noise-free detector frame of `phase_rad` (photons, `nD × nD`): the four pupil images.
    pub fn detector_frame(&mut self, phase_rad: &Array2<f64>) -> Array2<f64> {
        self.image(phase_rad);
        let nd = self.n_det;
        Array2::from_shape_vec((nd, nd), self.detector.clone()).expect("nD × nD")
    }

    /// Where the pyramid's apex sits on the focal grid, in pixels from pixel 0's centre (the corner
    /// of four pixels with `psf_centering`, a pixel's centre without), and the focal sampling in
    /// pixels per λ/D (`M/N`).
    pub fn apex_px(&self) -> (f64, f64) {
        let m = self.m as f64;
        let apex = if self.settings.psf_centering {
            (m - 1.0) / 2.0
        } else {
            m / 2.0
        };
        (apex, m / self.pupil.nrows() as f64)
    }

    /// The detector frame (photons, `nD × nD`) of `phase_rad`, noise-free, into `self.detector`.
    fn image(&mut self, phase_rad: &Array2<f64>) {
        self.intensity_t.fill(0.0);
        self.focal
            .add_images_transposed(phase_rad, &mut self.intensity_t);
        // Bin p × p into the detector (the intensity is in transposed layout: row c, column r;
        // `m = nD·p`): each detector pixel sums its columns in turn, each column's p rows in turn.
        let (m, p, nd) = (self.m, self.p, self.n_det);
        self.detector.fill(0.0);
        for (c, column) in self.intensity_t.chunks_exact(m).enumerate() {
            for (rb, rows) in column.chunks_exact(p).enumerate() {
                let px = &mut self.detector[rb * nd + c / p];
                for &v in rows {
                    *px += v;
                }
            }
        }
    }

    /// Photon noise, then read noise rounded to whole electrons (OOPAO `Detector`).
    fn read_out(&mut self, rng: &mut SimRng) {
        let ron = self.settings.read_noise_e;
        for px in &mut self.detector {
            let photons = poisson(*px, rng);
            let read: f64 = rng.sample(StandardNormal);
            *px = photons + (ron * read).round();
        }
    }

    /// The four pupil images of the detector frame.
    fn quadrants(&self) -> Quadrants {
        let (nl, nd) = (self.n_sub, self.n_det);
        let grab = |r0: usize, c0: usize| {
            Array2::from_shape_fn((nl, nl), |(i, j)| self.detector[(r0 + i) * nd + c0 + j])
        };
        let (lo, hi) = (self.lo, self.hi);
        [grab(lo, lo), grab(lo, hi), grab(hi, hi), grab(hi, lo)]
    }

    fn valid_mean(&self, sum: &Array2<f64>) -> f64 {
        let (mut total, mut count) = (0.0, 0usize);
        for (&v, &ok) in sum.iter().zip(&self.geometry.valid) {
            if ok {
                total += v;
                count += 1;
            }
        }
        total / count.max(1) as f64
    }

    /// `(Sx, Sy)` of the pupil images `q` (their sum `sum`) in OOPAO's signs, normalised, zero
    /// outside the valid pixels.
    fn slopes_maps(&self, q: &Quadrants, sum: &Array2<f64>) -> (Array2<f64>, Array2<f64>) {
        let norm = match self.settings.normalisation {
            PyramidNormalisation::GlobalMean => self.valid_mean(sum),
            PyramidNormalisation::IncidenceFlux => self.settings.photons_per_subaperture,
        };
        let [i1, i2, i3, i4] = q;
        let valid = &self.geometry.valid;
        let keep = |v: f64, (i, j): (usize, usize)| if valid[[i, j]] { v / norm } else { 0.0 };
        let sx = Array2::from_shape_fn(valid.dim(), |ij| {
            keep(i1[ij] - i2[ij] + i4[ij] - i3[ij], ij)
        });
        let sy = Array2::from_shape_fn(valid.dim(), |ij| {
            keep(i1[ij] + i2[ij] - i3[ij] - i4[ij], ij)
        });
        (sx, sy)
    }
}

/// `I1 + I2 + I3 + I4`.
fn quadrant_sum([a, b, c, d]: &Quadrants) -> Array2<f64> {
    a + b + c + d
}

/// The pyramid's phase mask `e^{iθ}` on the `M × M` focal plane is `θ = −p (nL + s)/2 (|x| + |y|)`
/// with `x = (2π/M)(k − (M − 1)/2)` (apex between four pixels) or `(2π/M)(k − M/2)` (on a pixel):
/// each facet a tilt that moves its pupil image by `±(nL + s)/2` detector pixels. The mask is the
/// product of one factor per axis; this is the phase of that factor, `−p (nL + s)/2 |x_k|`.
fn pyramid_mask_phase(m: usize, p: usize, n_sub: usize, s: usize, centred: bool) -> Vec<f64> {
    let slope = p as f64 * (n_sub + s) as f64 / 2.0;
    let centre = if centred {
        (m as f64 - 1.0) / 2.0
    } else {
        m as f64 / 2.0
    };
    (0..m)
        .map(|k| -slope * (2.0 * PI / m as f64 * (k as f64 - centre)).abs())
        .collect()
}
