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
    let (mut num, mut den) = (0.0, 0.0);
    lit_runs(pupil, p, &at, |line, l, k| {
        num += phase_rad[at(line, k)] - phase_rad[at(line, l)];
        den += (k - l) as f64;
    });
    if den > 0.0 { num / den * p as f64 } else { 0.0 }
}

/// Visits, line by line and left to right, each run of two or more illuminated pixels of one
/// lenslet along one axis as `(line, first, last)` (`at` as in [`lenslet_gradient`]).
fn lit_runs(
    pupil: &Array2<f64>,
    p: usize,
    at: impl Fn(usize, usize) -> (usize, usize),
    mut visit: impl FnMut(usize, usize, usize),
) {
    let lit = |line: usize, k: usize| pupil[at(line, k)] >= LIT_TRANSMISSION;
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
                visit(line, l, k);
            }
            k += 1;
        }
    }
}

/// The lit runs of [`geometric_slopes`], found once for a pupil: for every lenslet (row-major)
/// and axis (x, then y), the flat pupil indices `(last, first)` of each run of two or more lit
/// pixels in [`lenslet_gradient`]'s order, and the runs' summed span.
#[derive(Debug, Clone)]
struct RunPlan {
    pairs: Vec<(usize, usize)>,
    /// Per lenslet and axis: its `pairs[start..end]` and summed span.
    slopes: Vec<(usize, usize, f64)>,
    p: usize,
}

impl RunPlan {
    fn new(pupil: &Array2<f64>, n_lenslets: usize) -> Self {
        let p = pupil.nrows() / n_lenslets;
        let side = pupil.ncols();
        let mut plan = Self {
            pairs: Vec::new(),
            slopes: Vec::new(),
            p,
        };
        for m in 0..n_lenslets {
            for q in 0..n_lenslets {
                let (r0, c0) = (m * p, q * p);
                plan.add(pupil, side, |i, j| (r0 + i, c0 + j));
                plan.add(pupil, side, |j, i| (r0 + i, c0 + j));
            }
        }
        plan
    }

    /// One lenslet's runs along one axis, in [`lenslet_gradient`]'s order.
    fn add(
        &mut self,
        pupil: &Array2<f64>,
        side: usize,
        at: impl Fn(usize, usize) -> (usize, usize),
    ) {
        let flat = |line: usize, k: usize| {
            let (r, c) = at(line, k);
            r * side + c
        };
        let (start, mut den) = (self.pairs.len(), 0.0);
        let pairs = &mut self.pairs;
        lit_runs(pupil, self.p, &at, |line, l, k| {
            pairs.push((flat(line, k), flat(line, l)));
            den += (k - l) as f64;
        });
        self.slopes.push((start, self.pairs.len(), den));
    }

    /// [`geometric_slopes`] of the phase `k·opd` into `sx`, `sy`: the same differences summed in
    /// the same order, from the runs found once.
    fn slopes(&self, opd: &[f64], k: f64, sx: &mut [f64], sy: &mut [f64]) {
        let p = self.p as f64;
        for (l, pair) in self.slopes.chunks_exact(2).enumerate() {
            let [x, y] = [pair[0], pair[1]].map(|(a, b, den)| {
                let mut num = 0.0;
                for &(last, first) in &self.pairs[a..b] {
                    num += opd[last] * k - opd[first] * k;
                }
                if den > 0.0 { num / den * p } else { 0.0 }
            });
            sx[l] = x;
            sy[l] = y;
        }
    }
}

/// The geometric SH as a loop sensor: noise-free slopes of the OPD at the WFS wavelength, plus
/// optional white slope noise of `noise_rad` rms on every slope (drawn for all `nL²` lenslets,
/// x then y, so the stream does not depend on the valid set).
pub struct GeometricSh {
    geometry: LensletGeometry,
    wavelength_m: f64,
    noise_rad: f64,
    runs: RunPlan,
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
            wavelength_m,
            noise_rad,
            runs: RunPlan::new(pupil, geometry.n_lenslets),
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
        let opd = opd_m.as_standard_layout();
        let (sx, sy) = (&mut slopes.x, &mut slopes.y);
        self.runs.slopes(
            opd.as_slice().expect("standard layout"),
            k,
            sx.as_slice_mut().expect("standard layout"),
            sy.as_slice_mut().expect("standard layout"),
        );
        if self.noise_rad > 0.0 {
            for v in slopes.x.iter_mut().chain(slopes.y.iter_mut()) {
                *v += self.noise_rad * rng.sample::<f64, _>(StandardNormal);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The runs found once give [`geometric_slopes`] bit for bit, on a pupil with an obstruction,
    /// a spider, grey pixels and a lenslet of single lit pixels.
    #[test]
    fn the_planned_slopes_are_the_geometric_slopes() {
        let (nl, p) = (8, 6);
        let n = nl * p;
        let c = n as f64 / 2.0 - 0.5;
        let pupil = Array2::from_shape_fn((n, n), |(i, j)| {
            let r = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2)).sqrt();
            let spider = (j as f64 - c).abs() < 1.0;
            let checker = i < p && j < p && (i + j) % 2 == 1;
            if r > c + 0.5 || r < 6.0 || spider || checker {
                0.0
            } else if r > c - 1.0 {
                0.6
            } else {
                1.0
            }
        });
        let wavelength_m = 0.55e-6;
        let opd = Array2::from_shape_fn((n, n), |(i, j)| {
            ((i * 31 + j * 17) as f64 * 0.173).sin() * 3e-7
        });
        let k = 2.0 * PI / wavelength_m;
        let (rx, ry) = geometric_slopes(&opd.mapv(|o| o * k), &pupil, nl);
        let plan = RunPlan::new(&pupil, nl);
        let (mut sx, mut sy) = (vec![0.0; nl * nl], vec![0.0; nl * nl]);
        plan.slopes(opd.as_slice().unwrap(), k, &mut sx, &mut sy);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&sx), bits(rx.as_slice().unwrap()));
        assert_eq!(bits(&sy), bits(ry.as_slice().unwrap()));
        assert!(sx.iter().any(|&v| v != 0.0) && sx[0] == 0.0);
    }
}
