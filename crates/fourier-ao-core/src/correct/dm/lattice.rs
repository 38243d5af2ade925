//! A mirror whose actuators sit anywhere (reference `non-cartesian-dm.md`): a triangular lattice,
//! the M4-like petalled lattice or user positions ([`ActuatorLayout`]), Gaussian influence
//! functions `IF(r) = c^{(r/p)²}` with the coupling `c` held at one nearest-neighbour pitch `p`
//! (so at equal density a triangular lattice's σ is 1.0746× the square one's, §6.5), each cut at
//! 10⁻⁴ of its peak and, on a petalled mirror, trimmed at the petal seams (the petals are separate
//! shells: no influence function crosses a seam). The commands are one per degree of freedom:
//! an actuator, or a slaved pair facing each other across a seam (OOPAO's M4 slaving).

use super::Mirror;
use super::layout::{ActuatorLayout, Petals};
use crate::param::{ParamError, require};
use ndarray::Array2;

/// Influence functions are cut where they fall below this fraction of their peak.
pub const IF_CUT: f64 = 1e-4;

/// How a lattice mirror is built from its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeSpec {
    /// Where the actuators sit.
    pub layout: ActuatorLayout,
    /// Influence at one pitch, in (0, 1).
    pub coupling: f64,
    /// An actuator is kept when a lit pupil pixel lies within this many pitches (COMPASS's
    /// `margin_out`); actuators behind the obstruction and far outside the rim are dropped.
    pub margin_pitches: f64,
    /// Slave each seam actuator to its mirror image across the seam (one command for both).
    pub slave_seams: bool,
}

/// One influence function sampled on the pupil grid: a dense patch.
#[derive(Debug, Clone)]
pub(crate) struct Patch {
    pub row0: usize,
    pub col0: usize,
    pub cols: usize,
    pub values: Vec<f64>,
}

impl Patch {
    /// Rows of the patch (the least-squares projection's overlaps need it).
    #[cfg(feature = "mvm")]
    pub fn rows(&self) -> usize {
        self.values.len() / self.cols.max(1)
    }
}

/// A mirror with actuators at given positions.
#[derive(Debug, Clone)]
pub struct LatticeDm {
    /// Actuator centres, m about the pupil centre.
    pub positions_m: Vec<(f64, f64)>,
    /// Petal of each actuator (0 on a mirror without petals).
    pub petal: Vec<usize>,
    /// The petals, when the layout has them.
    pub petals: Option<Petals>,
    /// Command (degree of freedom) of each actuator.
    pub dof: Vec<usize>,
    /// Number of commands.
    pub n_dof: usize,
    /// Nearest-neighbour pitch, m.
    pub pitch_m: f64,
    /// Influence at one pitch.
    pub coupling: f64,
    n_px: usize,
    pixel_m: f64,
    pub(crate) patches: Vec<Patch>,
}

impl LatticeDm {
    /// The actuators `spec` keeps over the pupil transmission `pupil` (`n_px²`, spanning
    /// `extent_m`): its parameters checked, then those within `margin_pitches` of a lit pixel.
    pub fn select(
        spec: &LatticeSpec,
        pupil: &Array2<f64>,
        extent_m: f64,
    ) -> Result<Vec<(f64, f64)>, ParamError> {
        super::check_coupling(spec.coupling)?;
        spec.layout.validate()?;
        let m = spec.margin_pitches;
        require(m >= 0.0 && m.is_finite(), "margin_pitches", || {
            format!("must be ≥ 0, got {m}")
        })?;
        let pixel_m = extent_m / pupil.nrows() as f64;
        let reach = (m * spec.layout.pitch_m()).max(0.5 * pixel_m);
        let half = extent_m / 2.0;
        let candidates = spec
            .layout
            .candidates(half * std::f64::consts::SQRT_2 + reach);
        let kept: Vec<(f64, f64)> = candidates
            .into_iter()
            .filter(|&(x, y)| near_lit(pupil, pixel_m, half, x, y, reach))
            .collect();
        require(!kept.is_empty(), "layout", || {
            format!("no actuator lies within {m} pitches of the pupil")
        })?;
        Ok(kept)
    }

