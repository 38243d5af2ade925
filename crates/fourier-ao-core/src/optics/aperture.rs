//! The primitives every pupil is drawn with: an [`Aperture`] (transmission and petal label at a
//! point in metres), the [`Spider`] arm, the [`Rotation`] of a pupil, and the rasterisation of an
//! aperture onto the pupil pixel grid (`[row = y][col = x]`, pixel centres at
//! `(j + ½)·L/n_px − L/2`). No telescope lives here: each one (VLT, ELT, …) is its own file built
//! on these, and [`super::pupil::PupilShape`] chooses among them.

use ndarray::Array2;

/// A pupil described in metres about its centre (x right, y up the rows).
pub trait Aperture {
    /// Transmission at a point, in `[0, 1]`.
    fn transmission_at(&self, x_m: f64, y_m: f64) -> f64;
    /// The pupil fragment (petal) between spiders the point belongs to, `0..n_sectors()`.
    fn sector_at(&self, x_m: f64, y_m: f64) -> usize;
    /// Number of petals the spiders split the pupil into.
    fn n_sectors(&self) -> usize;
    /// Side of the smallest centred square holding every lit point, m.
    fn extent_m(&self) -> f64;
    /// True when the transmission is the same everywhere within `radius_m` of the point (then a
    /// pixel there needs no sub-samples); `false` is always safe.
    fn uniform_near(&self, _x_m: f64, _y_m: f64, _radius_m: f64) -> bool {
        false
    }
}

/// A spider arm: the rectangle `{p : 0 ≤ (p − s)·u ≤ |e − s|, |(p − s) × u| ≤ w/2}` (HCIPy
/// `make_spider`).
#[derive(Debug, Clone, Copy)]
pub struct Spider {
    /// Start point, m.
    pub start: (f64, f64),
    /// Unit direction from start to end.
    pub direction: (f64, f64),
    /// Length, m.
    pub length_m: f64,
    /// Half of the arm's width, m.
    pub half_width_m: f64,
}

/// A rotation of the pupil by an angle: points are taken back to the shape's own frame.
#[derive(Debug, Clone, Copy)]
pub struct Rotation {
    cos: f64,
    sin: f64,
}

impl Rotation {
    /// A rotation by `angle_deg` degrees, counter-clockwise.
    pub fn degrees(angle_deg: f64) -> Self {
        let t = angle_deg.to_radians();
        Self {
            cos: t.cos(),
            sin: t.sin(),
        }
    }

    /// A point of the rotated pupil in the shape's unrotated frame.
    pub fn unrotate(&self, x: f64, y: f64) -> (f64, f64) {
        (self.cos * x + self.sin * y, -self.sin * x + self.cos * y)
    }

    /// A point of the unrotated shape where the rotated pupil has it.
    pub fn rotate(&self, x: f64, y: f64) -> (f64, f64) {
        (self.cos * x - self.sin * y, self.sin * x + self.cos * y)
    }
}

impl Spider {
    /// A semi-infinite spider from `start` at `angle_rad` (HCIPy `make_spider_infinite`).
    pub fn ray(start: (f64, f64), angle_rad: f64, width_m: f64) -> Self {
        Self {
            start,
            direction: (angle_rad.cos(), angle_rad.sin()),
            length_m: f64::INFINITY,
            half_width_m: width_m / 2.0,
        }
    }

    /// The arm from `start` to `end` (m), `width_m` wide.
    pub fn new(start: (f64, f64), end: (f64, f64), width_m: f64) -> Self {
        let (dx, dy) = (end.0 - start.0, end.1 - start.1);
        let length_m = dx.hypot(dy);
        Self {
            start,
            direction: (dx / length_m, dy / length_m),
            length_m,
            half_width_m: width_m / 2.0,
        }
    }

    /// `u × (p − s)`: positive to the left of the arm (counter-clockwise), negative to its right.
    pub fn side(&self, x: f64, y: f64) -> f64 {
        let (px, py) = (x - self.start.0, y - self.start.1);
        let (ux, uy) = self.direction;
        ux * py - uy * px
    }

    /// No point within `radius_m` of `(x, y)` is on the spider.
    pub fn clear_of(&self, x: f64, y: f64, radius_m: f64) -> bool {
        let (px, py) = (x - self.start.0, y - self.start.1);
        let (ux, uy) = self.direction;
        let along = px * ux + py * uy;
        (ux * py - uy * px).abs() > self.half_width_m + radius_m
            || along < -radius_m
            || along > self.length_m + radius_m
    }

    /// Whether the point `(x, y)` (m) lies in the arm.
    pub fn covers(&self, x: f64, y: f64) -> bool {
        let (px, py) = (x - self.start.0, y - self.start.1);
        let (ux, uy) = self.direction;
        let along = px * ux + py * uy;
        (0.0..=self.length_m).contains(&along) && (ux * py - uy * px).abs() <= self.half_width_m
    }
}

/// Mean transmission of `os × os` points per pixel (`os = 1`: the pixel centre) of an aperture on
/// an `n_px` grid spanning `extent_m`: `T[i][j] = (1/os²) Σ_{a,b} A(x_j + ((b+½)/os − ½)Δx, …)`.
/// A pixel over which the aperture is uniform ([`Aperture::uniform_near`]) takes its centre's
/// value, which is what its sub-samples would all give.
pub fn rasterise(a: &dyn Aperture, n_px: usize, extent_m: f64, os: usize) -> Array2<f64> {
    let dx = extent_m / n_px as f64;
    let sub = |k: usize, s: usize| (k as f64 + (s as f64 + 0.5) / os as f64) * dx - extent_m / 2.0;
    let centre = |k: usize| (k as f64 + 0.5) * dx - extent_m / 2.0;
    let half_diagonal = dx * std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (os * os) as f64;
    Array2::from_shape_fn((n_px, n_px), |(i, j)| {
        if os > 1 && a.uniform_near(centre(j), centre(i), half_diagonal) {
            return a.transmission_at(centre(j), centre(i));
        }
        let mut t = 0.0;
        for sa in 0..os {
            for sb in 0..os {
                t += a.transmission_at(sub(j, sb), sub(i, sa));
            }
        }
        t * norm
    })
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
