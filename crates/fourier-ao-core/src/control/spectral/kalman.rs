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
/// components, by iterating the Riccati recursion on the Hermitian prior covariance until it
/// changes by less than 1e-9 of its trace (at most 500 steps: a low-SNR mode converges slowly, and its replay on the telemetry, not the gain's last digits, decides whether it is used). Returns the gains and the
/// steady-state innovation variance `Σ P + R`.
pub fn kalman_gains(alpha: &[Complex64], sigma2: &[f64], r: f64) -> (Vec<Complex64>, f64) {
    let m = alpha.len();
    let q: Vec<f64> = alpha
        .iter()
        .zip(sigma2)
        .map(|(a, s)| (1.0 - a.norm_sqr()) * s)
        .collect();
    // P starts at the stationary covariance of independent components.
    let mut p = vec![Complex64::new(0.0, 0.0); m * m];
    for l in 0..m {
        p[l * m + l] = Complex64::new(sigma2[l], 0.0);
    }
    let mut k = vec![Complex64::new(0.0, 0.0); m];
    let mut s = r;
    for _ in 0..500 {
        // innovation variance s = C P Cᴴ + R, gain k = P Cᴴ / s (C = [1 … 1])
        let pc: Vec<Complex64> = (0..m).map(|i| (0..m).map(|j| p[i * m + j]).sum()).collect();
        s = pc.iter().map(|v| v.re).sum::<f64>() + r;
        for i in 0..m {
            k[i] = pc[i] / s;
        }
        // posterior P⁺ = P − k s kᴴ, prior P' = A P⁺ Aᴴ + Q
        let mut change = 0.0;
        let mut trace = 0.0;
        for i in 0..m {
            for j in 0..m {
                let post = p[i * m + j] - k[i] * k[j].conj() * s;
                let mut next = alpha[i] * post * alpha[j].conj();
                if i == j {
                    next += q[i];
                    trace += next.re;
                }
                change += (next - p[i * m + j]).norm();
                p[i * m + j] = next;
            }
        }
        if change <= 1e-9 * trace.max(f64::MIN_POSITIVE) {
            break;
        }
    }
    (k, s)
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
                "iterated K"
            );
            assert!((s - (p + r)).abs() < 1e-8);
        }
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
