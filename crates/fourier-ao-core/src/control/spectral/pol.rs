//! Pseudo-open-loop reconstruction in slope space (fourier-control.md §1): the frame's measured
//! slopes plus the slopes of the correction the corrector applied (`turbulence − residual`, through
//! a noise-free geometric SH of the same lenslets), reconstructed by the loop's own Fourier
//! reconstructor: `z = R(s + S·c)`, the disturbance as an open-loop reconstructor would see it,
//! independent of the controller wherever the geometric SH models the sensor (exactly for the
//! geometric SH). It is the controller's telemetry (PSDs, identification, replays) by default; the
//! predictors themselves run on the spectrum's `e + u(t − d)`, which also carries the command
//! outside the pupil that no sensor sees. Telemetry formed from that (`spectrum_telemetry`) saves
//! this path's second reconstruction per frame; in the modes no sensor sees it holds the law's
//! own output, but those have no OFC gain and so no predictor.

use crate::random::SimRng;
use crate::reconstruct::Reconstructor;
use crate::wfs::{GeometricSh, Slopes, WaveFrontSensor};
use ndarray::Array2;
use num_complex::Complex64;

/// The POL reconstruction's sensor, reconstructor and buffers.
pub struct PolPath {
    sensor: GeometricSh,
    reconstructor: Box<dyn Reconstructor>,
    correction_m: Array2<f64>,
    slopes: Slopes,
}

impl std::fmt::Debug for PolPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolPath").finish_non_exhaustive()
    }
}

impl PolPath {
    /// The POL path of `sensor` (noise-free, the loop's lenslets and pupil) and `reconstructor`
    /// (a [`Reconstructor::fresh`] copy of the loop's).
    pub fn new(sensor: GeometricSh, reconstructor: Box<dyn Reconstructor>) -> Self {
        let n_px = sensor.geometry().n_lenslets * sensor.geometry().samples_per_lenslet;
        let nl = sensor.geometry().n_lenslets;
        Self {
            sensor,
            reconstructor,
            correction_m: Array2::zeros((n_px, n_px)),
            slopes: Slopes::zeros(nl),
        }
    }

    /// This frame's POL spectrum (the reconstructor's layout and scale) from the turbulence, the
    /// residual the sensor saw and its measured slopes.
    pub fn reconstruct(
        &mut self,
        turbulence_m: &Array2<f64>,
        residual_m: &Array2<f64>,
        measured: &Slopes,
        rng: &mut SimRng,
    ) -> &[Complex64] {
        ndarray::Zip::from(&mut self.correction_m)
            .and(turbulence_m)
            .and(residual_m)
            .for_each(|c, &t, &r| *c = t - r);
        self.sensor
            .measure(&self.correction_m, rng, &mut self.slopes);
        self.slopes.x += &measured.x;
        self.slopes.y += &measured.y;
        let (sx, sy) = self.slopes.as_slices();
        self.reconstructor.reconstruct(sx, sy);
        self.reconstructor.spectrum()
    }
}
