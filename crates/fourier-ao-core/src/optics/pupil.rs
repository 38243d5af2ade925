//! The choice of telescope pupil: [`PupilShape`], one variant per shape, and its transmission map
//! on the pupil pixel grid (the grid spanning the lenslet array's extent `L`). A new shape is one
//! variant here and one file beside this one implementing [`Aperture`] from `aperture.rs`
//! (reference `pupils-and-dm.md` §1).
//!
//! Rasterisation: the paper's circle is sampled at the pixel centres (binary). The other shapes
//! are averaged over `supersample²` points per pixel (HCIPy's `evaluate_supersampled`), so a
//! spider thinner than a pixel gives fractional transmission; `supersample = 1` is the binary,
//! pixel-centre mask OOPAO, OOMAO and COMPASS use, for cross-checks. The transmission is the
//! field amplitude (the SH's photons per pixel scale with its square).

use super::aperture::{Aperture, circular_pupil, rasterise};
#[cfg(feature = "serde")]
use super::elt::ELT_SPIDER_WIDTH_M;
use super::elt::{ELT_DIAMETER_M, EltPupil};
#[cfg(feature = "serde")]
use super::vlt::VLT_SPIDER_WIDTH_M;
use super::vlt::{VLT_DIAMETER_M, VLT_OBSTRUCTION_M, VltPupil};
use crate::param::{ParamError, require};
use ndarray::Array2;

/// ELT-mini: the ELT geometry scaled to the paper's 8 m (`8 / 39.14634`).
pub const ELT_MINI_SCALE: f64 = 8.0 / ELT_DIAMETER_M;

/// The shape of the telescope pupil.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum PupilShape {
    /// A disc spanning the grid with an optional central obstruction (a fraction of the
    /// diameter); binary, sampled at the pixel centres (the paper's pupil: obstruction 0; the
    /// VLT's 1.116/8 = 0.1395 gives SAXO's 1240 valid lenslets).
    Circle {
        #[cfg_attr(feature = "serde", serde(default))]
        /// Central obstruction, a fraction of the diameter (default 0).
        obstruction: f64,
    },
    /// VLT Unit Telescope 1–3: 8.000 m, 1.116 m obstruction, four spiders off the centre.
    Vlt {
        #[cfg_attr(feature = "serde", serde(default = "vlt_spider_width"))]
        /// Spider width, m.
        spider_width_m: f64,
        #[cfg_attr(feature = "serde", serde(default))]
        /// Rotation of the pupil, degrees counter-clockwise.
        rotation_deg: f64,
        #[cfg_attr(feature = "serde", serde(default = "default_supersample"))]
        /// Sub-samples per pixel side for the transmission (area-weighted grey pixels).
        supersample: usize,
    },
    /// ELT-like: 798 hexagonal segments, central hole, six spiders (the grid must span
    /// [`PupilShape::outer_diameter_m`], 39.04 m unrotated: 80 lenslets of 0.5 m do).
    Elt {
        #[cfg_attr(feature = "serde", serde(default = "elt_spider_width"))]
        /// Spider width, m.
        spider_width_m: f64,
        #[cfg_attr(feature = "serde", serde(default))]
        /// Rotation of the pupil, degrees counter-clockwise.
        rotation_deg: f64,
        #[cfg_attr(feature = "serde", serde(default = "default_supersample"))]
        /// Sub-samples per pixel side for the transmission.
        supersample: usize,
    },
    /// The ELT geometry scaled to 8 m (segments 0.296 m, gaps 0.8 mm; 7.98 m across unrotated,
    /// so it fits the paper's 8 m grid); spiders keep the width given (default the scaled
    /// 0.40 m = 0.082 m).
    EltMini {
        #[cfg_attr(feature = "serde", serde(default = "elt_mini_spider_width"))]
        /// Spider width, m.
        spider_width_m: f64,
        #[cfg_attr(feature = "serde", serde(default))]
        /// Rotation of the pupil, degrees counter-clockwise.
        rotation_deg: f64,
        #[cfg_attr(feature = "serde", serde(default = "default_supersample"))]
        /// Sub-samples per pixel side for the transmission.
        supersample: usize,
    },
    /// A user transmission map on the pupil grid (`nL·P` square, values in `[0, 1]`), from an
    /// `.npy` file the caller reads ([`PupilShape::with_map`]); no petals.
    Mask {
        /// Path of the `.npy` map, as written in the experiment file.
        file: String,
        /// The map, set by the caller that read `file` (never serialised).
        #[cfg_attr(feature = "serde", serde(skip))]
        map: Option<std::sync::Arc<Array2<f64>>>,
        /// A digest of the file's bytes, set with the map, so that a changed file is a new job.
        #[cfg_attr(feature = "serde", serde(default))]
        digest: String,
    },
}

