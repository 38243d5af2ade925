//! Telescope pupil and photometry (paper Table 1).

pub mod photometry;

use ndarray::Array2;

/// Circular pupil of `n_px` pixels across the diameter, transmission 1 where the pixel centre
/// `(j + ½)` lies within the outer radius and outside `obstruction × radius`.
pub fn circular_pupil(n_px: usize, obstruction: f64) -> Array2<f64> {
    let r_out = n_px as f64 / 2.0;
    let r_in = obstruction * r_out;
    Array2::from_shape_fn((n_px, n_px), |(i, j)| {
        let y = i as f64 + 0.5 - r_out;
        let x = j as f64 + 0.5 - r_out;
        let r = (x * x + y * y).sqrt();
        if r <= r_out && r >= r_in { 1.0 } else { 0.0 }
    })
}
