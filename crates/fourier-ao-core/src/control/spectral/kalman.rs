//! The per-mode Kalman predictor of predictive Fourier control (PFC; Poyneer, Macintosh & Véran
//! 2007; fourier-control.md §3): each mode is a sum of components `x_l(t+1) = α_l x_l(t) + w_l`,
//! `Var w_l = (1 − |α_l|²) σ_l²`, seen as `z(t) = Σ_l x_l(t) + n(t)`, `Var n = R`. The steady-state
//! filter gains come from the Riccati equation (closed form for one component); the controller
//! commands the `d`-step prediction `u(t) = Σ_l α_l^d x̂_l(t|t)`, which for one component is
//! `αK/(1 − αz⁻¹)` (d = 1) and `α²K/((1 − αz⁻¹)(1 + αKz⁻¹))` (d = 2, libFTR's form).

use num_complex::Complex64;

/// Most components of one mode's model (the identified layers plus the slow part).
pub const MAX_COMPONENTS: usize = 6;

/// Steady-state prior variance `P` and filter gain `K = P/(P + R)` of one component
/// (`|α| = a`, stationary variance `σ²`, noise `R`): `P = (−b + √(b² + 4QR))/2`,
/// `b = R(1 − a²) − Q`, `Q = (1 − a²)σ²`.
pub fn riccati_scalar(a: f64, sigma2: f64, r: f64) -> (f64, f64) {
    let q = (1.0 - a * a) * sigma2;
    let b = r * (1.0 - a * a) - q;
    let p = 0.5 * (-b + (b * b + 4.0 * q * r).sqrt());
    (p, p / (p + r))
}

/// The steady-state filter gains `K_l` (x̂(t|t) = x̂(t|t−1) + K ν) of a model of `α.len()`
/// components: the prior covariance `P` solves the filter Riccati equation
/// `P = A P Aᴴ − A P Cᴴ (C P Cᴴ + R)⁻¹ C P Aᴴ + Q` (`A = diag α`, `C = [1 … 1]`, `Q = diag q`),
/// found by doubling ([`riccati_doubling`]). Returns the gains `K = P Cᴴ / s` and the
/// steady-state innovation variance `s = C P Cᴴ + R`.
pub fn kalman_gains(alpha: &[Complex64], sigma2: &[f64], r: f64) -> (Vec<Complex64>, f64) {
    let m = alpha.len().min(MAX_COMPONENTS);
    let p = riccati_doubling(&alpha[..m], &sigma2[..m], r);
    let pc: Vec<Complex64> = (0..m).map(|i| (0..m).map(|j| p[i * m + j]).sum()).collect();
    let s = pc.iter().map(|v| v.re).sum::<f64>() + r;
    (pc.iter().map(|v| v / s).collect(), s)
}

/// A square complex matrix of at most [`MAX_COMPONENTS`] rows, row-major with stride `m`.
type Small = [Complex64; MAX_COMPONENTS * MAX_COMPONENTS];

/// The zero [`Small`].
const ZERO: Small = [Complex64::new(0.0, 0.0); MAX_COMPONENTS * MAX_COMPONENTS];

/// `a · b` (`m × m`); `ha`/`hb` take the conjugate transpose of `a`/`b`.
fn mul(a: &Small, b: &Small, m: usize, ha: bool, hb: bool) -> Small {
    let mut c = ZERO;
    for i in 0..m {
        for j in 0..m {
            c[i * m + j] = (0..m)
                .map(|l| {
                    let x = if ha {
                        a[l * m + i].conj()
                    } else {
                        a[i * m + l]
                    };
                    let y = if hb {
                        b[j * m + l].conj()
                    } else {
                        b[l * m + j]
                    };
                    x * y
                })
                .sum();
        }
    }
    c
}

