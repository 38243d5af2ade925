//! Analytic error budget for the reference lines of the Strehl figures (paper §4: "theoretical
//! Strehl … estimated using the Maréchal approximation and including fitting and aliasing
//! errors"; closed loop adds servo lag and noise through the integrator).
//!
//! - fitting `0.23 (d/r0)^{5/3}` and SH aliasing `0.073 (d/r0)^{5/3}` rad² at the r0 wavelength
//!   (Rigaut, Véran & Lai 1998; OOMAO's own theory lines);
//! - servo lag: `Σ_l ∫_band W_l(f) |E(e^{2πi f·v_l T})|² d²f` with the rejection of the no-DM
//!   integrator with one-frame delay, `E(z) = (1 − z⁻¹)/(1 − (1 − g)z⁻¹)`;
//! - noise: `η σ²_s g/(2 − g)` (closed loop), `η σ²_s` (open loop).

use crate::atmosphere::psd::von_karman_psd;
use crate::atmosphere::{AtmosphereSpec, TurbulenceBand};
use crate::reconstruct::model::ForwardModel;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Error terms in rad² at the WFS wavelength.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Budget {
    /// Fitting error (frequencies beyond the corrector's band).
    pub fitting: f64,
    /// Aliasing of uncorrectable frequencies into the measurement.
    pub aliasing: f64,
    /// Servo (temporal) error of the integrator's delay.
    pub servo: f64,
    /// Propagated measurement noise.
    pub noise: f64,
}

impl Budget {
    /// Sum of the four terms, rad².
    pub fn total(&self) -> f64 {
        self.fitting + self.aliasing + self.servo + self.noise
    }
    /// Maréchal Strehl at `science_m` for phase in radians at `wfs_m`.
    pub fn strehl(&self, wfs_m: f64, science_m: f64) -> f64 {
        (-self.total() * (wfs_m / science_m).powi(2)).exp()
    }
}

/// Fitting + aliasing (open loop without noise); both vanish on the controllable band alone.
pub fn open_loop_budget(atm: &AtmosphereSpec, pitch_m: f64, wfs_m: f64) -> Budget {
    let x = (pitch_m / atm.r0_at(wfs_m)).powf(5.0 / 3.0);
    let outside = if atm.band == TurbulenceBand::Controllable {
        0.0
    } else {
        1.0
    };
    Budget {
        fitting: 0.23 * x * outside,
        aliasing: 0.073 * x * outside,
        servo: 0.0,
        noise: 0.0,
    }
}

/// Aliasing variance (rad² at `wfs_m`) of a least-squares Fourier reconstructor `R = G̃*/|G̃|²`
/// on the slope model `model` (Rigaut, Véran & Lai 1998):
/// `Σ_f Σ_{(m,n)≠0} |R(f)·G̃(f + (m,n)/d)|² W(f + (m,n)/d) Δf²`, over the frequencies `f = k/D`
/// of the band `|fx|, |fy| < 1/(2d)` that a pupil of `D = nL·d` resolves (piston `k = 0`
/// excluded), the folds kept up to the pupil grid's Nyquist `P/(2d)` (the simulated turbulence has
/// nothing above it). For a full-lenslet average gradient this is the `0.073 (d/r0)^{5/3}` line;
/// the `d − d/P` difference of the geometric SH (the "rigaut" model) folds slopes that do not
/// vanish as `f → 0`, where `R ~ 1/f`, so its aliasing is larger and grows as `log(D/d)` — the
/// reason for the sum at the pupil's resolution instead of an integral.
pub fn ls_aliasing_variance(
    model: &dyn ForwardModel,
    atm: &AtmosphereSpec,
    pitch_m: f64,
    n_lenslets: usize,
    wfs_m: f64,
    pupil_samples_per_lenslet: usize,
) -> f64 {
    let (r0, l0, d) = (atm.r0_at(wfs_m), atm.outer_scale_m, pitch_m);
    let df = 1.0 / (n_lenslets as f64 * d);
    let nyquist = pupil_samples_per_lenslet as f64 * 0.5 / d;
    let folds = pupil_samples_per_lenslet as i64 / 2 + 1;
    let half = n_lenslets as i64 / 2;
    let mut total = 0.0;
    for i in -half..n_lenslets as i64 - half {
        for j in -half..n_lenslets as i64 - half {
            if i == 0 && j == 0 {
                continue;
            }
            let (fx, fy) = (j as f64 * df, i as f64 * df);
            let (gx, gy) = model.response(d, fx, fy);
            let den = gx.norm_sqr() + gy.norm_sqr();
            if den == 0.0 {
                continue;
            }
            let (rx, ry) = (gx.conj() / den, gy.conj() / den);
            for m in -folds..=folds {
                for k in -folds..=folds {
                    let (ax, ay) = (fx + m as f64 / d, fy + k as f64 / d);
                    if (m == 0 && k == 0) || ax.abs() >= nyquist || ay.abs() >= nyquist {
                        continue;
                    }
                    let (hx, hy) = model.response(d, ax, ay);
                    total += (rx * hx + ry * hy).norm_sqr()
                        * von_karman_psd((ax * ax + ay * ay).sqrt(), r0, l0);
                }
            }
        }
    }
    total * df * df
}