    /// The mirror of `spec` over the pupil transmission `pupil` (`n_px²`, spanning `extent_m`).
    pub fn new(spec: &LatticeSpec, pupil: &Array2<f64>, extent_m: f64) -> Result<Self, ParamError> {
        let positions_m = Self::select(spec, pupil, extent_m)?;
        let n_px = pupil.nrows();
        let pixel_m = extent_m / n_px as f64;
        let p = spec.layout.pitch_m();
        let petals = spec.layout.petals();
        let petal: Vec<usize> = positions_m
            .iter()
            .map(|&(x, y)| petals.map_or(0, |q| q.petal_at(x, y)))
            .collect();
        let (dof, n_dof) = commands_of(spec, &positions_m);
        let mut dm = Self {
            positions_m,
            petal,
            petals,
            dof,
            n_dof,
            pitch_m: p,
            coupling: spec.coupling,
            n_px,
            pixel_m,
            patches: Vec::new(),
        };
        dm.patches = (0..dm.positions_m.len()).map(|k| dm.patch(k)).collect();
        Ok(dm)
    }

    /// The actuators and commands the mirror of `spec` would have, without forming its
    /// influence functions (for tables).
    pub fn counts(
        spec: &LatticeSpec,
        pupil: &Array2<f64>,
        extent_m: f64,
    ) -> Result<(usize, usize), ParamError> {
        let positions_m = Self::select(spec, pupil, extent_m)?;
        Ok((positions_m.len(), commands_of(spec, &positions_m).1))
    }

    /// Number of actuators.
    pub fn n_actuators(&self) -> usize {
        self.positions_m.len()
    }

    /// Radius where an influence function is cut, m.
    pub fn cut_radius_m(&self) -> f64 {
        self.pitch_m * ((1.0 / IF_CUT).ln() / (1.0 / self.coupling).ln()).sqrt()
    }

    /// Influence of actuator `k` at a point (0 beyond the cut and across a seam).
    pub fn influence_at(&self, k: usize, x: f64, y: f64) -> f64 {
        let (ax, ay) = self.positions_m[k];
        let r = (x - ax).hypot(y - ay);
        let across = self
            .petals
            .is_some_and(|q| q.petal_at(x, y) != self.petal[k]);
        if r > self.cut_radius_m() || across {
            0.0
        } else {
            super::influence(r / self.pitch_m, self.coupling)
        }
    }

    /// Centre of pupil pixel `j` along one axis, m.
    pub fn pixel_centre_m(&self, j: usize) -> f64 {
        (j as f64 + 0.5) * self.pixel_m - self.n_px as f64 * self.pixel_m / 2.0
    }

    /// Side of the pupil grid.
    pub fn pupil_side(&self) -> usize {
        self.n_px
    }

    /// Pixel size, m.
    pub fn pixel_m(&self) -> f64 {
        self.pixel_m
    }

    fn patch(&self, k: usize) -> Patch {
        let (x, y) = self.positions_m[k];
        let r = self.cut_radius_m();
        let span = |c: f64| {
            let lo = ((c - r) / self.pixel_m + self.n_px as f64 / 2.0 - 0.5)
                .ceil()
                .max(0.0);
            let hi = ((c + r) / self.pixel_m + self.n_px as f64 / 2.0 - 0.5).floor();
            let hi = hi.min(self.n_px as f64 - 1.0);
            (lo as usize, (hi + 1.0).max(lo) as usize)
        };
        let (c0, c1) = span(x);
        let (r0, r1) = span(y);
        let mut values = Vec::with_capacity((c1 - c0) * (r1 - r0));
        for i in r0..r1 {
            for j in c0..c1 {
                values.push(self.influence_at(k, self.pixel_centre_m(j), self.pixel_centre_m(i)));
            }
        }
        Patch {
            row0: r0,
            col0: c0,
            cols: c1 - c0,
            values,
        }
    }

