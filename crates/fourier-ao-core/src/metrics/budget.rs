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
use crate::control::LoopParams;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Error terms in rad² at the WFS wavelength.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Budget {
    pub fitting: f64,
    pub aliasing: f64,
    pub servo: f64,
    pub noise: f64,
}

impl Budget {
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

/// Fitting + aliasing + servo lag + noise through the loop of `params` (servo lag of the
/// one-frame delay, or of none when `delay_frames = 0`).
pub fn closed_loop_budget(
    atm: &AtmosphereSpec,
    pitch_m: f64,
    wfs_m: f64,
    params: &LoopParams,
    eta: f64,
    slope_noise_var_rad2: f64,
) -> Budget {
    let (frame_s, gain) = (params.frame_s(), params.gain);
    let mut b = open_loop_budget(atm, pitch_m, wfs_m);
    b.servo = if params.delay_frames == 0 {
        servo_lag_no_delay(atm, pitch_m, wfs_m, frame_s, gain)
    } else {
        servo_lag(atm, pitch_m, wfs_m, frame_s, gain)
    };
    b.noise = eta * slope_noise_var_rad2 * gain / (2.0 - gain);
    b
}
