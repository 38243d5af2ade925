//! Deformable mirror (reference `pupils-and-dm.md` §3; issue 12, first part): Fried geometry
//! (`(nL+1)²` actuators on the lenslet corners, the FTR phase points), Gaussian influence
//! functions `IF(r) = c^{(r/d)²}` with the coupling `c` at one pitch (OOPAO, OOMAO, COMPASS and
//! HCIPy all use this form), the valid actuators by OOMAO's corner rule or OOPAO's radius rule,
//! the DM transfer `Hd(f)` on the actuator lattice, and the surface built in two separable passes.
//! Sign convention, stated once: transmissive, `OPD_dm = Σ aᵢ IFᵢ` in metres (OOPAO's).

use super::{Corrector, Estimate};
use crate::fft::{Fft2, Fft2Scratch, signed_index};
use crate::param::{ParamError, require};
use ndarray::{Array2, ArrayView2};
use num_complex::Complex64;
use rustfft::FftPlanner;

/// Which actuators are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValidActuators {
    /// A corner of at least one valid lenslet (OOMAO `shackHartmann.validActuator`).
    Corners,
    /// Inside `D/2 + 0.7533 d` and outside `ε D/2 − 0.5 d` from the centre (OOPAO's default;
    /// `obstruction` = ε, spiders ignored).
    Radius {
        /// Central obstruction ε, a fraction of the diameter.
        obstruction: f64,
    },
}

/// Influence function at `r_over_pitch` pitches from its actuator: `c^{(r/d)²}`.
pub fn influence(r_over_pitch: f64, coupling: f64) -> f64 {
    coupling.powf(r_over_pitch * r_over_pitch)
}

/// Gaussian width of the influence function in pitches, `σ/d = 1/√(2 ln(1/c))`.
pub fn sigma_over_pitch(coupling: f64) -> f64 {
    1.0 / (2.0 * (1.0 / coupling).ln()).sqrt()
}

/// One axis of the DM transfer on the actuator lattice, `h(f) = 1 + 2 Σ_{n≥1} c^{n²} cos(2π n f d)`
/// (`f_times_pitch` = f·d; the sum stops when `c^{n²}` < 1e-17).
pub fn transfer_1d(f_times_pitch: f64, coupling: f64) -> f64 {
    let mut h = 1.0;
    for n in 1.. {
        let w = influence(n as f64, coupling);
        if w < 1e-17 {
            break;
        }
        h += 2.0 * w * (2.0 * std::f64::consts::PI * n as f64 * f_times_pitch).cos();
    }
    h
}

/// The DM transfer `Hd(f) = Σ_n IF(n d) e^{−2πi d f·n} = h(fx) h(fy)` (separable Gaussian):
/// `Hd(0)` is the flat-command gain, `Hd(1/2d, 1/2d)` the waffle gain.
pub fn transfer(fx_times_pitch: f64, fy_times_pitch: f64, coupling: f64) -> f64 {
    transfer_1d(fx_times_pitch, coupling) * transfer_1d(fy_times_pitch, coupling)
}

/// Checks a coupling: in (0, 1).
pub fn check_coupling(coupling: f64) -> Result<(), ParamError> {
    require(coupling > 0.0 && coupling < 1.0, "coupling", || {
        format!("must be in (0, 1), got {coupling}")
    })
}

/// A Fried-geometry DM over an `nL × nL` lenslet array of pitch `d` spanning the pupil grid.
#[derive(Debug, Clone)]
pub struct Dm {
    /// Actuators per side, `nL + 1`.
    pub n_side: usize,
    /// Actuator pitch, m (the lenslet pitch).
    pub pitch_m: f64,
    /// Influence-function coupling: its value at one pitch from the actuator.
    pub coupling: f64,
    /// `n_side × n_side`, row = y.
    pub valid: Array2<bool>,
    /// `B[j][l] = IF((x_j − x_l)/d)` for pupil pixel centres `x_j = (j + ½)Δ − L/2` and
    /// actuators `x_l = −L/2 + l d` (the same along y).
    weights: Array2<f64>,
}

