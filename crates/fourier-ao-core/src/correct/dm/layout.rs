//! Where the actuators of a non-Cartesian mirror sit (reference `non-cartesian-dm.md` §1): a
//! triangular lattice, the ELT M4-like "twinned" lattice of six 60° petals (COMPASS's `hexaM4`
//! rule re-derived: a triangular lattice cut in a 60° sector and repeated, each seam a mirror
//! line), or positions given by the user. Positions are metres about the pupil centre, x right and
//! y up the rows of the pupil grid.

use crate::param::{ParamError, require};
use std::f64::consts::PI;
use std::sync::Arc;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The actuator layout of a lattice mirror.
#[derive(Debug, Clone, PartialEq)]
pub enum ActuatorLayout {
    /// Triangular lattice of nearest neighbour `pitch_m`, an actuator at the centre, one lattice
    /// row along `rotation_deg` (0: rows parallel to the lenslet rows).
    Triangular {
        /// Nearest-neighbour distance, m.
        pitch_m: f64,
        /// Clocking of the rows, degrees counter-clockwise.
        rotation_deg: f64,
    },
    /// Six 60° petals of one triangular lattice mirrored at each seam; seams at
    /// `30° + 60°k + rotation_deg` (the ELT spiders at pupil rotation 0), seam rows `pitch/2` from
    /// the seam, no actuator at the centre (the innermost ring at one pitch).
    M4Like {
        /// Nearest-neighbour distance, m (also across the seams).
        pitch_m: f64,
        /// Rotation of the petals, degrees counter-clockwise.
        rotation_deg: f64,
    },
    /// Positions given by the user (m about the pupil centre); `pitch_m` sets the influence
    /// function's width (the coupling is its value at one pitch).
    Positions {
        /// `(x, y)` of each actuator, m.
        positions_m: Arc<Vec<(f64, f64)>>,
        /// The pitch the coupling refers to, m.
        pitch_m: f64,
    },
}

impl ActuatorLayout {
    /// The nearest-neighbour pitch the coupling refers to, m.
    pub fn pitch_m(&self) -> f64 {
        match self {
            Self::Triangular { pitch_m, .. }
            | Self::M4Like { pitch_m, .. }
            | Self::Positions { pitch_m, .. } => *pitch_m,
        }
    }

    /// Checks the pitch and, for given positions, that they are finite and distinct.
    pub fn validate(&self) -> Result<(), ParamError> {
        let p = self.pitch_m();
        require(p > 0.0 && p.is_finite(), "pitch_m", || {
            format!("must be > 0, got {p}")
        })?;
        if let Self::Positions { positions_m, .. } = self {
            require(!positions_m.is_empty(), "layout.file", || {
                "holds no actuator".into()
            })?;
            if let Some(k) = positions_m
                .iter()
                .position(|(x, y)| !x.is_finite() || !y.is_finite())
            {
                return Err(ParamError {
                    field: "layout.file",
                    message: format!("actuator {k} is not finite: {:?}", positions_m[k]),
                });
            }
            if let Some((a, b)) = first_duplicate(positions_m, 1e-6 * p) {
                return Err(ParamError {
                    field: "layout.file",
                    message: format!("actuators {a} and {b} sit at the same place"),
                });
            }
        }
        Ok(())
    }

    /// The candidate positions within `radius_m` of the centre.
    pub fn candidates(&self, radius_m: f64) -> Vec<(f64, f64)> {
        let within = |&(x, y): &(f64, f64)| x.hypot(y) <= radius_m + 1e-9;
        match *self {
            Self::Triangular {
                pitch_m,
                rotation_deg,
            } => triangular_lattice(pitch_m, rotation_deg, radius_m),
            Self::M4Like {
                pitch_m,
                rotation_deg,
            } => m4_like_lattice(pitch_m, rotation_deg, radius_m),
            Self::Positions {
                ref positions_m, ..
            } => positions_m.iter().copied().filter(within).collect(),
        }
    }

    /// The petals of an M4-like layout.
    pub fn petals(&self) -> Option<Petals> {
        match *self {
            Self::M4Like { rotation_deg, .. } => Some(Petals { rotation_deg }),
            _ => None,
        }
    }
}