/// Servo-lag variance of the loop without delay (the camera sees the correction of the current
/// frame's measurement): its rejection is `(1 − g)` times that of the one-frame delay
/// (`e_k = (1 − g)(φ_k − c_{k−1})`), so its variance is `(1 − g)²` times [`servo_lag`].
pub fn servo_lag_no_delay(
    atm: &AtmosphereSpec,
    pitch_m: f64,
    wfs_m: f64,
    frame_s: f64,
    gain: f64,
) -> f64 {
    (1.0 - gain).powi(2) * servo_lag(atm, pitch_m, wfs_m, frame_s, gain)
}

/// Servo-lag variance (rad² at `wfs_m`) of the integrator with one-frame delay.
pub fn servo_lag(atm: &AtmosphereSpec, pitch_m: f64, wfs_m: f64, frame_s: f64, gain: f64) -> f64 {
    let r0 = atm.r0_at(wfs_m);
    let fc = 1.0 / (2.0 * pitch_m);
    let n = 256;
    let df = 2.0 * fc / n as f64;
    let mut total = 0.0;
    for layer in &atm.layers {
        let th = layer.wind_direction_deg.to_radians();
        let v = layer.wind_speed_m_per_s * atm.wind_scale;
        let (vx, vy) = (v * th.cos(), v * th.sin());
        let r0_l = r0 * layer.fraction.powf(-3.0 / 5.0);
        for i in 0..n {
            let fy = -fc + (i as f64 + 0.5) * df;
            for j in 0..n {
                let fx = -fc + (j as f64 + 0.5) * df;
                let nu = fx * vx + fy * vy;
                let zinv = Complex64::from_polar(1.0, -2.0 * PI * nu * frame_s);
                let e = (Complex64::new(1.0, 0.0) - zinv)
                    / (Complex64::new(1.0, 0.0) - (1.0 - gain) * zinv);
                total += von_karman_psd((fx * fx + fy * fy).sqrt(), r0_l, atm.outer_scale_m)
                    * e.norm_sqr()
                    * df
                    * df;
            }
        }
    }
    total
}

/// The integrator the closed-loop budget models, as the caller's loop has it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integrator {
    /// Frame period, s.
    pub frame_s: f64,
    /// Integrator gain `g`.
    pub gain: f64,
    /// Whole frames between measurement and correction (the budget's servo term has the
    /// one-frame delay for any value above 0).
    pub delay_frames: usize,
}

/// Fitting + aliasing + servo lag + noise through the integrator `loop_` (servo lag of the
/// one-frame delay, or of none when `delay_frames = 0`).
pub fn closed_loop_budget(
    atm: &AtmosphereSpec,
    pitch_m: f64,
    wfs_m: f64,
    loop_: Integrator,
    eta: f64,
    slope_noise_var_rad2: f64,
) -> Budget {
    let (frame_s, gain) = (loop_.frame_s, loop_.gain);
    let mut b = open_loop_budget(atm, pitch_m, wfs_m);
    b.servo = if loop_.delay_frames == 0 {
        servo_lag_no_delay(atm, pitch_m, wfs_m, frame_s, gain)
    } else {
        servo_lag(atm, pitch_m, wfs_m, frame_s, gain)
    };
    b.noise = eta * slope_noise_var_rad2 * gain / (2.0 - gain);
    b
}
