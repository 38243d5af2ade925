//! Lenslet geometry shared by the sensors: `nL × nL` lenslets of `P × P` pupil pixels, the
//! illuminated fraction of each, and the valid set: the lenslet's light relative to the brightest
//! lenslet's at least a threshold (0.5 in the paper's set-up; OOMAO `minLightRatio`, OOPAO
//! `lightRatio`). For a pupil whose full lenslets transmit 1 (the circle, VLT) this is the lit
//! fraction; for the segmented pupils it discounts the gaps' uniform loss.

use crate::param::{ParamError, require};
use ndarray::Array2;

/// The lenslets of a sensor over a pupil sampled `P` pixels per lenslet.
#[derive(Debug, Clone, PartialEq)]
pub struct LensletGeometry {
    /// Lenslets across the pupil, `nL`.
    pub n_lenslets: usize,
    /// Pupil pixels per lenslet `P`.
    pub samples_per_lenslet: usize,
    /// Mean pupil transmission over each lenslet's pixels.
    pub illumination: Array2<f64>,
    /// Lenslets whose illumination relative to the brightest is at least the threshold.
    pub valid: Array2<bool>,
}

impl LensletGeometry {
    /// Lenslets of `pupil` (an `nL·P × nL·P` transmission map); valid where at least
    /// `min_illumination` of the lenslet is lit.
    pub fn new(
        pupil: &Array2<f64>,
        n_lenslets: usize,
        min_illumination: f64,
    ) -> Result<Self, ParamError> {
        require(n_lenslets >= 2, "n_lenslets", || {
            format!("must be ≥ 2, got {n_lenslets}")
        })?;
        let npx = pupil.nrows();
        require(
            pupil.ncols() == npx && npx.is_multiple_of(n_lenslets) && npx / n_lenslets >= 2,
            "pixels_per_lenslet",
            || {
                format!(
                    "a {npx}-pixel pupil does not split into {n_lenslets} lenslets of ≥ 2 pixels"
                )
            },
        )?;
        require(
            min_illumination > 0.0 && min_illumination <= 1.0,
            "min_illumination",
            || format!("must be in (0, 1], got {min_illumination}"),
        )?;
        let illumination = illuminated_fraction(pupil, n_lenslets);
        let valid = valid_by_light_ratio(&illumination, min_illumination);
        require(valid.iter().any(|&v| v), "min_illumination", || {
            "no lenslet is lit enough to be valid".into()
        })?;
        Ok(Self {
            n_lenslets,
            samples_per_lenslet: npx / n_lenslets,
            illumination,
            valid,
        })
    }

    /// Side of the pupil pixel grid, `nL·P`.
    pub fn pupil_px(&self) -> usize {
        self.n_lenslets * self.samples_per_lenslet
    }

    /// Number of valid lenslets.
    pub fn n_valid(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// `1` on the pupil pixels of valid lenslets, `0` elsewhere.
    pub fn valid_pixels(&self) -> Array2<f64> {
        let p = self.samples_per_lenslet;
        let n = self.pupil_px();
        Array2::from_shape_fn(
            (n, n),
            |(i, j)| {
                if self.valid[[i / p, j / p]] { 1.0 } else { 0.0 }
            },
        )
    }
}

/// Mean transmission of each lenslet's `P × P` pixels.
pub fn illuminated_fraction(pupil: &Array2<f64>, n_lenslets: usize) -> Array2<f64> {
    let p = pupil.nrows() / n_lenslets;
    Array2::from_shape_fn((n_lenslets, n_lenslets), |(m, q)| {
        let mut s = 0.0;
        for i in 0..p {
            for j in 0..p {
                s += pupil[[m * p + i, q * p + j]];
            }
        }
        s / (p * p) as f64
    })
}

/// Valid lenslets of a pupil transmission map sampled `P` pixels per lenslet: the lenslet's light
/// relative to the brightest lenslet's is at least `min_fraction`.
pub fn valid_from_pupil(pupil: &Array2<f64>, n_lenslets: usize, min_fraction: f64) -> Array2<bool> {
    valid_by_light_ratio(&illuminated_fraction(pupil, n_lenslets), min_fraction)
}

/// `f / max f ≥ min_fraction`, with a tolerance of 1e-9 so that a lenslet cut exactly in half (a
/// spider of one pitch on a lenslet boundary) does not fall either way by rounding.
pub fn valid_by_light_ratio(illumination: &Array2<f64>, min_fraction: f64) -> Array2<bool> {
    let max = illumination.iter().copied().fold(0.0, f64::max);
    illumination.mapv(|f| max > 0.0 && f / max >= min_fraction - 1e-9)
}
