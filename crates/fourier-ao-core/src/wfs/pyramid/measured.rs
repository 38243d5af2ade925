//! A pyramid forward model measured by pokes on the reconstruction grid (reference `pyramid.md`
//! §2.3): at small modulation (R ≲ 1) the geometric closed form is far from the diffractive
//! pyramid (unmodulated, its level is 44 % above the measured one and its cross shape only half
//! right), so the filter is taken from the sensor itself — its transfer function at every
//! frequency of the grid, by push–pull pokes around a flat wavefront ([`measure_transfer`]).
//!
//! The pyramid's mirror symmetries give the whole plane from one octant: `TF_x` is odd in `ν_x`
//! and even in `ν_y`, and `TF_y(ν_x, ν_y) = TF_x(ν_y, ν_x)`, so each measured frequency
//! `ν_x ≥ ν_y ≥ 0` yields `TF_x` there and at its transpose.

use super::{Pyramid, measure_transfer};
use crate::fft::signed_index;
use crate::reconstruct::ReconGrid;
use crate::reconstruct::model::ForwardModel;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Poke amplitude and interior of the measurement, as `ext-pyramid-tf`'s.
pub const MEASURED_POKE_RAD: f64 = 0.02;
/// Share of the pupil radius whose valid pixels are demodulated.
pub const MEASURED_INTERIOR: f64 = 0.7;

/// The measured `(G̃_x, G̃_y)` on an `N × N` grid (natural layout), half-pitch shift included.
#[derive(Debug, Clone)]
pub struct MeasuredPyramidModel {
    n: usize,
    pitch_m: f64,
    gx: Vec<Complex64>,
    gy: Vec<Complex64>,
}

impl MeasuredPyramidModel {
    /// Measures `pyr` at the frequencies of `grid` (`(N/2 + 1)(N/2 + 2)/2 − 1` frequencies of 4
    /// frames each).
    pub fn measure(pyr: &mut Pyramid, grid: &ReconGrid) -> Self {
        let (n, nl) = (grid.n(), grid.n_lenslets as f64);
        let h = n / 2;
        // TF_x at (|k_x|, |k_y|), k in grid bins.
        let mut tf = vec![Complex64::new(0.0, 0.0); (h + 1) * (h + 1)];
        for a in 1..=h {
            for b in 0..=a {
                let nu = (a as f64 * nl / n as f64, b as f64 * nl / n as f64);
                let (tx, ty) =
                    measure_transfer(pyr, None, nu, MEASURED_POKE_RAD, MEASURED_INTERIOR);
                if a == b {
                    tf[a * (h + 1) + b] = (tx + ty) * 0.5;
                } else {
                    tf[b * (h + 1) + a] = tx;
                    tf[a * (h + 1) + b] = ty;
                }
            }
        }
        // tf[y·(h+1) + x] holds TF_x at (|k_x| = x, |k_y| = y).
        let at = |kx: i64, ky: i64| {
            let v = tf[ky.unsigned_abs() as usize * (h + 1) + kx.unsigned_abs() as usize];
            v * kx.signum() as f64
        };
        let d = grid.pitch_m;
        let (mut gx, mut gy) = (Vec::with_capacity(n * n), Vec::with_capacity(n * n));
        for p in 0..n {
            let ky = signed_index(p, n);
            for q in 0..n {
                let kx = signed_index(q, n);
                let shift =
                    Complex64::from_polar(1.0, PI * d * (grid.freq_per_m(q) + grid.freq_per_m(p)));
                gx.push(at(kx, ky) * shift);
                gy.push(at(ky, kx) * shift);
            }
        }
        Self {
            n,
            pitch_m: d,
            gx,
            gy,
        }
    }
}

impl ForwardModel for MeasuredPyramidModel {
    /// The measured response at the grid bin nearest `(f_x, f_y)` (the model is defined on the
    /// grid it was measured on).
    fn response(&self, _pitch_m: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        let n = self.n as i64;
        let bin =
            |f: f64| ((f * self.n as f64 * self.pitch_m).round() as i64).rem_euclid(n) as usize;
        let k = bin(fy) * self.n + bin(fx);
        (self.gx[k], self.gy[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::aperture::circular_pupil;
    use crate::reconstruct::model::{PyramidModel, PyramidResponse, SampledModel};
    use crate::wfs::pyramid::PyramidSettings;

    #[test]
    fn the_measured_model_follows_the_closed_form_when_modulated_and_keeps_its_symmetries() {
        // 8 × 8, p 4, R 2: the closed form holds within ~10 % in the interior of the band.
        let settings = PyramidSettings {
            modulation_lambda_over_d: 2.0,
            ..PyramidSettings::default()
        };
        let mut pyr = Pyramid::new(&circular_pupil(32, 0.0), 8, settings).unwrap();
        let grid = ReconGrid::new(8, 4, 1.0).unwrap();
        let measured = SampledModel::new(&MeasuredPyramidModel::measure(&mut pyr, &grid), &grid);
        let closed = SampledModel::new(
            &PyramidModel {
                response: PyramidResponse::ClosedForm,
                n_sub: 8,
                modulation_lambda_over_d: pyr.realised_modulation(),
                eta: pyr.eta(),
            },
            &grid,
        );
        let n = grid.n();
        for p in 0..n {
            for q in 0..n {
                let (kx, ky) = (signed_index(q, n), signed_index(p, n));
                let (m, c) = (measured.gx[p * n + q], closed.gx[p * n + q]);
                if kx == 0 {
                    assert_eq!(m.norm(), 0.0);
                    continue;
                }
                // Without the half-pitch shift, odd in ν_x (below Nyquist); the transpose gives G_y.
                let unshift = |g: Complex64, q: usize| {
                    g * Complex64::from_polar(
                        1.0,
                        -PI * grid.pitch_m * (grid.freq_per_m(q) + grid.freq_per_m(p)),
                    )
                };
                let mirror = (n - q) % n;
                if kx.unsigned_abs() as usize != n / 2 {
                    let (a, b) = (unshift(measured.gx[p * n + mirror], mirror), unshift(m, q));
                    assert!((a + b).norm() < 1e-12, "{a} against {b}");
                }
                assert_eq!(measured.gy[q * n + p], m, "G_y(ν_y, ν_x) = G_x(ν_x, ν_y)");
                // Within the band and away from the kinks, close to the closed form.
                let nu = (
                    kx.abs() as f64 * 8.0 / n as f64,
                    ky.abs() as f64 * 8.0 / n as f64,
                );
                if nu.0 >= 0.5 && nu.0 <= 1.5 && nu.1 <= 1.0 {
                    assert!(
                        (m.norm() / c.norm() - 1.0).abs() < 0.15,
                        "ν {nu:?}: {m} vs {c}"
                    );
                    assert!(
                        (m.arg() - c.arg()).abs() < 0.1,
                        "ν {nu:?}: phase {m} vs {c}"
                    );
                }
            }
        }
    }
}