/// `w⁻¹` (`m × m`) by Gauss–Jordan elimination with partial pivoting; `w = I + G H` with `G`,
/// `H` positive semi-definite is never singular.
fn inverse(w: &Small, m: usize) -> Small {
    let mut a = *w;
    let mut inv = ZERO;
    for i in 0..m {
        inv[i * m + i] = Complex64::new(1.0, 0.0);
    }
    for col in 0..m {
        let pivot = (col..m)
            .max_by(|&x, &y| {
                a[x * m + col]
                    .norm_sqr()
                    .total_cmp(&a[y * m + col].norm_sqr())
            })
            .unwrap_or(col);
        for j in 0..m {
            a.swap(col * m + j, pivot * m + j);
            inv.swap(col * m + j, pivot * m + j);
        }
        let d = a[col * m + col].inv();
        for j in 0..m {
            a[col * m + j] *= d;
            inv[col * m + j] *= d;
        }
        for row in (0..m).filter(|&row| row != col) {
            let f = a[row * m + col];
            for j in 0..m {
                a[row * m + j] -= f * a[col * m + j];
                inv[row * m + j] -= f * inv[col * m + j];
            }
        }
    }
    inv
}

/// The stabilising solution `P` of the filter Riccati equation of [`kalman_gains`] by the
/// structure-preserving doubling algorithm (Chu, Fan & Lin 2005) on the equivalent
/// `X = Fᴴ X (I + G X)⁻¹ F + H` with `F = Aᴴ`, `G = Cᴴ R⁻¹ C`, `H = Q`:
/// `W = I + G H`, `F ← F W⁻¹ F`, `G ← G + F W⁻¹ G Fᴴ`, `H ← H + Fᴴ H W⁻¹ F`, `H → P`. Each step
/// doubles the horizon of the Riccati recursion, so a slow mode (`|α| → 1`, low signal to noise)
/// converges in tens of steps where the recursion takes thousands. Stops when `H` changes by
/// less than 1e-14 of its trace (at most 64 steps). Row-major `m × m`.
pub fn riccati_doubling(alpha: &[Complex64], sigma2: &[f64], r: f64) -> Vec<Complex64> {
    let m = alpha.len();
    assert!(m <= MAX_COMPONENTS, "at most {MAX_COMPONENTS} components");
    let (mut f, mut g, mut h) = (ZERO, ZERO, ZERO);
    for i in 0..m {
        f[i * m + i] = alpha[i].conj();
        h[i * m + i] = Complex64::new((1.0 - alpha[i].norm_sqr()) * sigma2[i], 0.0);
        for j in 0..m {
            g[i * m + j] = Complex64::new(1.0 / r, 0.0);
        }
    }
    for _ in 0..64 {
        let mut w = mul(&g, &h, m, false, false);
        for i in 0..m {
            w[i * m + i] += 1.0;
        }
        let w_inv = inverse(&w, m);
        let w_inv_f = mul(&w_inv, &f, m, false, false);
        let w_inv_g = mul(&w_inv, &g, m, false, false);
        let g_next = mul(&mul(&f, &w_inv_g, m, false, false), &f, m, false, true);
        let h_next = mul(&mul(&f, &h, m, true, false), &w_inv_f, m, false, false);
        f = mul(&f, &w_inv_f, m, false, false);
        let (mut change, mut trace) = (0.0, 0.0);
        for i in 0..m * m {
            g[i] += g_next[i];
            h[i] += h_next[i];
            change += h_next[i].norm_sqr();
        }
        for i in 0..m {
            trace += h[i * m + i].re;
        }
        if change.sqrt() <= 1e-14 * trace.max(f64::MIN_POSITIVE) {
            break;
        }
    }
    h[..m * m].to_vec()
}

/// One mode's predictor: the model's `α_l`, `α_l^d`, gains `K_l` and state `x̂_l(t|t−1)`.
#[derive(Debug, Clone, Copy)]
pub struct ModePredictor {
    /// Components in use.
    pub m: usize,
    /// `α_l`.
    pub alpha: [Complex64; MAX_COMPONENTS],
    /// `α_l^d`.
    pub alpha_d: [Complex64; MAX_COMPONENTS],
    /// Filter gains `K_l`.
    pub gain: [Complex64; MAX_COMPONENTS],
    /// `x̂_l(t|t−1)`.
    pub state: [Complex64; MAX_COMPONENTS],
}

impl ModePredictor {
    /// The predictor of components `alpha` with gains `gain` for delay `d`, state at rest.
    pub fn new(alpha: &[Complex64], gain: &[Complex64], delay: usize) -> Self {
        let zero = Complex64::new(0.0, 0.0);
        let mut p = Self {
            m: alpha.len().min(MAX_COMPONENTS),
            alpha: [zero; MAX_COMPONENTS],
            alpha_d: [zero; MAX_COMPONENTS],
            gain: [zero; MAX_COMPONENTS],
            state: [zero; MAX_COMPONENTS],
        };
        for l in 0..p.m {
            p.alpha[l] = alpha[l];
            p.alpha_d[l] = alpha[l].powu(delay as u32);
            p.gain[l] = gain[l];
        }
        p
    }

