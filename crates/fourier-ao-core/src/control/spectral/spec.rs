//! The controller's settings (the `[controller]` table of experiment files) and their ranges.

use super::ofc::integrator_gain_limit;
use crate::param::{ParamError, require};

/// Which controller closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum ControllerKind {
    /// The paper's integrator on the corrector's commands, one gain (`loop.gain`) for all modes.
    #[default]
    Integrator,
    /// A leaky integrator per Fourier mode, `u ← c·u + g·e` (`loop.gain`, `leak`).
    Leaky,
    /// Optimized-gain Fourier control: one integrator gain per mode from its POL PSD.
    Ofc,
    /// Predictive Fourier control: a Kalman predictor per mode from the identified wind layers.
    Pfc,
}

/// Controller settings. The Fourier controllers start as an integrator of gain `loop.gain` and
/// (OFC, PFC) re-estimate every `update_every_frames` frames from the last `telemetry_frames`
/// frames of pseudo-open-loop telemetry.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ControllerSpec {
    /// `"integrator"` (default), `"leaky"`, `"ofc"` or `"pfc"`.
    pub kind: ControllerKind,
    /// Leak `c` of the Fourier integrators (1 = none; Keck runs 0.99).
    pub leak: f64,
    /// Frames between two estimates of the gains or the model (OFC, PFC).
    pub update_every_frames: usize,
    /// POL frames each estimate uses (≥ 2 periodogram segments).
    pub telemetry_frames: usize,
    /// Bins of each periodogram segment (Hann, half overlap).
    pub psd_frames: usize,
    /// Largest OFC gain; default 0.9 of the integrator's stability limit for the loop's delay.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub max_gain: Option<f64>,
    /// Share of each new OFC gain taken (rate limit; the first estimate is taken whole).
    pub gain_rate: f64,
    /// PFC: layers identified at most.
    pub layers: usize,
    /// PFC: velocities searched within `|v_x|, |v_y| ≤` this, m/s.
    pub max_wind_m_per_s: f64,
    /// PFC: velocity grid step, m/s.
    pub wind_step_m_per_s: f64,
    /// PFC: a layer is accepted when the share of the modes' peaks its velocity matches exceeds
    /// the share the opposite velocity matches by at least this (the directional likelihood).
    pub min_likelihood: f64,
    /// PFC: the layers' velocities `[v_x, v_y]` m/s taken as known instead of identified (the
    /// wind from another instrument; a wrong one shows the mis-identification failure). The
    /// model is then these layers and the slow part only, without the modes' own peaks.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Vec::is_empty"))]
    pub given_layers: Vec<[f64; 2]>,
    /// PFC: keep a mode's predictor only where its replayed error beats OFC's integrator
    /// (default true; false runs the predictor on every controlled mode).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "is_true"))]
    pub replay_guard: bool,
    /// PFC: feed the predictors the telemetry's pseudo-open loop and apply their prediction as
    /// the command (open-loop form; default false: the closed-loop form, fed this frame's error
    /// plus the command that made its correction) — the ablation of the closed-loop form.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "std::ops::Not::not"))]
    pub open_loop_prediction: bool,
    /// OFC, PFC: form the telemetry's pseudo-open loop on the spectrum, `e + u(t − d)` (what a
    /// real-time computer records: no second reconstruction), instead of in slope space (the
    /// default: the slopes of the applied correction added to the measured ones and
    /// reconstructed). On the spectrum, a mode no sensor sees carries the controller's own
    /// commands.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "std::ops::Not::not"))]
    pub spectrum_telemetry: bool,
}

#[cfg(feature = "serde")]
fn is_true(v: &bool) -> bool {
    *v
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Integrator,
            leak: 1.0,
            update_every_frames: 500,
            telemetry_frames: 2048,
            psd_frames: 512,
            max_gain: None,
            gain_rate: 0.5,
            layers: 3,
            max_wind_m_per_s: 40.0,
            wind_step_m_per_s: 0.5,
            min_likelihood: 0.1,
            given_layers: Vec::new(),
            replay_guard: true,
            open_loop_prediction: false,
            spectrum_telemetry: false,
        }
    }
}

