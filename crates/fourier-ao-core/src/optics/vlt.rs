//! VLT Unit Telescope pupil (UT1–3; SPHERE is on UT3): an 8.000 m disc with a 1.116 m central
//! obstruction and four 40 mm spiders that do not cross the centre (ESO VLT-SPE-AES-11310-0006,
//! as transcribed by HCIPy's `make_vlt_aperture`; reference `pupils-and-dm.md` §1.2). Each spider
//! centre line passes 0.4045 m from the centre; the two arms leaving one start point are 101°
//! apart. Lengths in metres about the pupil centre, angles counter-clockwise from +x.

use super::aperture::{Aperture, Rotation, Spider};

/// Pupil diameter (set by M2), m.
pub const VLT_DIAMETER_M: f64 = 8.0;
/// Central obstruction diameter, m.
pub const VLT_OBSTRUCTION_M: f64 = 1.116;
/// Full width of a spider, m (HCIPy PR #87: beams of 39 and 40 mm).
pub const VLT_SPIDER_WIDTH_M: f64 = 0.040;
/// Distance of each spider's centre line from the pupil centre, m.
pub const VLT_SPIDER_OFFSET_M: f64 = 0.4045;
/// Radius of the spiders' outer end points (beyond the pupil edge), m.
const VLT_SPIDER_END_M: f64 = 4.2197;
/// Angle between the two arms leaving one start point, degrees.
const VLT_ARM_PAIR_DEG: f64 = 101.0;

/// The VLT UT pupil rotated by `rotation_deg` (the spiders' orientation on the WFS is free).
#[derive(Debug, Clone)]
pub struct VltPupil {
    spiders: [Spider; 4],
    rotation: Rotation,
}

/// Radius of the spiders' start points: `0.4045 / cos(45° − (101° − 90°)/2)` = 0.52424 m.
pub fn vlt_spider_start_radius_m() -> f64 {
    let half_excess = (VLT_ARM_PAIR_DEG - 90.0) / 2.0;
    VLT_SPIDER_OFFSET_M / (45.0 - half_excess).to_radians().cos()
}

impl VltPupil {
    /// The VLT UT pupil, its spiders `spider_width_m` wide and rotated by `rotation_deg`.
    pub fn new(spider_width_m: f64, rotation_deg: f64) -> Self {
        let r_s = vlt_spider_start_radius_m();
        let c = r_s * std::f64::consts::FRAC_1_SQRT_2;
        let (b, a) = ((c, c), (-c, -c));
        let e = VLT_SPIDER_END_M;
        // Counter-clockwise order of the arms: −5.5°, 95.5°, 174.5°, 275.5°.
        let spiders = [
            Spider::new(b, (e, 0.0), spider_width_m),
            Spider::new(b, (0.0, e), spider_width_m),
            Spider::new(a, (-e, 0.0), spider_width_m),
            Spider::new(a, (0.0, -e), spider_width_m),
        ];
        Self {
            spiders,
            rotation: Rotation::degrees(rotation_deg),
        }
    }

    /// The four arms' directions, degrees in `[0, 360)`, before the rotation.
    pub fn arm_angles_deg(&self) -> [f64; 4] {
        self.spiders.map(|s| {
            s.direction
                .1
                .atan2(s.direction.0)
                .to_degrees()
                .rem_euclid(360.0)
        })
    }
}

impl Aperture for VltPupil {
    fn transmission_at(&self, x: f64, y: f64) -> f64 {
        let (x, y) = self.rotation.unrotate(x, y);
        let r2 = x * x + y * y;
        let lit = r2 <= (VLT_DIAMETER_M / 2.0).powi(2)
            && r2 >= (VLT_OBSTRUCTION_M / 2.0).powi(2)
            && !self.spiders.iter().any(|s| s.covers(x, y));
        if lit { 1.0 } else { 0.0 }
    }

    fn sector_at(&self, x: f64, y: f64) -> usize {
        let (x, y) = self.rotation.unrotate(x, y);
        // Sector k lies left of arm k and right of arm k + 1 (the arms do not meet at the centre).
        (0..4)
            .find(|&k| {
                self.spiders[k].side(x, y) >= 0.0 && self.spiders[(k + 1) % 4].side(x, y) <= 0.0
            })
            .unwrap_or_else(|| {
                // Inside the obstruction, where the half-planes overlap: the nearest by angle.
                let a = y.atan2(x).to_degrees().rem_euclid(360.0);
                let arms = self.arm_angles_deg();
                (0..4)
                    .find(|&k| {
                        let (lo, hi) = (arms[k], arms[(k + 1) % 4]);
                        if lo < hi {
                            a >= lo && a < hi
                        } else {
                            a >= lo || a < hi
                        }
                    })
                    .unwrap_or(0)
            })
    }

    fn n_sectors(&self) -> usize {
        4
    }

    fn extent_m(&self) -> f64 {
        VLT_DIAMETER_M
    }

    fn uniform_near(&self, x: f64, y: f64, radius_m: f64) -> bool {
        let (x, y) = self.rotation.unrotate(x, y);
        let r = x.hypot(y);
        (r - VLT_DIAMETER_M / 2.0).abs() > radius_m
            && (r - VLT_OBSTRUCTION_M / 2.0).abs() > radius_m
            && self.spiders.iter().all(|s| s.clear_of(x, y, radius_m))
    }
}