/// The first pair of positions closer than `tol` (sorted sweep along x).
fn first_duplicate(p: &[(f64, f64)], tol: f64) -> Option<(usize, usize)> {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].0.total_cmp(&p[b].0));
    for (i, &a) in order.iter().enumerate() {
        for &b in &order[i + 1..] {
            if p[b].0 - p[a].0 > tol {
                break;
            }
            if (p[b].1 - p[a].1).abs() <= tol {
                return Some((a.min(b), a.max(b)));
            }
        }
    }
    None
}

/// `(x, y)` turned by `deg` counter-clockwise.
fn rotate(x: f64, y: f64, deg: f64) -> (f64, f64) {
    let (s, c) = deg.to_radians().sin_cos();
    (c * x - s * y, s * x + c * y)
}

/// Triangular lattice of nearest neighbour `a`, a point at the centre, one row along
/// `rotation_deg`: `a·(i + j/2, j√3/2)` turned, within `radius_m` (reference §4.1: a = 0.2149 m,
/// R = 4 m holds 1261 points).
pub fn triangular_lattice(a: f64, rotation_deg: f64, radius_m: f64) -> Vec<(f64, f64)> {
    let n = (radius_m / a * 2.0 / SQRT3).ceil() as i64 + 2;
    let mut out = Vec::new();
    for j in -n..=n {
        for i in -n..=n {
            let (x, y) = (a * (i as f64 + 0.5 * j as f64), a * SQRT3 / 2.0 * j as f64);
            let (x, y) = rotate(x, y, rotation_deg);
            if x.hypot(y) <= radius_m + 1e-9 {
                out.push((x, y));
            }
        }
    }
    out
}

/// The M4-like twinned lattice (COMPASS `createDoubleHexaPattern`, re-derived): rows along y at
/// spacing `a`, columns `√3a/2` apart starting one pitch from the centre, the sector
/// `|θ| < 30°` kept and repeated at `60°k`, then turned by `rotation_deg`; within `radius_m`.
pub fn m4_like_lattice(a: f64, rotation_deg: f64, radius_m: f64) -> Vec<(f64, f64)> {
    let ny = (radius_m / a).ceil() as i64 + 1;
    let nx = (radius_m / a / SQRT3).ceil() as i64 + 1;
    let mut sector = Vec::new();
    for i in -nx..=nx {
        for j in -ny..=ny {
            let x0 = SQRT3 * a * i as f64 + a;
            let y0 = a * j as f64;
            for (x, y) in [(x0, y0), (x0 + a * SQRT3 / 2.0, y0 + a / 2.0)] {
                if y.atan2(x).abs() < PI / 6.0 && x.hypot(y) <= radius_m + 1e-9 {
                    sector.push((x, y));
                }
            }
        }
    }
    let mut out = Vec::with_capacity(6 * sector.len());
    for k in 0..6 {
        for &(x, y) in &sector {
            let (x, y) = rotate(x, y, 60.0 * k as f64);
            out.push(rotate(x, y, rotation_deg));
        }
    }
    out
}

/// Six 60° petals centred at `60°k + rotation_deg`, seams at `30° + 60°k + rotation_deg`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Petals {
    /// Rotation of the petals, degrees counter-clockwise.
    pub rotation_deg: f64,
}

impl Petals {
    /// Number of petals.
    pub const N: usize = 6;

    /// The petal holding a point, `0..6` (petal k centred at `60°k + rotation`).
    pub fn petal_at(&self, x: f64, y: f64) -> usize {
        let t = y.atan2(x).to_degrees() - self.rotation_deg + 30.0;
        (t.rem_euclid(360.0) / 60.0).floor() as usize % Self::N
    }

    /// Angle of seam `k` (between petals k and k + 1), radians.
    fn seam_rad(&self, k: usize) -> f64 {
        (30.0 + 60.0 * k as f64 + self.rotation_deg).to_radians()
    }

    /// Distance from a point to the nearest seam ray, m, and that seam.
    pub fn seam_distance(&self, x: f64, y: f64) -> (f64, usize) {
        (0..Self::N)
            .map(|k| {
                let (s, c) = self.seam_rad(k).sin_cos();
                let along = x * c + y * s;
                let d = if along > 0.0 {
                    (x * s - y * c).abs()
                } else {
                    x.hypot(y)
                };
                (d, k)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("six seams")
    }

    /// The mirror image of a point across seam `k`.
    pub fn mirror(&self, x: f64, y: f64, k: usize) -> (f64, f64) {
        let (s, c) = (2.0 * self.seam_rad(k)).sin_cos();
        (c * x + s * y, s * x - c * y)
    }
}
