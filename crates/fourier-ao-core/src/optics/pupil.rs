//! Telescope pupils: the transmission map on the pupil pixel grid (`[row = y][col = x]`, the pupil
//! diameter spanning the grid, pixel centres at `(j + ½)·D/n_px`). One variant per shape; a new
//! shape is one variant here and one file beside this one.

use crate::param::{ParamError, require};
use ndarray::Array2;

/// The shape of the telescope pupil.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum PupilShape {
    /// A disc of the telescope diameter with an optional central obstruction (a fraction of the
    /// diameter); binary, sampled at the pixel centres (the paper's pupil: obstruction 0).
    Circle {
        #[cfg_attr(feature = "serde", serde(default))]
        obstruction: f64,
    },
}

impl Default for PupilShape {
    fn default() -> Self {
        PupilShape::Circle { obstruction: 0.0 }
    }
}

impl std::fmt::Display for PupilShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PupilShape::Circle { obstruction } => {
                write!(f, "circle, central obstruction {obstruction}")
            }
        }
    }
}

impl PupilShape {
    /// Checks the shape's parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        match *self {
            PupilShape::Circle { obstruction } => {
                require((0.0..1.0).contains(&obstruction), "obstruction", || {
                    format!("must be in [0, 1), got {obstruction}")
                })
            }
        }
    }

    /// Transmission on an `n_px × n_px` grid spanning the diameter.
    pub fn transmission(&self, n_px: usize) -> Array2<f64> {
        match *self {
            PupilShape::Circle { obstruction } => circular_pupil(n_px, obstruction),
        }
    }
}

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
