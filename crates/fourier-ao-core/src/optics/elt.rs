//! ELT-like segmented pupil (HCIPy's `make_elt_aperture`, from the ESO E-ELT Construction
//! Proposal; reference `pupils-and-dm.md` §1.3): 798 regular hexagonal segments of 1.45 m corner
//! to corner (vertices at 0°, 60°, …) with 4 mm gaps on a hexagonal lattice of pitch
//! `1.45·√3/2 + 0.004` m, a hexagonal central hole 9.4136 m flat to flat, an outer hexagon of
//! 0.99·39.14634 m, and six spiders from the centre at 30° + 60°·i. Every length scales with
//! `scale` ("ELT-mini": the same pupil at 8 m, `scale = 8 / 39.14634`).

use super::aperture::{Aperture, Rotation, Spider};

/// Segment size, corner to corner, m.
pub const ELT_SEGMENT_M: f64 = 1.45;
/// Gap between neighbouring segments, m.
pub const ELT_GAP_M: f64 = 0.004;
/// Central hole, flat to flat, m.
pub const ELT_HOLE_M: f64 = 9.4136;
/// Diameter bounding the segment centres, m.
pub const ELT_DIAMETER_M: f64 = 39.14634;
/// Default spider width, m (HCIPy; COMPASS uses 0.51 m, the literature "about 50 cm").
pub const ELT_SPIDER_WIDTH_M: f64 = 0.40;
/// Rings of lattice sites searched for segments.
const ELT_RINGS: i32 = 17;

/// Lattice pitch (centre to centre of neighbouring segments), m at scale 1: 1.259737 m.
pub fn elt_lattice_pitch_m() -> f64 {
    ELT_SEGMENT_M * 3f64.sqrt() / 2.0 + ELT_GAP_M
}

/// Index of lattice site `(q, r)` in the segment table (`None` beyond the rings).
fn site_index(q: i32, r: i32) -> Option<usize> {
    let side = 2 * ELT_RINGS + 1;
    (q.abs() <= ELT_RINGS && r.abs() <= ELT_RINGS)
        .then(|| ((q + ELT_RINGS) * side + r + ELT_RINGS) as usize)
}

/// Centre of lattice site `(q, r)` for the lattice pitch `c`, m.
fn site_centre(q: i32, r: i32, c: f64) -> (f64, f64) {
    let (q, r) = (q as f64, r as f64);
    ((q + r) * c * 3f64.sqrt() / 2.0, (r - q) * c / 2.0)
}

/// A segmented ELT-like pupil.
#[derive(Debug, Clone)]
pub struct EltPupil {
    /// Lattice pitch `c`, m.
    pitch_m: f64,
    /// Segment flat-to-flat width `c − gap`, m.
    flat_m: f64,
    /// Six semi-infinite spiders from the centre at 30° + 60°·i.
    spiders: [Spider; 6],
    rotation: Rotation,
    /// Whether lattice site `(q, r)` (axial coordinates, centre `((q+r)·c·√3/2, (r−q)·c/2)`)
    /// holds a segment, at `[(q + R)·(2R + 1) + r + R]` for `|q|, |r| ≤ R` rings.
    segments: Vec<bool>,
    /// Sub-sampled rendering: gaps as their area fraction of each cell (they are far below a
    /// pupil pixel); otherwise the segment hexagons sampled exactly (binary mode).
    gap_as_fill: bool,
}

impl EltPupil {
    /// The ELT pupil scaled by `scale`, its spiders `spider_width_m` wide and rotated by `rotation_deg`; `gap_as_fill` renders the segment gaps as area fractions.
    pub fn new(scale: f64, spider_width_m: f64, rotation_deg: f64, gap_as_fill: bool) -> Self {
        let c = elt_lattice_pitch_m() * scale;
        let hole_half = ELT_HOLE_M * scale / 2.0;
        let outer_half = 0.99 * ELT_DIAMETER_M * scale / 2.0;
        let (c30, s30) = (30f64.to_radians().cos(), 0.5);
        let side = 2 * ELT_RINGS as usize + 1;
        let mut segments = vec![false; side * side];
        for q in -ELT_RINGS..=ELT_RINGS {
            for r in -ELT_RINGS..=ELT_RINGS {
                if q.abs().max(r.abs()).max((q + r).abs()) > ELT_RINGS {
                    continue;
                }
                let (x, y) = site_centre(q, r, c);
                let in_hole = [0f64, 60.0, 120.0].iter().all(|t| {
                    let t = t.to_radians();
                    (x * t.cos() + y * t.sin()).abs() <= hole_half
                });
                let inside = y.abs() < outer_half
                    && (x * c30 + y * s30).abs() < outer_half
                    && (x * c30 - y * s30).abs() < outer_half;
                if inside && !in_hole {
                    segments[site_index(q, r).expect("within the rings")] = true;
                }
            }
        }
        let spider = |i: usize| {
            Spider::ray(
                (0.0, 0.0),
                (30.0 + 60.0 * i as f64).to_radians(),
                spider_width_m,
            )
        };
        Self {
            pitch_m: c,
            flat_m: c - ELT_GAP_M * scale,
            spiders: std::array::from_fn(spider),
            rotation: Rotation::degrees(rotation_deg),
            segments,
            gap_as_fill,
        }
    }