    /// One frame: the POL measurement `z(t)` in, the command `u(t) = x̂(t+d|t)` out.
    #[inline]
    pub fn step(&mut self, z: Complex64) -> Complex64 {
        let m = self.m;
        let predicted: Complex64 = self.state[..m].iter().sum();
        let innovation = z - predicted;
        let mut u = Complex64::new(0.0, 0.0);
        for l in 0..m {
            let post = self.state[l] + self.gain[l] * innovation;
            u += self.alpha_d[l] * post;
            self.state[l] = self.alpha[l] * post;
        }
        u
    }

    /// The `d`-step prediction error of this predictor over the series `z` (its mean square,
    /// skipping the first `skip` frames) — the loop's residual plus the noise, measured on
    /// telemetry. The state is left where the series ends.
    pub fn prediction_error(&mut self, z: &[Complex64], delay: usize, skip: usize) -> f64 {
        replay_error(z, delay, skip, |zt, _| self.step(zt))
    }
}

/// The mean square of `e(t) = z(t) − u(t − d)` over the POL series `z` (from frame `skip` on)
/// under a law that gives the command `u(t) = law(z(t), e(t))` (commands before the series: 0) —
/// what the law would have left, residual plus noise, replayed on telemetry.
pub fn replay_error(
    z: &[Complex64],
    delay: usize,
    skip: usize,
    mut law: impl FnMut(Complex64, Complex64) -> Complex64,
) -> f64 {
    let mut pending =
        std::collections::VecDeque::from(vec![Complex64::new(0.0, 0.0); delay.max(1)]);
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, &zt) in z.iter().enumerate() {
        let e = zt - pending.pop_front().expect("delay ≥ 1");
        if t >= skip {
            sum += e.norm_sqr();
            n += 1;
        }
        pending.push_back(law(zt, e));
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// fourier-control.md §3 table (σ² = 1): P and K, closed form = iteration.
    #[test]
    fn riccati_matches_the_reference_table() {
        let rows = [
            (0.99, 0.01, 0.027056, 0.73014),
            (0.99, 0.1, 0.054454, 0.35256),
            (0.99, 1.0, 0.14107, 0.12363),
            (0.999, 0.1, 0.015067, 0.13094),
            (0.9, 0.1, 0.2477, 0.71240),
        ];
        for (a, r, p_ref, k_ref) in rows {
            let (p, k) = riccati_scalar(a, 1.0, r);
            assert!(
                (p - p_ref).abs() < 1e-4 * p_ref.max(1.0),
                "P {p} vs {p_ref}"
            );
            assert!((k - k_ref).abs() < 1e-5, "K {k} vs {k_ref}");
            let alpha = Complex64::from_polar(a, -2.0 * PI * 0.03);
            let (ki, s) = kalman_gains(&[alpha], &[1.0], r);
            assert!(
                (ki[0].re - k).abs() < 1e-8 && ki[0].im.abs() < 1e-12,
                "doubled K"
            );
            assert!((s - (p + r)).abs() < 1e-8);
        }
    }

    /// The doubling solution is the fixed point of the Riccati recursion `P ← A(P − k s kᴴ)Aᴴ + Q`
    /// and the recursion's own limit, for a slow, low signal-to-noise model of four components
    /// (the recursion needs thousands of steps there).
    #[test]
    fn doubling_solves_the_riccati_recursion() {
        let alpha: Vec<Complex64> = [(0.998, 0.0), (0.998, 0.02), (0.995, -0.07), (0.98, 0.2)]
            .iter()
            .map(|&(a, w)| Complex64::from_polar(a, 2.0 * PI * w))
            .collect();
        let sigma2 = [0.5, 0.3, 0.15, 0.05];
        let r = 2.0;
        let m = alpha.len();
        let step = |p: &[Complex64]| -> Vec<Complex64> {
            let pc: Vec<Complex64> = (0..m).map(|i| (0..m).map(|j| p[i * m + j]).sum()).collect();
            let s = pc.iter().map(|v| v.re).sum::<f64>() + r;
            let mut next = vec![Complex64::new(0.0, 0.0); m * m];
            for i in 0..m {
                for j in 0..m {
                    let post = p[i * m + j] - pc[i] * pc[j].conj() / s;
                    next[i * m + j] = alpha[i] * post * alpha[j].conj();
                }
                next[i * m + i] += (1.0 - alpha[i].norm_sqr()) * sigma2[i];
            }
            next
        };
        let p = riccati_doubling(&alpha, &sigma2, r);
        let trace: f64 = (0..m).map(|i| p[i * m + i].re).sum();
        let fixed: f64 = step(&p).iter().zip(&p).map(|(a, b)| (a - b).norm()).sum();
        assert!(
            fixed < 1e-12 * trace,
            "fixed-point residual {fixed:e} of trace {trace}"
        );
        let mut q = vec![Complex64::new(0.0, 0.0); m * m];
        for i in 0..m {
            q[i * m + i] = Complex64::new(sigma2[i], 0.0);
        }
        for _ in 0..20_000 {
            q = step(&q);
        }
        let apart: f64 = q.iter().zip(&p).map(|(a, b)| (a - b).norm()).sum();
        assert!(apart < 1e-9 * trace, "recursion's limit {apart:e} apart");
    }

    /// §5 test vector 5: the predictor's impulse response for d = 2 is libFTR's single-layer
    /// Kalman filter `α²K/((1 − αz⁻¹)(1 + αKz⁻¹))` fed the closed-loop error; and the two-layer
    /// closed-loop controller of §3 has the high-pass pole h = 0.6041 + 0.1635i.
    #[test]
    fn predictor_is_the_closed_loop_controller_of_the_reference() {
        let alpha = Complex64::from_polar(0.995, -2.0 * PI * 0.05);
        let (_, k) = riccati_scalar(0.995, 1.0, 0.01);
        let k = Complex64::new(k, 0.0);
        // closed loop: the controller sees e(t) = z(t) − u(t − 2); drive e with an impulse
        let mut pred = ModePredictor::new(&[alpha], &[k], 2);
        let mut u_hist = [Complex64::new(0.0, 0.0); 2];
        // libFTR recursion: p ← g x + α p; y ← p − hp y_prev, g = αk1, hp = k1 = αK
        let (k1, mut past, mut prev) = (
            alpha * k,
            Complex64::new(0.0, 0.0),
            Complex64::new(0.0, 0.0),
        );
        for t in 0..40 {
            let e = if t == 0 {
                Complex64::new(1.0, 0.0)
            } else {
                Complex64::new(0.0, 0.0)
            };
            let u = pred.step(e + u_hist[0]);
            u_hist = [u_hist[1], u];
            past = alpha * k1 * e + alpha * past;
            let y = past - k1 * prev;
            prev = y;
            assert!((u - y).norm() < 1e-12, "t {t}: {u} vs {y}");
        }
        // two layers: the closed-loop controller's extra pole is the root of its denominator;
        // its impulse response decays with it once the layer poles are divided out
        let a = [
            Complex64::from_polar(0.999, -2.0 * PI * 0.03),
            Complex64::from_polar(0.995, 2.0 * PI * 0.08),
        ];
        let (g, _) = kalman_gains(&a, &[0.6, 0.4], 0.01);
        let mut pred = ModePredictor::new(&a, &g, 2);
        let mut hist = [Complex64::new(0.0, 0.0); 2];
        let mut y = Vec::new();
        for t in 0..60 {
            let e = if t == 0 {
                Complex64::new(1.0, 0.0)
            } else {
                Complex64::new(0.0, 0.0)
            };
            let u = pred.step(e + hist[0]);
            hist = [hist[1], u];
            y.push(u);
        }
        // (1 − a0 z⁻¹)(1 − a1 z⁻¹) y = numerator (order 1) / (1 + h z⁻¹): past the numerator's
        // taps the filtered response obeys w(t) = −h w(t − 1)
        let w: Vec<Complex64> = (2..60)
            .map(|t| y[t] - (a[0] + a[1]) * y[t - 1] + a[0] * a[1] * y[t - 2])
            .collect();
        let h = -w[10] / w[9];
        assert!((h - Complex64::new(0.6041, 0.1635)).norm() < 2e-4, "h {h}");
    }
}
