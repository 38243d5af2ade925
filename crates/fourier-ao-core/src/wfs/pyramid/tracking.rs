//! Optical-gain tracking from the modulation camera (reference `pyramid.md` §4; OOPAO
//! `GainSensingCamera`, Chambouleyron et al. 2021): every `camera_every_frames` frames the focal
//! intensity of the residual (modulated, before the pyramid) is added to an exposure; every
//! `update_every_frames` frames that exposure's convolutive response is compared with the flat
//! wavefront's at each frequency of the reconstruction grid, and the reconstructor's final filter
//! is divided by the ratio, `R_sky = R/OG(f)` (the Gerchberg projector is invariant to it).

use super::Pyramid;
use super::gains::FocalCumulative;
use crate::param::{ParamError, require};
use crate::reconstruct::ReconGrid;
use ndarray::Array2;

/// The optical gains' bounds: an estimate outside is clipped (a filter divided by less than 0.1
/// would amplify a bin tenfold).
pub const OPTICAL_GAIN_RANGE: (f64, f64) = (0.1, 2.0);

/// How often the modulation camera exposes and the final filter is updated, in loop frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpticalGainTracking {
    /// Frames between two modulation-camera images (≥ 1).
    pub camera_every_frames: usize,
    /// Frames between two updates of the final filter (≥ `camera_every_frames`): each uses the
    /// images taken since the last.
    pub update_every_frames: usize,
}

impl OpticalGainTracking {
    /// Both cadences at least 1, the update no faster than the camera.
    pub fn check(&self) -> Result<(), ParamError> {
        require(
            self.camera_every_frames >= 1,
            "og_camera_every_frames",
            || format!("must be ≥ 1, got {}", self.camera_every_frames),
        )?;
        require(
            self.update_every_frames >= self.camera_every_frames,
            "og_update_every_frames",
            || {
                format!(
                    "must be ≥ og_camera_every_frames ({}), got {}",
                    self.camera_every_frames, self.update_every_frames
                )
            },
        )
    }
}

/// The optical gain at `ν` (cycles per pupil): the sky response projected on the calibration's,
/// `(W_cal · W_sky)/|W_cal|²` over the x and y signals, clipped to [`OPTICAL_GAIN_RANGE`]; 1
/// where the calibration has no response (piston).
pub fn optical_gain(sky: &FocalCumulative, calibration: &FocalCumulative, nu: (f64, f64)) -> f64 {
    let (c, s) = (calibration.w_xy(nu), sky.w_xy(nu));
    let norm = c.0 * c.0 + c.1 * c.1;
    if norm < 1e-12 {
        return 1.0;
    }
    ((c.0 * s.0 + c.1 * s.1) / norm).clamp(OPTICAL_GAIN_RANGE.0, OPTICAL_GAIN_RANGE.1)
}

/// The tracker of one loop sensor.
#[derive(Clone)]
pub(super) struct OgTracker {
    cadence: OpticalGainTracking,
    calibration: FocalCumulative,
    apex_px: f64,
    px_per_lambda_over_d: f64,
    exposure: Array2<f64>,
    images: usize,
    frame: usize,
    last: Option<Vec<f64>>,
}

impl OgTracker {
    /// The tracker of `pyramid`, calibrated on the flat wavefront at its working modulation.
    pub(super) fn new(pyramid: &mut Pyramid, cadence: OpticalGainTracking) -> Self {
        let n = pyramid.pupil_px();
        let flat = pyramid.modulation_camera(&Array2::zeros((n, n)));
        let (apex_px, px_per_lambda_over_d) = pyramid.apex_px();
        Self {
            cadence,
            calibration: FocalCumulative::new(&flat, apex_px, px_per_lambda_over_d),
            apex_px,
            px_per_lambda_over_d,
            exposure: Array2::zeros(flat.dim()),
            images: 0,
            frame: 0,
            last: None,
        }
    }

