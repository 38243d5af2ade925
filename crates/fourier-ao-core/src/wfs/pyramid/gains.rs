//! Optical gains from the modulation camera (reference `pyramid.md` §2.1, §4; Chambouleyron et al.
//! 2020, OOPAO `GainSensingCamera`): the pyramid's linear response for a focal intensity `ω`
//! (the PSF of the working residual convolved with the modulation, unit sum) is
//! `W_x(ν) = Σ_q σ_x(q) ∫ ω(u) 1_q(u) [1_q(u + ν) − 1_q(u − ν)] du`, `1_q` the facet indicators
//! (quadrants around the apex) and `σ_x = ±1` for facets at `u_x ≷ 0`. The optical gain is the
//! ratio of `W` on the sky (residual) to `W` at calibration (flat wavefront).

use ndarray::Array2;

/// Weights of the pixels of centres `u` (pixels from the apex) for the half-line `σ·u > a`,
/// pixels cut by the edge weighted by their share.
fn half_line(len: usize, apex: f64, sigma: f64, a: f64) -> Vec<f64> {
    (0..len)
        .map(|k| {
            let u = sigma * (k as f64 - apex);
            (u + 0.5 - a).clamp(0.0, 1.0)
        })
        .collect()
}

/// `Σ ω(u)·wx(u_x)·wy(u_y)`.
fn weighted_sum(omega: &Array2<f64>, wx: &[f64], wy: &[f64]) -> f64 {
    omega
        .outer_iter()
        .zip(wy)
        .filter(|(_, y)| **y > 0.0)
        .map(|(row, y)| y * row.iter().zip(wx).map(|(o, x)| o * x).sum::<f64>())
        .sum()
}

/// `W_x(ν)` (the sign of `ν_x`'s response; `|W_x| ≤ 1`) of a focal intensity `omega` with the apex
/// at `apex_px` and `px_per_lambda_over_d` pixels per λ/D, at `ν` cycles per pupil (a shift of
/// `ν` λ/D in the focal plane).
pub fn convolutive_w(
    omega: &Array2<f64>,
    apex_px: f64,
    px_per_lambda_over_d: f64,
    nu: (f64, f64),
) -> f64 {
    let m = omega.nrows();
    let (sx_nu, sy_nu) = (nu.0 * px_per_lambda_over_d, nu.1 * px_per_lambda_over_d);
    let mut w = 0.0;
    for sx in [1.0, -1.0] {
        for sy in [1.0, -1.0] {
            // 1_q(u)·1_q(u + s·ν): σ u > max(0, −σ ν) on each axis; likewise for −ν.
            let overlap = |dir: f64| {
                let wx = half_line(m, apex_px, sx, (-sx * dir * sx_nu).max(0.0));
                let wy = half_line(m, apex_px, sy, (-sy * dir * sy_nu).max(0.0));
                weighted_sum(omega, &wx, &wy)
            };
            w += sx * (overlap(1.0) - overlap(-1.0));
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reconstruct::model::pyramid_w;
    use std::f64::consts::PI;

    /// A ring of `r` λ/D of point sources on a fine grid (the geometric modulation).
    fn ring(m: usize, apex: f64, px: f64, r: f64) -> Array2<f64> {
        let mut o = Array2::zeros((m, m));
        let n = 4000;
        for i in 0..n {
            let t = 2.0 * PI * (i as f64 + 0.5) / n as f64;
            let (x, y) = (apex + r * px * t.cos(), apex + r * px * t.sin());
            o[[y.round() as usize, x.round() as usize]] += 1.0 / n as f64;
        }
        o
    }

    #[test]
    fn a_modulation_ring_gives_the_closed_form() {
        let (m, px, r) = (801, 20.0, 3.0);
        let apex = 400.0;
        let omega = ring(m, apex, px, r);
        for nu in [
            (1.0, 0.0),
            (2.0, 0.0),
            (5.0, 0.0),
            (2.0, 2.0),
            (4.0, 4.0),
            (1.0, 6.0),
        ] {
            let w = convolutive_w(&omega, apex, px, nu);
            let want = pyramid_w(nu.0, nu.1, r);
            assert!(
                (w.abs() - want).abs() < 0.02,
                "ν {nu:?}: {w} vs closed form {want}"
            );
        }
    }
}
