//! Optimized-gain Fourier control (OFC; Poyneer & Véran 2005, fourier-control.md §2): the loop
//! model of one mode, its error transfer function, the integrator's stability limit, and the gain
//! that minimises the closed-loop cost computed from the mode's pseudo-open-loop PSD.
//!
//! Discrete model, frame period 1: leaky integrator `C(z) = g/(1 − c z⁻¹)`, pure delay `z^{−d}`,
//! `ETF = 1/(1 + z^{−d}C)`. For white noise, `∫|ETF(g)|² S_pol df = J(g) + σ_n²` with `J` the
//! split servo + noise cost (§2), so the minimiser of the telemetry cost is OFC's gain.

use num_complex::Complex64;
use std::f64::consts::PI;

/// `|ETF(f)|²` of the leaky integrator (`g`, leak `c`, delay `d` frames) at `f` cycles per frame,
/// written `(1 − c z⁻¹)/(1 − c z⁻¹ + g z^{−d})` so that `f = 0` with `c = 1` is exact (0).
pub fn etf_sq(f_cycles: f64, gain: f64, leak: f64, delay: usize) -> f64 {
    let zi = Complex64::from_polar(1.0, -2.0 * PI * f_cycles);
    let zd = Complex64::from_polar(1.0, -2.0 * PI * f_cycles * delay as f64);
    etf_sq_at(zi, zd, gain, leak)
}

/// [`etf_sq`] from `z⁻¹` and `z^{−d}` (precomputed per frequency bin).
#[inline]
pub fn etf_sq_at(zi: Complex64, zd: Complex64, gain: f64, leak: f64) -> f64 {
    let num = Complex64::new(1.0, 0.0) - zi * leak;
    let den = num + zd * gain;
    num.norm_sqr() / den.norm_sqr()
}

/// Whether the real polynomial `c[0] zⁿ + c[1] zⁿ⁻¹ + … + c[n]` has every root strictly inside the
/// unit circle (Schur–Cohn / Jury recursion on the reflection coefficients).
pub fn schur_stable(c: &[f64]) -> bool {
    let mut a: Vec<f64> = c.to_vec();
    while a.len() > 1 {
        let n = a.len() - 1;
        let k = a[n] / a[0];
        if k.is_nan() || k.abs() >= 1.0 {
            return false;
        }
        let b: Vec<f64> = (0..n)
            .map(|i| (a[i] - k * a[n - i]) / (1.0 - k * k))
            .collect();
        a = b;
    }
    true
}

/// Whether the loop of gain `g`, leak `c` and delay `d` is stable: the characteristic polynomial
/// `z^d − c z^{d−1} + g` (from `1 + z^{−d} g/(1 − c z⁻¹) = 0`) has its roots inside the unit circle.
pub fn integrator_stable(gain: f64, leak: f64, delay: usize) -> bool {
    let d = delay.max(1);
    let mut c = vec![0.0; d + 1];
    c[0] = 1.0;
    c[1] = -leak;
    c[d] += gain;
    schur_stable(&c)
}

/// The largest stable integrator gain for delay `d` and leak `c` (bisection on
/// [`integrator_stable`]); for `c = 1`, `2 sin(π/(2(2d − 1)))`: 2, 1, 0.618 for 1, 2, 3 frames.
pub fn integrator_gain_limit(leak: f64, delay: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 4.0);
    for _ in 0..60 {
        let g = 0.5 * (lo + hi);
        if integrator_stable(g, leak, delay) {
            lo = g;
        } else {
            hi = g;
        }
    }
    lo
}

/// `z⁻¹` and `z^{−d}` at each bin `j` of an `L`-bin two-sided periodogram (`f = j/L`, FFT order).
pub fn bin_phasors(bins: usize, delay: usize) -> Vec<(Complex64, Complex64)> {
    (0..bins)
        .map(|j| {
            let f = j as f64 / bins as f64;
            (
                Complex64::from_polar(1.0, -2.0 * PI * f),
                Complex64::from_polar(1.0, -2.0 * PI * f * delay as f64),
            )
        })
        .collect()
}

/// The telemetry cost `Σ_j |ETF(f_j; g)|² S_pol(f_j)` (the PSD's bins summing to its variance).
pub fn pol_cost(psd: &[f64], phasors: &[(Complex64, Complex64)], gain: f64, leak: f64) -> f64 {
    psd.iter()
        .zip(phasors)
        .map(|(&s, &(zi, zd))| s * etf_sq_at(zi, zd, gain, leak))
        .sum()
}