    /// Counts a measured frame; on the camera's frames adds the residual's modulated focal image.
    pub(super) fn after_measure(&mut self, pyramid: &mut Pyramid, phase_rad: &Array2<f64>) {
        self.frame += 1;
        if self.frame.is_multiple_of(self.cadence.camera_every_frames) {
            self.exposure += &pyramid.modulation_camera(phase_rad);
            self.images += 1;
        }
    }

    /// On an update frame, `1/OG` at every cell of `grid` (natural layout) from the images taken
    /// since the last update, which are then cleared.
    pub(super) fn factor(&mut self, grid: &ReconGrid) -> Option<Vec<f64>> {
        if self.images == 0 || !self.frame.is_multiple_of(self.cadence.update_every_frames) {
            return None;
        }
        let omega = &self.exposure / self.images as f64;
        let sky = FocalCumulative::new(&omega, self.apex_px, self.px_per_lambda_over_d);
        self.exposure.fill(0.0);
        self.images = 0;
        let n = grid.n();
        let diameter_m = grid.n_lenslets as f64 * grid.pitch_m;
        let og: Vec<f64> = (0..n * n)
            .map(|k| {
                let nu = (
                    grid.freq_per_m(k % n) * diameter_m,
                    grid.freq_per_m(k / n) * diameter_m,
                );
                optical_gain(&sky, &self.calibration, nu)
            })
            .collect();
        let factor = og.iter().map(|g| 1.0 / g).collect();
        self.last = Some(og);
        Some(factor)
    }

    /// The last estimate of the optical gains on the grid (natural layout).
    pub(super) fn last(&self) -> Option<&[f64]> {
        self.last.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::aperture::circular_pupil;
    use crate::random::SimRng;
    use crate::wfs::pyramid::{PyramidSettings, PyramidWfs};
    use crate::wfs::{Slopes, WaveFrontSensor};
    use rand::SeedableRng;
    use std::f64::consts::PI;

    fn sensor(cadence: OpticalGainTracking) -> PyramidWfs {
        let settings = PyramidSettings {
            modulation_lambda_over_d: 2.0,
            ..PyramidSettings::default()
        };
        let pyr = Pyramid::new(&circular_pupil(32, 0.0), 8, settings).unwrap();
        PyramidWfs::new(pyr, 1e-6).with_optical_gain_tracking(cadence)
    }

    #[test]
    fn a_flat_residual_has_unit_gains_and_an_aberrated_one_lower_gains_at_low_frequency() {
        let cadence = OpticalGainTracking {
            camera_every_frames: 2,
            update_every_frames: 4,
        };
        let grid = ReconGrid::new(8, 3, 1.0).unwrap();
        let mut rng = SimRng::seed_from_u64(1);
        let mut slopes = Slopes::zeros(8);
        let mut wfs = sensor(cadence);
        let flat = Array2::zeros((32, 32));
        for frame in 1..=4 {
            wfs.measure(&flat, &mut rng, &mut slopes);
            let factor = wfs.final_filter_factor(&grid);
            assert_eq!(factor.is_some(), frame == 4, "frame {frame}");
            if let Some(f) = factor {
                assert!(f.iter().all(|&v| (v - 1.0).abs() < 1e-12));
            }
        }
        // 0.6 rad rms of high-order ripple (5 and 7 cycles per pupil), in metres at 1 µm.
        let ripple = Array2::from_shape_fn((32, 32), |(i, j)| {
            let (x, y) = (j as f64 / 32.0, i as f64 / 32.0);
            0.6 * (2.0 * PI * (5.0 * x + 7.0 * y)).sin() * 2f64.sqrt() * 1e-6 / (2.0 * PI)
        });
        let mut wfs = sensor(cadence);
        for _ in 0..4 {
            wfs.measure(&ripple, &mut rng, &mut slopes);
        }
        assert!(wfs.final_filter_factor(&grid).is_some());
        let og = wfs.optical_gains().unwrap();
        // The first bin along ν_x: below 1, above e^(−σ²) = 0.70 less a margin.
        let low = og[1];
        assert!((0.6..0.98).contains(&low), "OG at the first bin {low}");
    }
}
