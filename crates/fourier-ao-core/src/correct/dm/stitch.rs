//! Per-petal piston control of a petalled lattice mirror (reference `non-cartesian-dm.md` §6.4):
//! a sensor behind the spiders barely sees a petal's piston and the FTR phase carries none, so
//! left to the integrator the pistons drift. Here each increment's six petal pistons are set by
//! continuity across the seams instead: at the midpoint `m` of every seam pair, the surface seen
//! from one petal must meet the surface seen from the other,
//! `min_o Σ_m (S_p(m) + o_p V_p(m) − S_q(m) − o_q V_q(m))²` (zero-mean `o`), where `S_p(m)` is
//! the increment's surface from petal `p`'s influence functions and `v_p` the commands of a unit
//! piston on petal `p` (its own projection of the petal's indicator, surface `V_p ≈ 1`).

use super::Petals;
use super::lattice::LatticeDm;
use ndarray::Array2;

const N: usize = Petals::N;

/// One side of a seam at a pair's midpoint: `(command, influence)` of the side's actuators.
type Side = Vec<(usize, f64)>;

/// The seam geometry and the petal piston modes of a mirror.
pub(crate) struct PetalStitch {
    /// Per seam pair: the two petals and the two sides at the midpoint.
    seams: Vec<((usize, usize), Side, Side)>,
    /// `v_p`, the commands of a unit piston on each petal.
    modes: Vec<Vec<f64>>,
    /// `V_p(m)` of each seam side, from `modes`.
    unit: Vec<(f64, f64)>,
}

impl PetalStitch {
    /// The stitching of `dm`; `project` turns a pupil-grid map into commands (the corrector's
    /// own projection), used once per petal for its piston mode.
    pub fn new(dm: &LatticeDm, project: &mut dyn FnMut(&Array2<f64>) -> Vec<f64>) -> Option<Self> {
        let petals = dm.petals?;
        let pairs = dm.seam_pairs();
        if pairs.is_empty() {
            return None;
        }
        let cut = dm.cut_radius_m();
        let mut near: Vec<Vec<usize>> = vec![Vec::new(); dm.n_actuators()];
        for (a, b) in dm.neighbours(cut) {
            near[a].push(b);
            near[b].push(a);
        }
        let side = |m: (f64, f64), petal: usize, around: &[usize]| -> Side {
            let mut v: Vec<(usize, f64)> = Vec::new();
            for &k in around {
                let (x, y) = dm.positions_m[k];
                let r = (m.0 - x).hypot(m.1 - y);
                if dm.petal[k] == petal && r <= cut {
                    v.push((dm.dof[k], super::influence(r / dm.pitch_m, dm.coupling)));
                }
            }
            v
        };
        let seams: Vec<_> = pairs
            .iter()
            .map(|&(i, j)| {
                let (a, b) = (dm.positions_m[i], dm.positions_m[j]);
                let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
                let mut around: Vec<usize> = near[i].iter().chain(&near[j]).copied().collect();
                around.extend([i, j]);
                around.sort_unstable();
                around.dedup();
                let (p, q) = (dm.petal[i], dm.petal[j]);
                ((p, q), side(m, p, &around), side(m, q, &around))
            })
            .collect();
        let n = dm.pupil_side();
        let px = |k: usize| dm.pixel_centre_m(k);
        let modes: Vec<Vec<f64>> = (0..N)
            .map(|p| {
                let map = Array2::from_shape_fn((n, n), |(i, j)| {
                    f64::from(u8::from(petals.petal_at(px(j), px(i)) == p))
                });
                project(&map)
            })
            .collect();
        let at = |s: &Side, a: &[f64]| s.iter().map(|&(d, w)| a[d] * w).sum::<f64>();
        let unit = seams
            .iter()
            .map(|((p, q), sp, sq)| (at(sp, &modes[*p]), at(sq, &modes[*q])))
            .collect();
        Some(Self { seams, modes, unit })
    }

    /// Sets the six petal pistons of the increment `a` (commands) by continuity.
    pub fn apply(&self, a: &mut [f64]) {
        let at = |s: &Side| s.iter().map(|&(d, w)| a[d] * w).sum::<f64>();
        // Normal equations plus 11ᵀ for the zero-mean constraint.
        let mut l = [[1.0; N]; N];
        let mut b = [0.0; N];
        for (((p, q), sp, sq), &(vp, vq)) in self.seams.iter().zip(&self.unit) {
            let c = at(sp) - at(sq);
            let (p, q) = (*p, *q);
            l[p][p] += vp * vp;
            l[q][q] += vq * vq;
            l[p][q] -= vp * vq;
            l[q][p] -= vp * vq;
            b[p] -= vp * c;
            b[q] += vq * c;
        }
        let o = solve_small(l, b);
        for (mode, o) in self.modes.iter().zip(o) {
            for (x, v) in a.iter_mut().zip(mode) {
                *x += o * v;
            }
        }
    }
}

/// Gaussian elimination with partial pivoting of a small dense system.
fn solve_small(mut m: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for c in 0..N {
        let p = (c..N)
            .max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))
            .unwrap_or(c);
        m.swap(c, p);
        b.swap(c, p);
        if m[c][c] == 0.0 {
            continue;
        }
        let pivot = m[c];
        for r in c + 1..N {
            let f = m[r][c] / pivot[c];
            for (x, p) in m[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for c in (0..N).rev() {
        let s: f64 = (c + 1..N).map(|k| m[c][k] * x[k]).sum();
        x[c] = if m[c][c] == 0.0 {
            0.0
        } else {
            (b[c] - s) / m[c][c]
        };
    }
    x
}
