//! Geometric Shack–Hartmann (OOMAO `geomGrad`): per lenslet, the mean over its pixel rows of the
//! phase difference between the last and first illuminated pixel of each lit run, rescaled from
//! the `(j_r − j_l)·d/P` span to one pitch `d`. For a fully illuminated lenslet this is the difference
//! over `d − d/P` that the Rigaut filter models (paper §2).

use super::lenslets::LensletGeometry;
use super::{Slopes, WaveFrontSensor};
use crate::random::SimRng;
use crate::reconstruct::model::{ForwardModel, ShackHartmannModel};
use ndarray::Array2;
use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;
use std::sync::Arc;

/// Slopes (radians of phase difference across `d`) of `phase_rad` sampled `p` pixels per lenslet on
/// an `nL·p` square grid, with pupil transmission `pupil` (≥ [`LIT_TRANSMISSION`] = illuminated).
/// Lenslets with no row of two illuminated pixels get 0; the caller masks invalid lenslets.
pub fn geometric_slopes(
    phase_rad: &Array2<f64>,
    pupil: &Array2<f64>,
    n_lenslets: usize,
) -> (Array2<f64>, Array2<f64>) {
    let p = phase_rad.nrows() / n_lenslets;
    let mut sx = Array2::zeros((n_lenslets, n_lenslets));
    let mut sy = Array2::zeros((n_lenslets, n_lenslets));
    for m in 0..n_lenslets {
        for q in 0..n_lenslets {
            let (r0, c0) = (m * p, q * p);
            sx[[m, q]] = lenslet_gradient(phase_rad, pupil, p, |i, j| (r0 + i, c0 + j));
            sy[[m, q]] = lenslet_gradient(phase_rad, pupil, p, |j, i| (r0 + i, c0 + j));
        }
    }
    (sx, sy)
}

/// A pixel counts as illuminated from this transmission on: binary pupils are unaffected, and a
/// pixel more than half covered by a spider is dark, so a step under a spider thinner than two
/// pixels is not bridged by its grey neighbours.
pub const LIT_TRANSMISSION: f64 = 0.5;

/// One lenslet's slope along one axis: over its `p` lines and each line's runs of illuminated
/// pixels, the phase difference between a run's last and first pixel, summed and divided by the
/// summed spans, times `p` (0 when no run has two pixels). `at(line, k)` is the (row, column) of
/// pixel `k` of line `line`. A convex lenslet has one run per line (OOMAO `geomGrad`); a step
/// hidden under a spider between two runs is not seen (OOPAO's geometric SH, the untruncated-CoG
/// limit; reference `pupils-and-dm.md` §1.6).
fn lenslet_gradient(
    phase_rad: &Array2<f64>,
    pupil: &Array2<f64>,
    p: usize,
    at: impl Fn(usize, usize) -> (usize, usize),
) -> f64 {
    let lit = |line: usize, k: usize| pupil[at(line, k)] >= LIT_TRANSMISSION;
    let (mut num, mut den) = (0.0, 0.0);
    for line in 0..p {
        let mut k = 0;
        while k < p {
            if !lit(line, k) {
                k += 1;
                continue;
            }
            let l = k;
            while k + 1 < p && lit(line, k + 1) {
                k += 1;
            }
            if k > l {
                num += phase_rad[at(line, k)] - phase_rad[at(line, l)];
                den += (k - l) as f64;
            }
            k += 1;
        }
    }
    if den > 0.0 { num / den * p as f64 } else { 0.0 }
}

/// The geometric SH as a loop sensor: noise-free slopes of the OPD at the WFS wavelength, plus
/// optional white slope noise of `noise_rad` rms on every slope (drawn for all `nL²` lenslets,
/// x then y, so the stream does not depend on the valid set).
pub struct GeometricSh {
    geometry: LensletGeometry,
    pupil: Array2<f64>,
    wavelength_m: f64,
    noise_rad: f64,
    phase_rad: Array2<f64>,
}

impl GeometricSh {
    /// A geometric SH of `geometry` on the pupil sampling given.
    pub fn new(
        pupil: &Array2<f64>,
        geometry: &LensletGeometry,
        wavelength_m: f64,
        noise_rad: f64,
    ) -> Self {
        Self {
            geometry: geometry.clone(),
            pupil: pupil.clone(),
            wavelength_m,
            noise_rad,
            phase_rad: Array2::zeros(pupil.dim()),
        }
    }
}

impl WaveFrontSensor for GeometricSh {
    fn geometry(&self) -> &LensletGeometry {
        &self.geometry
    }

    fn forward_model(&self) -> Arc<dyn ForwardModel> {
        Arc::new(ShackHartmannModel {
            samples_per_lenslet: self.geometry.samples_per_lenslet,
        })
    }

    fn slope_noise_var_rad2(&self) -> f64 {
        self.noise_rad * self.noise_rad
    }

    fn measure(&mut self, opd_m: &Array2<f64>, rng: &mut SimRng, slopes: &mut Slopes) {
        let k = 2.0 * PI / self.wavelength_m;
        self.phase_rad.zip_mut_with(opd_m, |p, o| *p = o * k);
        let (sx, sy) = geometric_slopes(&self.phase_rad, &self.pupil, self.geometry.n_lenslets);
        slopes.x.assign(&sx);
        slopes.y.assign(&sy);
        if self.noise_rad > 0.0 {
            for v in slopes.x.iter_mut().chain(slopes.y.iter_mut()) {
                *v += self.noise_rad * rng.sample::<f64, _>(StandardNormal);
            }
        }
    }
}