    /// `Σ_k a_dof(k) IF_k` added to `out` (metres on the pupil grid).
    pub fn add_surface(&self, commands: &[f64], out: &mut Array2<f64>) {
        let n = self.n_px;
        let o = out.as_slice_mut().expect("standard layout");
        // Each pixel's sum over the actuators in their order; the rows vectorised (AVX2 where
        // the CPU has it, the same products and sums).
        crate::simd::avx2(
            #[inline(always)]
            || {
                for (p, &d) in self.patches.iter().zip(&self.dof) {
                    let a = commands[d];
                    if a == 0.0 {
                        continue;
                    }
                    for (r, vals) in p.values.chunks(p.cols.max(1)).enumerate() {
                        let row = &mut o[(p.row0 + r) * n + p.col0..][..p.cols];
                        for (o, v) in row.iter_mut().zip(vals) {
                            *o += a * v;
                        }
                    }
                }
            },
        );
    }

    /// The adjoint of [`LatticeDm::add_surface`]: `g_d = Σ_{k: dof(k) = d} ⟨IF_k, v⟩`.
    pub fn adjoint(&self, v: &Array2<f64>, g: &mut [f64]) {
        let n = self.n_px;
        let s = v.as_slice().expect("standard layout");
        g.fill(0.0);
        for (p, &d) in self.patches.iter().zip(&self.dof) {
            let mut t = 0.0;
            for (r, vals) in p.values.chunks(p.cols.max(1)).enumerate() {
                let row = &s[(p.row0 + r) * n + p.col0..][..p.cols];
                t += row.iter().zip(vals).map(|(a, b)| a * b).sum::<f64>();
            }
            g[d] += t;
        }
    }