#[cfg(feature = "serde")]
fn vlt_spider_width() -> f64 {
    VLT_SPIDER_WIDTH_M
}
#[cfg(feature = "serde")]
fn elt_spider_width() -> f64 {
    ELT_SPIDER_WIDTH_M
}
#[cfg(feature = "serde")]
fn elt_mini_spider_width() -> f64 {
    ELT_SPIDER_WIDTH_M * ELT_MINI_SCALE
}
/// Sub-samples per pixel side of the shapes other than the circle: 16 resolves the VLT's 40 mm
/// spiders (1.2 px at 8 m / 240 px) to ±1.7 mm.
pub const DEFAULT_SUPERSAMPLE: usize = 16;
#[cfg(feature = "serde")]
fn default_supersample() -> usize {
    DEFAULT_SUPERSAMPLE
}
/// Largest supersampling.
pub const MAX_SUPERSAMPLE: usize = 64;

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
            PupilShape::Vlt {
                spider_width_m,
                rotation_deg,
                ..
            } => write!(
                f,
                "VLT UT, spiders {spider_width_m} m, rotated {rotation_deg}°"
            ),
            PupilShape::Elt {
                spider_width_m,
                rotation_deg,
                ..
            } => write!(
                f,
                "ELT, spiders {spider_width_m} m, rotated {rotation_deg}°"
            ),
            PupilShape::EltMini {
                spider_width_m,
                rotation_deg,
                ..
            } => write!(
                f,
                "ELT-mini (8 m), spiders {spider_width_m} m, rotated {rotation_deg}°"
            ),
            PupilShape::Mask { file, .. } => write!(f, "mask {file}"),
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
            PupilShape::Vlt {
                spider_width_m,
                rotation_deg,
                supersample,
            }
            | PupilShape::Elt {
                spider_width_m,
                rotation_deg,
                supersample,
            }
            | PupilShape::EltMini {
                spider_width_m,
                rotation_deg,
                supersample,
            } => {
                let max_w = self.nominal_diameter_m() / 4.0;
                require(
                    spider_width_m.is_finite() && (0.0..max_w).contains(&spider_width_m),
                    "spider_width_m",
                    || format!("must be in [0, {max_w}) m, got {spider_width_m}"),
                )?;
                require(rotation_deg.is_finite(), "rotation_deg", || {
                    format!("must be finite, got {rotation_deg}")
                })?;
                require(
                    (1..=MAX_SUPERSAMPLE).contains(&supersample),
                    "supersample",
                    || format!("must be in 1..={MAX_SUPERSAMPLE}, got {supersample}"),
                )
            }
            PupilShape::Mask { ref map, .. } => {
                let Some(m) = map else {
                    return Err(ParamError {
                        field: "file",
                        message: "the mask file was not read".into(),
                    });
                };
                if let Some(((r, c), v)) = m.indexed_iter().find(|(_, v)| !(0.0..=1.0).contains(*v))
                {
                    return Err(ParamError {
                        field: "file",
                        message: format!("transmission {v} at [row {r}, col {c}] is not in [0, 1]"),
                    });
                }
                require(m.nrows() == m.ncols(), "file", || {
                    format!("the mask is {}×{}, not square", m.nrows(), m.ncols())
                })
            }
        }
    }

    /// The shape with the map of a [`PupilShape::Mask`] and the digest of its file (other shapes
    /// are returned unchanged).
    pub fn with_map(self, map: Array2<f64>, digest: String) -> Self {
        match self {
            PupilShape::Mask { file, .. } => PupilShape::Mask {
                file,
                map: Some(std::sync::Arc::new(map)),
                digest,
            },
            other => other,
        }
    }

    /// Side of the map of a [`PupilShape::Mask`] in pixels (other shapes: any grid).
    pub fn map_side(&self) -> Option<usize> {
        match self {
            PupilShape::Mask { map: Some(m), .. } => Some(m.nrows()),
            _ => None,
        }
    }

    /// Smallest grid extent that holds the whole pupil, m (the circle spans any grid: 0).
    pub fn outer_diameter_m(&self) -> f64 {
        self.aperture().map_or(0.0, |a| a.extent_m())
    }

    /// The central obstruction's diameter as a fraction of a grid of `extent_m` (the ε of OOPAO's
    /// radius rule for DM actuators): the circle's own, the VLT's 1.116 m, the ELT's hexagonal
    /// hole across its flats; 0 for a mask.
    pub fn obstruction_fraction(&self, extent_m: f64) -> f64 {
        match self {
            PupilShape::Circle { obstruction } => *obstruction,
            PupilShape::Mask { .. } => 0.0,
            PupilShape::Vlt { .. } => VLT_OBSTRUCTION_M / extent_m,
            PupilShape::Elt { .. } => super::elt::ELT_HOLE_M / extent_m,
            PupilShape::EltMini { .. } => super::elt::ELT_HOLE_M * ELT_MINI_SCALE / extent_m,
        }
    }

    /// Largest size scale of the shape, m (bounds the spider width).
    fn nominal_diameter_m(&self) -> f64 {
        match self {
            PupilShape::Circle { .. } | PupilShape::Mask { .. } => 1.0,
            PupilShape::Vlt { .. } => VLT_DIAMETER_M,
            PupilShape::Elt { .. } => ELT_DIAMETER_M,
            PupilShape::EltMini { .. } => ELT_DIAMETER_M * ELT_MINI_SCALE,
        }
    }

    /// The shape in metres, for the shapes drawn from a geometry (not the circle).
    pub fn aperture(&self) -> Option<Box<dyn Aperture>> {
        match *self {
            PupilShape::Circle { .. } | PupilShape::Mask { .. } => None,
            PupilShape::Vlt {
                spider_width_m,
                rotation_deg,
                ..
            } => Some(Box::new(VltPupil::new(spider_width_m, rotation_deg))),
            PupilShape::Elt {
                spider_width_m,
                rotation_deg,
                supersample,
            } => Some(Box::new(EltPupil::new(
                1.0,
                spider_width_m,
                rotation_deg,
                supersample > 1,
            ))),
            PupilShape::EltMini {
                spider_width_m,
                rotation_deg,
                supersample,
            } => Some(Box::new(EltPupil::new(
                ELT_MINI_SCALE,
                spider_width_m,
                rotation_deg,
                supersample > 1,
            ))),
        }
    }

    /// Width of the spiders of a shape rasterised binary (supersample 1), m; `None` for a shape
    /// without spiders or with a grey (supersampled) transmission.
    pub fn binary_spider_width_m(&self) -> Option<f64> {
        match *self {
            PupilShape::Vlt { spider_width_m, .. }
            | PupilShape::Elt { spider_width_m, .. }
            | PupilShape::EltMini { spider_width_m, .. }
                if self.supersample() == 1 && spider_width_m > 0.0 =>
            {
                Some(spider_width_m)
            }
            _ => None,
        }
    }

    fn supersample(&self) -> usize {
        match *self {
            PupilShape::Circle { .. } | PupilShape::Mask { .. } => 1,
            PupilShape::Vlt { supersample, .. }
            | PupilShape::Elt { supersample, .. }
            | PupilShape::EltMini { supersample, .. } => supersample,
        }
    }

    /// Transmission on an `n_px × n_px` grid spanning `extent_m` (the circle spans the grid; a
    /// mask is its map, which must be `n_px` square: [`PupilShape::map_side`]).
    pub fn transmission(&self, n_px: usize, extent_m: f64) -> Array2<f64> {
        match (self, self.aperture()) {
            (&PupilShape::Circle { obstruction }, _) => circular_pupil(n_px, obstruction),
            (PupilShape::Mask { map: Some(m), .. }, _) => {
                assert_eq!(m.nrows(), n_px, "mask size checked by the caller");
                (**m).clone()
            }
            (_, Some(a)) => rasterise(&*a, n_px, extent_m, self.supersample()),
            (_, None) => unreachable!("every shape but the circle has an aperture"),
        }
    }

    /// Number of petals (pupil fragments between spiders); 0 for pupils without spiders.
    pub fn n_petals(&self) -> usize {
        self.aperture().map_or(0, |a| a.n_sectors())
    }

    /// The petal (sector between spiders) of every pixel centre, when the pupil has more than
    /// one; pixels are labelled whether lit or not (weight them by the transmission).
    pub fn sectors(&self, n_px: usize, extent_m: f64) -> Option<PupilSectors> {
        let a = self.aperture()?;
        let dx = extent_m / n_px as f64;
        let at = |k: usize| (k as f64 + 0.5) * dx - extent_m / 2.0;
        Some(PupilSectors {
            n_sectors: a.n_sectors(),
            label: Array2::from_shape_fn((n_px, n_px), |(i, j)| a.sector_at(at(j), at(i))),
        })
    }
}

/// The petal label of every pupil pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct PupilSectors {
    /// Number of petals.
    pub n_sectors: usize,
    /// Petal of each pixel (row = y).
    pub label: Array2<usize>,
}
