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

/// [`convolutive_w`] in `O(1)` per frequency: the focal intensity's 2-D cumulative sums, read at
/// fractional pixel positions (a half-line's pixels cut by its edge weigh their covered share,
/// which is the linear interpolation of the cumulative sum), for both axes' responses.
#[derive(Debug, Clone)]
pub struct FocalCumulative {
    /// `c[i][j] = Σ_{r < i, k < j} ω[r][k]`, `(M + 1) × (M + 1)`, and the same of `ωᵀ`.
    c: [Array2<f64>; 2],
    apex_px: f64,
    px_per_lambda_over_d: f64,
}

impl FocalCumulative {
    /// The table of `omega` (apex at `apex_px` on both axes, `px_per_lambda_over_d` pixels per λ/D).
    pub fn new(omega: &Array2<f64>, apex_px: f64, px_per_lambda_over_d: f64) -> Self {
        let cumulative = |o: ndarray::ArrayView2<f64>| {
            let m = o.nrows();
            let mut c = Array2::zeros((m + 1, m + 1));
            for i in 0..m {
                let mut row = 0.0;
                for j in 0..m {
                    row += o[[i, j]];
                    c[[i + 1, j + 1]] = c[[i, j + 1]] + row;
                }
            }
            c
        };
        Self {
            c: [cumulative(omega.view()), cumulative(omega.t())],
            apex_px,
            px_per_lambda_over_d,
        }
    }

    /// The cumulative sum of table `t` at fractional index `(y, x)` (bilinear), clamped to the
    /// array.
    fn at(&self, t: usize, y: f64, x: f64) -> f64 {
        let c = &self.c[t];
        let m = (c.nrows() - 1) as f64;
        let (y, x) = (y.clamp(0.0, m), x.clamp(0.0, m));
        let (i, j) = (
            (y.floor() as usize).min(c.nrows() - 2),
            (x.floor() as usize).min(c.ncols() - 2),
        );
        let (fy, fx) = (y - i as f64, x - j as f64);
        let row = |i: usize| c[[i, j]] * (1.0 - fx) + c[[i, j + 1]] * fx;
        row(i) * (1.0 - fy) + row(i + 1) * fy
    }

    /// `Σ ω` over the quadrant `σx·u_x > ax`, `σy·u_y > ay` (`u` pixels from the apex), the pixels
    /// cut by its edges weighted by their share.
    fn quadrant(&self, t: usize, (sx, ax): (f64, f64), (sy, ay): (f64, f64)) -> f64 {
        let m = (self.c[t].nrows() - 1) as f64;
        // Pixel k spans [k − 0.5, k + 0.5] about its centre: index position u + apex + 0.5.
        let span = |s: f64, a: f64| {
            if s > 0.0 {
                (a + self.apex_px + 0.5, m)
            } else {
                (0.0, -a + self.apex_px + 0.5)
            }
        };
        let ((x0, x1), (y0, y1)) = (span(sx, ax), span(sy, ay));
        self.at(t, y1, x1) - self.at(t, y0, x1) - self.at(t, y1, x0) + self.at(t, y0, x0)
    }

    /// `W` of table `t` at `ν` (its own axes), as [`convolutive_w`].
    fn w(&self, t: usize, nu: (f64, f64)) -> f64 {
        let (sx_nu, sy_nu) = (
            nu.0 * self.px_per_lambda_over_d,
            nu.1 * self.px_per_lambda_over_d,
        );
        let mut w = 0.0;
        for sx in [1.0, -1.0] {
            for sy in [1.0, -1.0] {
                let overlap = |dir: f64| {
                    self.quadrant(
                        t,
                        (sx, (-sx * dir * sx_nu).max(0.0)),
                        (sy, (-sy * dir * sy_nu).max(0.0)),
                    )
                };
                w += sx * (overlap(1.0) - overlap(-1.0));
            }
        }
        w
    }

    /// `(W_x, W_y)` at `ν = (ν_x, ν_y)` cycles per pupil: the responses of the x and y signals.
    pub fn w_xy(&self, nu: (f64, f64)) -> (f64, f64) {
        (self.w(0, nu), self.w(1, (nu.1, nu.0)))
    }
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
    fn the_cumulative_table_equals_the_direct_sums() {
        // A lopsided intensity (a ring off the apex plus a blob), fractional shifts on both axes.
        let (m, px, apex) = (121, 5.3, 60.0);
        let mut omega = ring(m, apex + 3.0, px, 2.0);
        omega[[40, 70]] += 0.3;
        omega[[75, 52]] += 0.2;
        let t = FocalCumulative::new(&omega, apex, px);
        for nu in [(0.3, 0.0), (1.7, 0.4), (2.5, 2.5), (0.2, 6.1), (7.0, 1.0)] {
            let (wx, wy) = t.w_xy(nu);
            let direct_x = convolutive_w(&omega, apex, px, nu);
            let direct_y = convolutive_w(&omega.t().to_owned(), apex, px, (nu.1, nu.0));
            assert!((wx - direct_x).abs() < 1e-12, "{nu:?}: {wx} vs {direct_x}");
            assert!((wy - direct_y).abs() < 1e-12, "{nu:?}: {wy} vs {direct_y}");
        }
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