    /// Pairs of actuators closer than `radius_m` (i < j), by a bucket grid.
    pub fn neighbours(&self, radius_m: f64) -> Vec<(usize, usize)> {
        let cell = radius_m.max(1e-12);
        let key = |(x, y): (f64, f64)| ((x / cell).floor() as i64, (y / cell).floor() as i64);
        let mut buckets: std::collections::BTreeMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, &p) in self.positions_m.iter().enumerate() {
            buckets.entry(key(p)).or_default().push(k);
        }
        let mut out = Vec::new();
        for (k, &p) in self.positions_m.iter().enumerate() {
            let (bx, by) = key(p);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &j in buckets.get(&(bx + dx, by + dy)).into_iter().flatten() {
                        let q = self.positions_m[j];
                        if j > k && (p.0 - q.0).hypot(p.1 - q.1) <= radius_m {
                            out.push((k, j));
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The flat-command gain `Hd(0) = max_k Σ_j IF_j(x_k)` (the full lattice sum of an interior
    /// actuator; 3.0133 on a triangular lattice at c = 0.3, reference §3).
    pub fn flat_gain(&self) -> f64 {
        let mut sum = vec![1.0; self.n_actuators()];
        for (i, j) in self.neighbours(self.cut_radius_m()) {
            let (x, y) = self.positions_m[j];
            let v = self.influence_at(i, x, y);
            sum[i] += v;
            sum[j] += v;
        }
        sum.into_iter().fold(0.0, f64::max)
    }

    /// The seam pairs of a petalled mirror ([`seam_pairs`]; none without petals).
    pub fn seam_pairs(&self) -> Vec<(usize, usize)> {
        self.petals.map_or(Vec::new(), |q| {
            seam_pairs(&self.positions_m, &q, self.pitch_m)
        })
    }

    /// Which actuators belong to each petal (one group without petals).
    pub fn petal_groups(&self) -> Vec<Vec<usize>> {
        let n = self.petals.map_or(1, |_| Petals::N);
        let mut g = vec![Vec::new(); n];
        for (k, &p) in self.petal.iter().enumerate() {
            g[p].push(k);
        }
        g
    }
}

/// True when a lit pixel of `pupil` lies within `reach` of `(x, y)`.
fn near_lit(pupil: &Array2<f64>, pixel: f64, half: f64, x: f64, y: f64, reach: f64) -> bool {
    let n = pupil.nrows() as f64;
    let idx = |c: f64| (c + half) / pixel - 0.5;
    let lo = |c: f64| (idx(c) - reach / pixel).ceil().max(0.0) as usize;
    let hi = |c: f64| ((idx(c) + reach / pixel).floor().min(n - 1.0) + 1.0).max(0.0) as usize;
    for i in lo(y)..hi(y) {
        let yi = (i as f64 + 0.5) * pixel - half;
        for j in lo(x)..hi(x) {
            let xj = (j as f64 + 0.5) * pixel - half;
            if pupil[[i, j]] > 0.0 && (xj - x).hypot(yi - y) <= reach {
                return true;
            }
        }
    }
    false
}

/// The actuators facing each other across a seam: each one within 0.75 pitch of a seam whose
/// mirror image across it is an actuator too, as mutual pairs `(i, j)`, `i < j`.
pub fn seam_pairs(pos: &[(f64, f64)], petals: &Petals, p: f64) -> Vec<(usize, usize)> {
    let mut partner = vec![None; pos.len()];
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by(|&a, &b| pos[a].0.total_cmp(&pos[b].0));
    for (k, &(x, y)) in pos.iter().enumerate() {
        let (d, seam) = petals.seam_distance(x, y);
        if d > 0.75 * p || x.hypot(y) < p {
            continue;
        }
        let (mx, my) = petals.mirror(x, y, seam);
        let start = order.partition_point(|&j| pos[j].0 < mx - 0.05 * p);
        partner[k] = order[start..]
            .iter()
            .take_while(|&&j| pos[j].0 <= mx + 0.05 * p)
            .copied()
            .find(|&j| j != k && (pos[j].1 - my).abs() <= 0.05 * p);
    }
    (0..pos.len())
        .filter_map(|k| {
            let j = partner[k]?;
            (k < j && partner[j] == Some(k)).then_some((k, j))
        })
        .collect()
}

/// The command of each actuator and their number: one each, or one per slaved seam pair.
fn commands_of(spec: &LatticeSpec, positions_m: &[(f64, f64)]) -> (Vec<usize>, usize) {
    match (spec.layout.petals(), spec.slave_seams) {
        (Some(q), true) => slave_pairs(positions_m, &q, spec.layout.pitch_m()),
        _ => ((0..positions_m.len()).collect(), positions_m.len()),
    }
}

/// OOPAO's slaving: the two actuators of each seam pair share one command. Returns the command
/// of each actuator and their number.
fn slave_pairs(pos: &[(f64, f64)], petals: &Petals, p: f64) -> (Vec<usize>, usize) {
    let mut partner: Vec<Option<usize>> = vec![None; pos.len()];
    for (i, j) in seam_pairs(pos, petals, p) {
        partner[j] = Some(i);
    }
    let mut dof = vec![usize::MAX; pos.len()];
    let mut n = 0;
    for k in 0..pos.len() {
        if let Some(i) = partner[k] {
            dof[k] = dof[i];
        } else {
            dof[k] = n;
            n += 1;
        }
    }
    (dof, n)
}

impl Mirror for LatticeDm {
    fn n_commands(&self) -> usize {
        self.n_dof
    }

    fn driven(&self) -> Vec<usize> {
        (0..self.n_dof).collect()
    }

    fn pupil_px(&self) -> usize {
        self.n_px
    }

    fn make_scratch(&self) -> Array2<f64> {
        Array2::zeros((0, 0))
    }

    fn surface_m(&self, commands: &[f64], _: &mut Array2<f64>, out: &mut Array2<f64>) {
        out.fill(0.0);
        self.add_surface(commands, out);
    }
}
