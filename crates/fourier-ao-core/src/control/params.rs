//! The loop's parameters: mode, frame rate, gain, delay and the frame schedule.

use super::*;

/// Open or closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum LoopMode {
    /// Each frame corrects with that frame's reconstruction alone.
    Open,
    /// The integrator accumulates the reconstructions of the residual.
    Closed,
}

/// Loop timing and gain (also the `[loop]` table of experiment files).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LoopParams {
    /// Open or closed loop.
    pub mode: LoopMode,
    /// Integrator gain `g` (closed loop).
    pub gain: f64,
    /// Frames between a measurement and the first frame it corrects: 1 (the paper's loop) or
    /// more; 0 is the loop without delay, the camera seeing the correction of the current
    /// frame's own measurement (the error budget's delay switch).
    pub delay_frames: usize,
    /// Frames run before the exposure starts.
    pub warmup_frames: usize,
    /// Frames of the science exposure (paper: 200).
    pub exposure_frames: usize,
    /// Atmosphere frames advanced per loop frame in open loop (decorrelates frames; 1 in closed loop).
    pub frame_stride: usize,
    /// Loop rate (paper Table 1: 1 kHz): the WFS exposure and the atmosphere's time step.
    pub frame_rate_hz: f64,
}

impl Default for LoopParams {
    /// Closed loop, gain 0.5, one-frame delay, 30 warm-up and 200 exposure frames (paper: 200),
    /// 1 kHz.
    fn default() -> Self {
        Self {
            mode: LoopMode::Closed,
            gain: 0.5,
            delay_frames: 1,
            warmup_frames: 30,
            exposure_frames: 200,
            frame_stride: 1,
            frame_rate_hz: 1000.0,
        }
    }
}

impl LoopParams {
    /// The loop's own ranges. Comparisons are written `!(x > 0)` so NaN fails them.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.mode == LoopMode::Closed {
            require(self.gain > 0.0 && self.gain < 2.0, "gain", || {
                format!("must be in (0, 2), got {}", self.gain)
            })?;
        }
        require(
            self.delay_frames >= 1 || self.mode == LoopMode::Closed,
            "delay_frames",
            || "must be ≥ 1 in open loop".into(),
        )?;
        require(self.exposure_frames >= 1, "exposure_frames", || {
            "must be ≥ 1".into()
        })?;
        require(
            self.frame_rate_hz > 0.0 && self.frame_rate_hz.is_finite(),
            "frame_rate_hz",
            || format!("must be > 0, got {}", self.frame_rate_hz),
        )
    }

    /// Atmosphere frames advanced per loop frame (`frame_stride` in open loop, 1 in closed loop).
    pub fn stride(&self) -> usize {
        if self.mode == LoopMode::Open {
            self.frame_stride.max(1)
        } else {
            1
        }
    }

    /// Atmosphere frames a run advances through.
    pub fn atmosphere_steps(&self) -> usize {
        (self.warmup_frames + self.exposure_frames) * self.stride() + 1
    }

    /// Frame period, s (`1 / frame_rate_hz`).
    pub fn frame_s(&self) -> f64 {
        1.0 / self.frame_rate_hz
    }
}
