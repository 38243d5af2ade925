//! Frozen-flow multi-layer atmosphere: one von Kármán screen per layer with fractional r0, each
//! translated by `v·T` per frame with bicubic sub-pixel interpolation. Screens are sized so the
//! longest run never wraps around (no re-used turbulence). On-axis guide star: layers add.

use super::screen::{PhaseScreen, SpatialBand};
use crate::param::ParamError;
use ndarray::Array2;
use rand::Rng;
use std::f64::consts::PI;

/// One turbulent layer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LayerSpec {
    /// Fraction of the turbulence (`r0_l = r0·fraction^{−3/5}`).
    pub fraction: f64,
    /// Height above the telescope, m.
    pub altitude_m: f64,
    /// Wind speed, m/s (frozen flow).
    pub wind_speed_m_per_s: f64,
    /// Direction the layer moves towards, degrees from +x towards +y.
    pub wind_direction_deg: f64,
}

/// Turbulence statistics shared by all layers.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AtmosphereSpec {
    /// Fried parameter at `r0_wavelength_m`, metres.
    pub r0_m: f64,
    /// Wavelength `r0_m` is given at, m (r0 scales as λ^{6/5}).
    pub r0_wavelength_m: f64,
    /// Von Kármán outer scale `L0`, m.
    pub outer_scale_m: f64,
    /// The layers; their fractions sum to 1.
    pub layers: Vec<LayerSpec>,
    /// Add Johansson–Gavel sub-harmonics to each screen.
    pub subharmonics: bool,
    /// The part of the spectrum kept (error-budget switch; default `"full"`).
    #[cfg_attr(
        feature = "serde",
        serde(skip_serializing_if = "TurbulenceBand::is_full")
    )]
    pub band: TurbulenceBand,
    /// Multiplies every layer's wind speed (error-budget switch: 0 freezes the turbulence at the
    /// moving run's first frame, on the same screens; default 1).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "is_one"))]
    pub wind_scale: f64,
}

#[cfg(feature = "serde")]
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

/// Which spatial frequencies of the turbulence a run keeps, relative to the square band
/// `|fx|, |fy| < 1/(2d)` a corrector of the lenslet pitch `d` can represent. The screens are drawn
/// from the same random numbers whatever the choice, so `controllable + uncontrollable = full`
/// frame by frame (common random numbers across the error budget's runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum TurbulenceBand {
    #[default]
    /// Every spatial frequency (the default).
    Full,
    /// Inside the band: no fitting error and no aliasing (sub-harmonics included).
    Controllable,
    /// Outside the band: the fitting error alone.
    Uncontrollable,
}

impl TurbulenceBand {
    /// Whether this is the full spectrum (the default, left out of serialised files).
    pub fn is_full(&self) -> bool {
        *self == TurbulenceBand::Full
    }

    /// The band for a corrector of pitch `pitch_m` (cutoff `1/(2d)`).
    pub fn at(self, pitch_m: f64) -> SpatialBand {
        let fc = 0.5 / pitch_m;
        match self {
            TurbulenceBand::Full => SpatialBand::Full,
            TurbulenceBand::Controllable => SpatialBand::Below(fc),
            TurbulenceBand::Uncontrollable => SpatialBand::Above(fc),
        }
    }
}

impl Default for AtmosphereSpec {
    /// The paper's (OOMAO tutorial) atmosphere: r0 = 15 cm at 550 nm, L0 = 30 m, three layers.
    fn default() -> Self {
        let layer = |fraction, altitude_m, wind_speed_m_per_s, wind_direction_deg| LayerSpec {
            fraction,
            altitude_m,
            wind_speed_m_per_s,
            wind_direction_deg,
        };
        Self {
            r0_m: 0.15,
            r0_wavelength_m: 0.55e-6,
            outer_scale_m: 30.0,
            layers: vec![
                layer(0.7, 0.0, 5.0, 0.0),
                layer(0.25, 4000.0, 10.0, 45.0),
                layer(0.05, 10000.0, 20.0, 180.0),
            ],
            subharmonics: true,
            band: TurbulenceBand::Full,
            wind_scale: 1.0,
        }
    }
}

