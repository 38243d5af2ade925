//! Centroid estimation (OOMAO `dataProcessing`): centre of gravity of each spot with an optional
//! threshold, minus the flat-wave-front reference, times the optical gain that turns pixels into
//! radians of phase difference across the lenslet.

use ndarray::Array2;

/// Spots → slopes for one lenslet array.
#[derive(Debug, Clone)]
pub struct CentroidEstimator {
    /// Pixels below this many electrons are set to zero before the centre of gravity (0 = none).
    pub threshold_e: f64,
    /// Reference centroids (pixels) of a flat wave-front, per lenslet.
    pub ref_x: Array2<f64>,
    /// Reference y centroids, pixels, per lenslet.
    pub ref_y: Array2<f64>,
    /// Radians of phase difference across `d` per pixel of centroid shift (`π` for Nyquist pixels,
    /// times the optical-gain calibration).
    pub rad_per_px: f64,
}

impl CentroidEstimator {
    /// An uncalibrated estimator (references 0, `rad_per_px` given).
    pub fn new(n_lenslets: usize, threshold_e: f64, rad_per_px: f64) -> Self {
        Self {
            threshold_e,
            ref_x: Array2::zeros((n_lenslets, n_lenslets)),
            ref_y: Array2::zeros((n_lenslets, n_lenslets)),
            rad_per_px,
        }
    }

    /// Slopes `(s_x, s_y)` of lenslet `(m, q)` from its `n × n` spot; pixels below the larger of
    /// `threshold_e` and this frame's relative level `frame_threshold` (0 = none) are zeroed.
    pub fn slopes(
        &self,
        spot: &[f64],
        n: usize,
        m: usize,
        q: usize,
        frame_threshold: f64,
    ) -> (f64, f64) {
        let (x, y) = centre_of_gravity(spot, n, self.threshold_e.max(frame_threshold));
        (
            (x - self.ref_x[[m, q]]) * self.rad_per_px,
            (y - self.ref_y[[m, q]]) * self.rad_per_px,
        )
    }
}

/// Centre of gravity `(x, y)` in pixels (0 = centre of the first pixel) of an `n × n` spot, after
/// setting pixels below `threshold` to zero. Returns the geometric centre for an empty spot.
pub fn centre_of_gravity(spot: &[f64], n: usize, threshold: f64) -> (f64, f64) {
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (k, &v) in spot.iter().enumerate() {
        let v = if threshold > 0.0 && v < threshold {
            0.0
        } else {
            v
        };
        s += v;
        sx += v * (k % n) as f64;
        sy += v * (k / n) as f64;
    }
    if s.abs() < 1e-300 {
        ((n as f64 - 1.0) / 2.0, (n as f64 - 1.0) / 2.0)
    } else {
        (sx / s, sy / s)
    }
}
