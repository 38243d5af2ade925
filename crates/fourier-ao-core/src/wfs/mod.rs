//! Wave-front sensors (paper §4, Table 1). A sensor turns the OPD on the pupil grid (metres) into
//! slopes on its `nL × nL` lenslet grid — phase differences across one lenslet pitch, radians at
//! the WFS wavelength — and brings the Fourier forward model a reconstructor of its data assumes.
//!
//! The Shack–Hartmann is built from parts a later sensor reuses: the lenslet geometry
//! ([`lenslets`]), the spot optics ([`spots`]), the detector ([`detector`]) and the centroid
//! estimator ([`centroid`]); the geometric model ([`geometric`]) is the noise-free reference.

pub mod centroid;
pub mod detector;
pub mod diffractive;
pub mod geometric;
pub mod lenslets;
pub mod pyramid;
pub mod spots;

pub use centroid::centre_of_gravity;
pub use diffractive::{DiffractiveSh, ShScratch, ShSettings};
pub use geometric::{GeometricSh, geometric_slopes};
pub use lenslets::{LensletGeometry, valid_from_pupil};
pub use pyramid::{Pyramid, PyramidNormalisation, PyramidPrecision, PyramidSettings, PyramidWfs};
pub use spots::MAX_SPOT_SIDE;

use crate::random::SimRng;
use crate::reconstruct::ReconGrid;
use crate::reconstruct::model::{ForwardModel, ShackHartmannModel};
use ndarray::Array2;
use std::f64::consts::PI;
use std::sync::Arc;

/// One frame of slopes on the `nL × nL` lenslet grid (radians of phase difference across `d` at
/// the WFS wavelength, zero at invalid lenslets).
#[derive(Debug, Clone)]
pub struct Slopes {
    /// x slopes, row = y.
    pub x: Array2<f64>,
    /// y slopes, row = y.
    pub y: Array2<f64>,
}

impl Slopes {
    /// Zero slopes for `n_lenslets` per side.
    pub fn zeros(n_lenslets: usize) -> Self {
        Self {
            x: Array2::zeros((n_lenslets, n_lenslets)),
            y: Array2::zeros((n_lenslets, n_lenslets)),
        }
    }

    /// Row-major slices `(x, y)`.
    pub fn as_slices(&self) -> (&[f64], &[f64]) {
        (
            self.x.as_slice().expect("standard layout"),
            self.y.as_slice().expect("standard layout"),
        )
    }
}

/// A wave-front sensor in the loop.
pub trait WaveFrontSensor: Send {
    /// Its lenslets (valid set, illumination).
    fn geometry(&self) -> &LensletGeometry;
    /// The forward model `G̃` of its slopes (what the "rigaut" filter reconstructs with).
    fn forward_model(&self) -> Arc<dyn ForwardModel>;
    /// The forward model on `grid`: [`Self::forward_model`], except for a sensor whose model is
    /// measured at the grid's frequencies (the pyramid's `"measured"`), which measures it there.
    fn forward_model_on(&self, _grid: &ReconGrid) -> Arc<dyn ForwardModel> {
        self.forward_model()
    }
    /// Analytic slope-noise variance, rad² (0 for a noise-free sensor), for the MMSE term.
    fn slope_noise_var_rad2(&self) -> f64;
    /// Slopes of `opd_m` (metres on the pupil grid) into `slopes`.
    fn measure(&mut self, opd_m: &Array2<f64>, rng: &mut SimRng, slopes: &mut Slopes);
    /// A new factor for the reconstructor's final filter on `grid` (`N × N`, natural layout), when
    /// the sensor tracks its optical gains and has a new estimate after this frame's measurement
    /// (the pyramid's modulation camera, `pyramid.md` §4); `None` otherwise.
    fn final_filter_factor(&mut self, _grid: &ReconGrid) -> Option<Vec<f64>> {
        None
    }
    /// The last optical-gain estimate on the reconstruction grid (`N × N`, natural layout), when
    /// the sensor tracks them.
    fn optical_gains(&self) -> Option<&[f64]> {
        None
    }
}

/// The diffractive SH as a loop sensor: OPD → phase at the WFS wavelength → spots → slopes.
pub struct ShackHartmann {
    sh: DiffractiveSh,
    wavelength_m: f64,
    scratch: ShScratch,
    phase_rad: Array2<f64>,
}

impl ShackHartmann {
    /// The loop sensor of `sh` at `wavelength_m`.
    pub fn new(sh: DiffractiveSh, wavelength_m: f64) -> Self {
        let npx = sh.pupil_px();
        Self {
            scratch: sh.make_scratch(),
            sh,
            wavelength_m,
            phase_rad: Array2::zeros((npx, npx)),
        }
    }

    /// The planned sensor.
    pub fn sh(&self) -> &DiffractiveSh {
        &self.sh
    }
}

impl WaveFrontSensor for ShackHartmann {
    fn geometry(&self) -> &LensletGeometry {
        &self.sh.geometry
    }

    fn forward_model(&self) -> Arc<dyn ForwardModel> {
        Arc::new(ShackHartmannModel {
            samples_per_lenslet: self.sh.geometry.samples_per_lenslet,
        })
    }

    fn slope_noise_var_rad2(&self) -> f64 {
        if self.sh.settings.noise {
            self.sh.analytic_noise_var_rad2()
        } else {
            0.0
        }
    }

    fn measure(&mut self, opd_m: &Array2<f64>, rng: &mut SimRng, slopes: &mut Slopes) {
        let k = 2.0 * PI / self.wavelength_m;
        self.phase_rad.zip_mut_with(opd_m, |p, o| *p = o * k);
        self.sh.measure(
            &self.phase_rad,
            rng,
            &mut self.scratch,
            &mut slopes.x,
            &mut slopes.y,
        );
    }
}