impl AtmosphereSpec {
    /// Checks the statistics and every layer. Comparisons are written `!(x > 0)` so NaN fails.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |field, message| Err(ParamError { field, message });
        if !(self.r0_m > 0.0 && self.r0_m.is_finite()) {
            return err("r0_m", format!("must be > 0, got {}", self.r0_m));
        }
        if !(self.outer_scale_m > 0.0) {
            return err(
                "outer_scale_m",
                format!("must be > 0, got {}", self.outer_scale_m),
            );
        }
        if !(self.r0_wavelength_m > 0.0 && self.r0_wavelength_m.is_finite()) {
            return err(
                "r0_wavelength_m",
                format!("must be > 0, got {}", self.r0_wavelength_m),
            );
        }
        if !(self.wind_scale >= 0.0 && self.wind_scale.is_finite()) {
            return err(
                "wind_scale",
                format!("must be ≥ 0 and finite, got {}", self.wind_scale),
            );
        }
        if self.layers.is_empty() {
            return err("layers", "need at least one layer".into());
        }
        for l in &self.layers {
            let finite = [
                l.fraction,
                l.altitude_m,
                l.wind_speed_m_per_s,
                l.wind_direction_deg,
            ]
            .iter()
            .all(|v| v.is_finite());
            if !(l.fraction > 0.0) || !(l.wind_speed_m_per_s >= 0.0) || !finite {
                return err(
                    "layers",
                    format!(
                        "fractions must be > 0, wind speeds ≥ 0 and every value finite, got {l:?}"
                    ),
                );
            }
        }
        Ok(())
    }

    /// Fried parameter at `wavelength_m` (`r0 ∝ λ^{6/5}`).
    pub fn r0_at(&self, wavelength_m: f64) -> f64 {
        super::psd::r0_at_wavelength(self.r0_m, self.r0_wavelength_m, wavelength_m)
    }
}

struct Layer {
    screen: PhaseScreen,
    /// Window origin at step 0 and its velocity, pixels and pixels per frame.
    x0_px: f64,
    y0_px: f64,
    vx_px: f64,
    vy_px: f64,
}

/// A frozen-flow atmosphere over an `n_px × n_px` pupil grid of pitch `dx_m`.
pub struct FrozenFlow {
    layers: Vec<Layer>,
    n_px: usize,
    /// Metres of OPD per radian of screen phase, `λ_r0/2π`.
    opd_per_rad: f64,
    tmp: Vec<f64>,
}

impl FrozenFlow {
    /// Draws the screens for a run of `steps` frames of `frame_s` seconds; `pitch_m` (the lenslet
    /// pitch) places the band edge of [`AtmosphereSpec::band`]. The screens' sizes and origins
    /// follow the unscaled winds, so `wind_scale` changes neither the draws nor frame 0.
    pub fn new(
        spec: &AtmosphereSpec,
        n_px: usize,
        dx_m: f64,
        frame_s: f64,
        steps: usize,
        pitch_m: f64,
        rng: &mut impl Rng,
    ) -> Self {
        let t_total = frame_s * steps as f64;
        let layers = spec
            .layers
            .iter()
            .map(|l| {
                let theta = l.wind_direction_deg.to_radians();
                let (vx, vy) = (
                    l.wind_speed_m_per_s * theta.cos() / dx_m,
                    l.wind_speed_m_per_s * theta.sin() / dx_m,
                );
                let travel = (vx.abs().max(vy.abs()) * t_total).ceil() as usize;
                let n = screen_size(n_px + travel + 8).max(2 * n_px);
                let r0_l = spec.r0_m * l.fraction.powf(-3.0 / 5.0);
                let screen = PhaseScreen::von_karman_band(
                    n,
                    dx_m,
                    r0_l,
                    spec.outer_scale_m,
                    spec.subharmonics,
                    spec.band.at(pitch_m),
                    rng,
                );
                // φ(x, t) = φ₀(x − v t): the window moves against the wind over the screen.
                let x0 = 3.0 + (vx * t_total).max(0.0);
                let y0 = 3.0 + (vy * t_total).max(0.0);
                Layer {
                    screen,
                    x0_px: x0,
                    y0_px: y0,
                    vx_px: vx * frame_s * spec.wind_scale,
                    vy_px: vy * frame_s * spec.wind_scale,
                }
            })
            .collect();
        Self {
            layers,
            n_px,
            opd_per_rad: spec.r0_wavelength_m / (2.0 * PI),
            tmp: Vec::new(),
        }
    }

    /// Turbulent OPD (metres) on the pupil grid at frame `step` (overwrites `out`).
    pub fn opd_m(&mut self, step: usize, out: &mut Array2<f64>) {
        assert_eq!(out.dim(), (self.n_px, self.n_px));
        out.fill(0.0);
        for l in &self.layers {
            let x = l.x0_px - l.vx_px * step as f64;
            let y = l.y0_px - l.vy_px * step as f64;
            l.screen
                .add_window(x, y, self.opd_per_rad, out, &mut self.tmp);
        }
    }
}

/// Smallest `2^a·3^b ≥ n` (fast FFT sizes).
pub fn screen_size(n: usize) -> usize {
    let mut best = usize::MAX;
    let mut p3 = 1;
    while p3 < 2 * n {
        let mut v = p3;
        while v < n {
            v *= 2;
        }
        best = best.min(v);
        p3 *= 3;
    }
    best
}