    /// Number of segments.
    pub fn n_segments(&self) -> usize {
        self.segments.iter().filter(|&&s| s).count()
    }

    /// Whether site `(q, r)` holds a segment.
    fn has(&self, q: i32, r: i32) -> bool {
        site_index(q, r).is_some_and(|k| self.segments[k])
    }

    /// Lattice pitch, m.
    pub fn pitch_m(&self) -> f64 {
        self.pitch_m
    }

    /// Centre of lattice site `(q, r)`, m.
    fn centre(&self, q: i32, r: i32) -> (f64, f64) {
        site_centre(q, r, self.pitch_m)
    }

    /// The lattice site nearest to a point (cube rounding of the axial coordinates: the Voronoi
    /// cell of a hexagonal lattice is the hexagon of the segment's orientation) and the offset
    /// from its centre.
    fn nearest_site(&self, x: f64, y: f64) -> ((i32, i32), (f64, f64)) {
        let a = 2.0 * x / (self.pitch_m * 3f64.sqrt());
        let b = 2.0 * y / self.pitch_m;
        let (qf, rf) = ((a - b) / 2.0, (a + b) / 2.0);
        let sf = -qf - rf;
        let (mut q, mut r, s) = (qf.round(), rf.round(), sf.round());
        let (dq, dr, ds) = ((q - qf).abs(), (r - rf).abs(), (s - sf).abs());
        if dq > dr && dq > ds {
            q = -r - s;
        } else if dr > ds {
            r = -q - s;
        }
        let site = (q as i32, r as i32);
        let (cx, cy) = self.centre(site.0, site.1);
        (site, (x - cx, y - cy))
    }
}

impl Aperture for EltPupil {
    fn transmission_at(&self, x: f64, y: f64) -> f64 {
        let (x, y) = self.rotation.unrotate(x, y);
        let (site, (dx, dy)) = self.nearest_site(x, y);
        if !self.has(site.0, site.1) || self.spiders.iter().any(|s| s.covers(x, y)) {
            return 0.0;
        }
        if self.gap_as_fill {
            (self.flat_m / self.pitch_m).powi(2)
        } else {
            // Flats face ±30°, ±90°, ±150°.
            let c30 = 30f64.to_radians().cos();
            let h = dy
                .abs()
                .max((dx * c30 + dy * 0.5).abs())
                .max((dx * c30 - dy * 0.5).abs());
            if h <= self.flat_m / 2.0 { 1.0 } else { 0.0 }
        }
    }

    fn sector_at(&self, x: f64, y: f64) -> usize {
        let (x, y) = self.rotation.unrotate(x, y);
        let a = y.atan2(x).to_degrees() - 30.0;
        (a.rem_euclid(360.0) / 60.0).floor() as usize % 6
    }

    fn n_sectors(&self) -> usize {
        6
    }

    fn uniform_near(&self, x: f64, y: f64, radius_m: f64) -> bool {
        // Within the inradius of a cell, every point lies in the cell of the nearest site or of
        // one of its six neighbours: uniform when these are all segments or all empty (the gaps
        // are spread over the cells), and no spider is near.
        if !self.gap_as_fill || radius_m >= self.pitch_m / 2.0 {
            return false;
        }
        let (x, y) = self.rotation.unrotate(x, y);
        let ((q, r), _) = self.nearest_site(x, y);
        let here = self.has(q, r);
        let same = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, -1), (-1, 1)]
            .iter()
            .all(|(dq, dr)| self.has(q + dq, r + dr) == here);
        same && (!here || self.spiders.iter().all(|s| s.clear_of(x, y, radius_m)))
    }

    fn extent_m(&self) -> f64 {
        let r = self.flat_m / 3f64.sqrt(); // vertex radius of a segment
        let mut half: f64 = 0.0;
        let sites =
            (-ELT_RINGS..=ELT_RINGS).flat_map(|q| (-ELT_RINGS..=ELT_RINGS).map(move |r| (q, r)));
        for (q, rr) in sites.filter(|&(q, r)| self.has(q, r)) {
            let (x0, y0) = self.centre(q, rr);
            for k in 0..6 {
                let t = (60.0 * k as f64).to_radians();
                let (x, y) = self.rotation.rotate(x0 + r * t.cos(), y0 + r * t.sin());
                half = half.max(x.abs()).max(y.abs());
            }
        }
        2.0 * half
    }
}