/// The gain in `(0, max_gain]` that minimises [`pol_cost`]: a coarse grid of 32 gains, then a
/// golden-section search between the grid neighbours of its minimum (mxlib's grid + Brent).
/// Returns `(gain, cost)`; gain 0 (cost = the PSD's variance) where no gain beats open loop.
pub fn optimal_gain(
    psd: &[f64],
    phasors: &[(Complex64, Complex64)],
    leak: f64,
    max_gain: f64,
) -> (f64, f64) {
    const GRID: usize = 32;
    let cost = |g: f64| pol_cost(psd, phasors, g, leak);
    let step = max_gain / GRID as f64;
    let (mut best_i, mut best) = (1, f64::INFINITY);
    for i in 1..=GRID {
        let c = cost(i as f64 * step);
        if c < best {
            (best_i, best) = (i, c);
        }
    }
    let (mut a, mut b) = (
        (best_i as f64 - 1.0) * step,
        ((best_i + 1) as f64 * step).min(max_gain),
    );
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
    let (mut c1, mut c2) = (cost(x1), cost(x2));
    for _ in 0..40 {
        if c1 < c2 {
            b = x2;
            (x2, c2) = (x1, c1);
            x1 = b - r * (b - a);
            c1 = cost(x1);
        } else {
            a = x1;
            (x1, c1) = (x2, c2);
            x2 = a + r * (b - a);
            c2 = cost(x2);
        }
    }
    let (g, c) = if c1 < c2 { (x1, c1) } else { (x2, c2) };
    let (g, c) = if c < best {
        (g, c)
    } else {
        (best_i as f64 * step, best)
    };
    let open: f64 = psd.iter().sum();
    if c < open { (g, c) } else { (0.0, open) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// fourier-control.md §1 table: |ETF| of the pure integrator, g 0.5.
    #[test]
    fn etf_matches_the_reference_table() {
        let d1 = [0.01257, 0.12515, 0.57223, 0.93068, 1.26491, 1.33333];
        let d2 = [0.01257, 0.12614, 0.68959, 1.70130, 1.26491, 0.80000];
        for (i, f) in [0.001, 0.01, 0.05, 0.1, 0.25, 0.5].into_iter().enumerate() {
            assert!(
                (etf_sq(f, 0.5, 1.0, 1).sqrt() - d1[i]).abs() < 1e-5,
                "d1 {f}"
            );
            assert!(
                (etf_sq(f, 0.5, 1.0, 2).sqrt() - d2[i]).abs() < 1e-5,
                "d2 {f}"
            );
        }
    }

    /// §5 test vector 2: 2, 1, 0.618 for 1, 2, 3 frames; a 0.99 leak leaves d = 2 at 1.0.
    #[test]
    fn stability_limits() {
        for d in 1..=4 {
            let formula = 2.0 * (PI / (2.0 * (2.0 * d as f64 - 1.0))).sin();
            assert!(
                (integrator_gain_limit(1.0, d) - formula).abs() < 1e-9,
                "d {d}"
            );
        }
        assert!((integrator_gain_limit(1.0, 3) - 0.618).abs() < 1e-3);
        assert!((integrator_gain_limit(0.99, 2) - 1.0).abs() < 1e-3);
        assert!(!integrator_stable(1.01, 1.0, 2) && integrator_stable(0.99, 1.0, 2));
    }

    /// §2 table: the optimal gain of one AR(1) mode plus white noise, d = 2, within ±0.005, and
    /// the POL identity `∫|ETF|²(S_x + S_n) = J + σ_n²` for every gain and delay.
    #[test]
    fn optimal_gains_of_the_reference_table() {
        let nf = 16384;
        let f: Vec<f64> = (0..nf)
            .map(|i| (i as f64 + 0.5) / nf as f64 - 0.5)
            .collect();
        let cases = [
            (0.99, 0.0, 0.001, 0.454, 0.04805),
            (0.99, 0.0, 0.01, 0.412, 0.05208),
            (0.99, 0.0, 0.1, 0.264, 0.07636),
            (0.999, 0.02, 0.001, 0.818, 0.03635),
            (0.999, 0.02, 0.01, 0.709, 0.05427),
            (0.999, 0.05, 0.01, 0.856, 0.21910),
        ];
        let ph: Vec<_> = f
            .iter()
            .map(|&f| {
                (
                    Complex64::from_polar(1.0, -2.0 * PI * f),
                    Complex64::from_polar(1.0, -4.0 * PI * f),
                )
            })
            .collect();
        let df = 1.0 / nf as f64;
        for (a, th, r, g_ref, j_ref) in cases {
            let q = 1.0 - a * a;
            let sx: Vec<f64> = f
                .iter()
                .map(|&f| q / (1.0 - 2.0 * a * (2.0 * PI * (f + th)).cos() + a * a) * df)
                .collect();
            let pol: Vec<f64> = sx.iter().map(|s| s + r * df).collect();
            let (g, c) = optimal_gain(&pol, &ph, 1.0, 0.999);
            assert!(
                (g - g_ref).abs() < 0.005,
                "a {a} θ {th} R {r}: g {g} vs {g_ref}"
            );
            assert!((c - r - j_ref).abs() < 2e-4, "J {} vs {j_ref}", c - r);
            for d in 1..=3 {
                let phd: Vec<_> = f
                    .iter()
                    .map(|&f| {
                        (
                            Complex64::from_polar(1.0, -2.0 * PI * f),
                            Complex64::from_polar(1.0, -2.0 * PI * f * d as f64),
                        )
                    })
                    .collect();
                for g in [0.1, 0.3, 0.5] {
                    let servo = pol_cost(&sx, &phd, g, 1.0);
                    let ntf: f64 = phd
                        .iter()
                        .map(|&(zi, zd)| {
                            let num = Complex64::new(1.0, 0.0) - zi;
                            let e = num / (num + zd * g);
                            (Complex64::new(1.0, 0.0) - e).norm_sqr() * r * df
                        })
                        .sum();
                    let telemetry = pol_cost(&pol, &phd, g, 1.0);
                    assert!((telemetry - (servo + ntf + r)).abs() < 1e-9, "d {d} g {g}");
                }
            }
        }
    }
}