impl Dm {
    /// The DM of an `nL × nL` array of `samples_per_lenslet` pixels per lenslet; `lenslets_valid`
    /// for the corner rule.
    pub fn fried(
        lenslets_valid: &Array2<bool>,
        samples_per_lenslet: usize,
        pitch_m: f64,
        coupling: f64,
        rule: ValidActuators,
    ) -> Result<Self, ParamError> {
        check_coupling(coupling)?;
        require(pitch_m > 0.0 && pitch_m.is_finite(), "pitch_m", || {
            format!("must be > 0, got {pitch_m}")
        })?;
        let nl = lenslets_valid.nrows();
        let n_side = nl + 1;
        let valid = match rule {
            ValidActuators::Corners => Array2::from_shape_fn((n_side, n_side), |(k, l)| {
                let lit = |m: Option<usize>, q: Option<usize>| match (m, q) {
                    (Some(m), Some(q)) if m < nl && q < nl => lenslets_valid[[m, q]],
                    _ => false,
                };
                let (km, lm) = (k.checked_sub(1), l.checked_sub(1));
                lit(Some(k), Some(l)) || lit(km, Some(l)) || lit(Some(k), lm) || lit(km, lm)
            }),
            ValidActuators::Radius { obstruction } => {
                require((0.0..1.0).contains(&obstruction), "obstruction", || {
                    format!("must be in [0, 1), got {obstruction}")
                })?;
                let half = nl as f64 / 2.0; // pupil radius in pitches
                let (r_out, r_in) = (half + 0.7533, obstruction * half - 0.5);
                Array2::from_shape_fn((n_side, n_side), |(k, l)| {
                    let r = (k as f64 - half).hypot(l as f64 - half);
                    r <= r_out && r >= r_in
                })
            }
        };
        let p = samples_per_lenslet as f64;
        let npx = nl * samples_per_lenslet;
        let weights = Array2::from_shape_fn((npx, n_side), |(j, l)| {
            influence((j as f64 + 0.5) / p - l as f64, coupling)
        });
        Ok(Self {
            n_side,
            pitch_m,
            coupling,
            valid,
            weights,
        })
    }

    /// Number of valid (driven) actuators.
    pub fn n_valid(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// Side of the pupil grid.
    pub fn pupil_px(&self) -> usize {
        self.weights.nrows()
    }

    /// The mirror's OPD on the pupil grid for commands `a` (`n_side × n_side`, metres; invalid
    /// actuators are taken as given — keep them at zero): `OPD = B a Bᵀ`, two passes.
    pub fn opd_m(&self, a: ArrayView2<f64>, scratch: &mut Array2<f64>, out: &mut Array2<f64>) {
        // scratch = a Bᵀ (n_side × npx), out = B scratch.
        ndarray::linalg::general_mat_mul(1.0, &a, &self.weights.t(), 0.0, scratch);
        ndarray::linalg::general_mat_mul(1.0, &self.weights, scratch, 0.0, out);
    }

    /// The adjoint of [`Dm::opd_m`]: `Bᵀ v B` (`n_side × n_side`) of a pupil map `v`.
    pub fn adjoint(&self, v: &Array2<f64>, scratch: &mut Array2<f64>, out: &mut Array2<f64>) {
        // scratch = Bᵀ v (n_side × npx), out = scratch B.
        ndarray::linalg::general_mat_mul(1.0, &self.weights.t(), v, 0.0, scratch);
        ndarray::linalg::general_mat_mul(1.0, scratch, &self.weights, 0.0, out);
    }

    /// Scratch for [`Dm::opd_m`] and [`Dm::adjoint`].
    pub fn make_scratch(&self) -> Array2<f64> {
        Array2::zeros((self.n_side, self.pupil_px()))
    }
}

mod corrector;
mod fit;
pub mod lattice;
#[cfg(feature = "mvm")]
mod lattice_corrector;
pub mod layout;
mod mirror;
mod projection;
#[cfg(feature = "mvm")]
mod sampler;
#[cfg(feature = "mvm")]
mod stitch;

pub use corrector::{DmCorrector, DmSurface};
pub use fit::{DmFit, FitWork, fitting_residual_variance};
pub use lattice::{LatticeDm, LatticeSpec};
#[cfg(feature = "mvm")]
pub use lattice_corrector::LatticeCorrector;
pub use layout::{ActuatorLayout, Petals};
pub use mirror::Mirror;
pub use projection::{DmProjection, FourierProjector};
#[cfg(feature = "mvm")]
pub use sampler::SpectrumSampler;