/// Longest loop delay the Fourier controllers take, frames.
pub const MAX_DELAY_FRAMES: usize = 3;

impl ControllerSpec {
    /// Whether these are the defaults (the paper's integrator; left out of serialised files).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the controller acts on the reconstructor's spectrum.
    pub fn is_fourier(&self) -> bool {
        self.kind != ControllerKind::Integrator
    }

    /// The largest gain OFC may set for `delay` frames.
    pub fn max_gain_for(&self, delay: usize) -> f64 {
        self.max_gain
            .unwrap_or_else(|| 0.9 * integrator_gain_limit(self.leak, delay))
    }

    /// The ranges, for a loop of `delay` frames and bootstrap gain `gain`. Comparisons are written
    /// `!(x > 0)` so NaN fails them.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self, delay: usize, gain: f64) -> Result<(), ParamError> {
        if !self.is_fourier() {
            return Ok(());
        }
        require(
            (1..=MAX_DELAY_FRAMES).contains(&delay),
            "delay_frames",
            || {
                format!(
                    "the Fourier controllers take 1 to {MAX_DELAY_FRAMES} frames of delay, got {delay}"
                )
            },
        )?;
        require(self.leak > 0.0 && self.leak <= 1.0, "leak", || {
            format!("must be in (0, 1], got {}", self.leak)
        })?;
        let limit = integrator_gain_limit(self.leak, delay);
        require(gain < limit, "gain", || {
            format!(
                "{gain} is unstable with {delay} frame(s) of delay and leak {}: the limit is {limit:.4}",
                self.leak
            )
        })?;
        if let Some(g) = self.max_gain {
            require(g > 0.0 && g < limit, "max_gain", || {
                format!(
                    "must be in (0, {limit:.4}) (the stability limit for {delay} frame(s) of delay), got {g}"
                )
            })?;
        }
        require(self.psd_frames >= 16, "psd_frames", || {
            format!("must be ≥ 16, got {}", self.psd_frames)
        })?;
        require(
            self.telemetry_frames >= 2 * self.psd_frames,
            "telemetry_frames",
            || {
                format!(
                    "must be ≥ 2 × psd_frames = {}, got {}",
                    2 * self.psd_frames,
                    self.telemetry_frames
                )
            },
        )?;
        require(self.update_every_frames >= 1, "update_every_frames", || {
            "must be ≥ 1".into()
        })?;
        require(
            self.gain_rate > 0.0 && self.gain_rate <= 1.0,
            "gain_rate",
            || format!("must be in (0, 1], got {}", self.gain_rate),
        )?;
        require(
            self.layers >= 1 && self.layers < super::kalman::MAX_COMPONENTS,
            "layers",
            || {
                format!(
                    "must be 1 to {}, got {}",
                    super::kalman::MAX_COMPONENTS - 1,
                    self.layers
                )
            },
        )?;
        require(
            self.max_wind_m_per_s > 0.0 && self.max_wind_m_per_s.is_finite(),
            "max_wind_m_per_s",
            || format!("must be > 0, got {}", self.max_wind_m_per_s),
        )?;
        require(
            self.wind_step_m_per_s > 0.0 && self.wind_step_m_per_s <= self.max_wind_m_per_s,
            "wind_step_m_per_s",
            || {
                format!(
                    "must be in (0, max_wind_m_per_s], got {}",
                    self.wind_step_m_per_s
                )
            },
        )?;
        require(
            self.given_layers.len() < super::kalman::MAX_COMPONENTS
                && self.given_layers.iter().flatten().all(|v| v.is_finite()),
            "given_layers",
            || {
                format!(
                    "takes 0 to {} finite [v_x, v_y] pairs, got {:?}",
                    super::kalman::MAX_COMPONENTS - 1,
                    self.given_layers
                )
            },
        )?;
        require(
            self.min_likelihood > 0.0 && self.min_likelihood <= 1.0,
            "min_likelihood",
            || format!("must be in (0, 1], got {}", self.min_likelihood),
        )
    }
}
