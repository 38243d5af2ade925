//! A lattice mirror in the loop: the projections of a phase estimate onto actuators that do not
//! sit on the FTR's Cartesian grid (reference `non-cartesian-dm.md` §2), each a sparse problem
//! factored once (faer's sparse Cholesky) and solved per frame:
//!
//! - **least squares** (P1): `min ‖W^{½}(φ − Σ aᵢ IFᵢ)‖²` over the pupil pixels; on a petalled
//!   mirror no influence function crosses a seam, so the normal matrix is block-diagonal: one
//!   fit per petal;
//! - **deconvolution** (P3, collocation, the lattice analogue of the Fried DM's `Φ̂/Hd`): the
//!   mirror passes through the estimate at the actuators, `Σⱼ IFⱼ(xᵢ) aⱼ = φ(xᵢ)` (in the
//!   least-squares sense when seam actuators are slaved);
//! - **sampling** (P2, the cheap baseline): `aᵢ = φ(xᵢ)/Hd(0)`.
//!
//! `φ(xᵢ)` is the estimate on the pupil grid interpolated bilinearly at the actuator, or, in the
//! loop ([`LatticeCorrector::with_spectrum`]), the reconstructor's spectrum interpolated at the
//! actuator directly ([`SpectrumSampler`]).

use super::lattice::LatticeDm;
use super::sampler::SpectrumSampler;
use super::stitch::PetalStitch;
use super::{Corrector, DmProjection, DmSurface, Estimate};
use crate::param::{ParamError, require};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use ndarray::Array2;
use std::collections::BTreeMap;

/// A symmetric positive-definite sparse system factored once.
struct SparseSpd {
    llt: faer::sparse::linalg::solvers::Llt<usize, f64>,
    rhs: Mat<f64>,
}

impl SparseSpd {
    /// Factors the upper triangle `entries` (`(i, j) → v`, `i ≤ j`) plus `ε·mean(diag)·I`.
    fn new(
        n: usize,
        mut entries: BTreeMap<(usize, usize), f64>,
        eps: f64,
    ) -> Result<Self, ParamError> {
        let mean_diag = (0..n)
            .map(|i| entries.get(&(i, i)).copied().unwrap_or(0.0))
            .sum::<f64>()
            / n.max(1) as f64;
        for i in 0..n {
            *entries.entry((i, i)).or_default() += eps * mean_diag;
        }
        let triplets: Vec<Triplet<usize, usize, f64>> = entries
            .iter()
            .map(|(&(i, j), &v)| Triplet::new(i, j, v))
            .collect();
        let err = |why: String| ParamError {
            field: "coupling",
            message: why,
        };
        let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| err(format!("the projection's matrix: {e:?}")))?;
        let llt = m.sp_cholesky(Side::Upper).map_err(|e| {
            err(format!(
                "the projection's matrix is not positive definite: {e:?}"
            ))
        })?;
        Ok(Self {
            llt,
            rhs: Mat::zeros(n, 1),
        })
    }

    /// Solves in place.
    fn solve(&mut self, v: &mut [f64]) {
        for (i, x) in v.iter().enumerate() {
            self.rhs[(i, 0)] = *x;
        }
        self.llt.solve_in_place(self.rhs.as_mut());
        for (i, x) in v.iter_mut().enumerate() {
            *x = self.rhs[(i, 0)];
        }
    }
}

/// `⟨W IF_a, IF_b⟩` over the overlap of two patches.
fn overlap_product(dm: &LatticeDm, w: &[f64], a: usize, b: usize) -> f64 {
    let n = dm.pupil_side();
    let (pa, pb) = (&dm.patches[a], &dm.patches[b]);
    let r0 = pa.row0.max(pb.row0);
    let r1 = (pa.row0 + pa.rows()).min(pb.row0 + pb.rows());
    let c0 = pa.col0.max(pb.col0);
    let c1 = (pa.col0 + pa.cols).min(pb.col0 + pb.cols);
    let mut s = 0.0;
    for r in r0..r1.max(r0) {
        let ra = &pa.values[(r - pa.row0) * pa.cols..];
        let rb = &pb.values[(r - pb.row0) * pb.cols..];
        let wr = &w[r * n..];
        for c in c0..c1.max(c0) {
            s += wr[c] * ra[c - pa.col0] * rb[c - pb.col0];
        }
    }
    s
}

/// Adds `v` at `(i, j)` of an upper triangle (entry `(min, max)`).
fn add_upper(m: &mut BTreeMap<(usize, usize), f64>, i: usize, j: usize, v: f64) {
    if v != 0.0 {
        *m.entry((i.min(j), i.max(j))).or_default() += v;
    }
}

/// The projection's per-frame state.
enum Solver {
    /// Least squares on the pupil pixels weighted by the transmission.
    LeastSquares {
        spd: SparseSpd,
        weight: Array2<f64>,
        weighted: Array2<f64>,
    },
    /// Collocation with one command per actuator: `G a = φ(x)`, `G_ij = IF_j(x_i)` symmetric
    /// positive definite (a Gaussian kernel on the lattice), factored itself.
    CollocationSquare { spd: SparseSpd },
    /// Collocation with slaved actuators (or a `G` that is not positive definite): the least
    /// squares `Bᵀ B a = Bᵀ φ(x)`, `B` the actuator-to-command influence rows.
    Collocation {
        spd: SparseSpd,
        rows: Vec<Vec<(usize, f64)>>,
    },
    /// `a = φ(x)/Hd(0)`, averaged over the actuators of a command (`per_dof` of them).
    Sampling { flat_gain: f64, per_dof: Vec<f64> },
}

/// A lattice mirror as the loop's corrector.
pub struct LatticeCorrector {
    surface: DmSurface<LatticeDm>,
    solver: Solver,
    samples: Vec<f64>,
    increment: Vec<f64>,
    /// Per-petal piston control (`None` when not asked, or without petals).
    stitch: Option<PetalStitch>,
    /// Collocation and sampling in the loop: the phase at the actuators from the spectrum.
    sampler: Option<SpectrumSampler>,
}

impl LatticeCorrector {
    /// The corrector of `dm` projecting by `projection` (least squares weighted by `pupil`).
    pub fn new(
        dm: LatticeDm,
        pupil: &Array2<f64>,
        projection: DmProjection,
        stitch_petals: bool,
    ) -> Result<Self, ParamError> {
        require(pupil.nrows() == dm.pupil_side(), "pupil", || {
            format!(
                "{} px, the mirror's grid {}",
                pupil.nrows(),
                dm.pupil_side()
            )
        })?;
        let solver = match projection {
            DmProjection::LeastSquares => least_squares(&dm, pupil)?,
            DmProjection::Deconvolution => collocation(&dm)?,
            DmProjection::Sampling => {
                let mut per_dof = vec![0.0; dm.n_dof];
                for &d in &dm.dof {
                    per_dof[d] += 1.0;
                }
                Solver::Sampling {
                    flat_gain: dm.flat_gain(),
                    per_dof,
                }
            }
            other => {
                return Err(ParamError {
                    field: "projection",
                    message: format!("{other:?} is not defined on a non-Cartesian layout"),
                });
            }
        };
        let mut c = Self {
            samples: vec![0.0; dm.n_actuators()],
            increment: vec![0.0; dm.n_dof],
            stitch: None,
            sampler: None,
            surface: DmSurface::new(dm),
            solver,
        };
        if stitch_petals {
            let dm = c.surface.dm.clone();
            c.stitch = PetalStitch::new(&dm, &mut |map| c.project(map).to_vec());
        }
        Ok(c)
    }

    /// Collocation and sampling read the reconstructor's phase at the actuators from its
    /// spectrum (grid `grid_n`, window `window`, lenslet pitch `pitch_m`, lenslet array side
    /// `extent_m`) instead of the pupil-grid phase; least squares needs the pupil grid.
    pub fn with_spectrum(
        mut self,
        grid_n: usize,
        window: usize,
        pitch_m: f64,
        extent_m: f64,
    ) -> Self {
        if !matches!(self.solver, Solver::LeastSquares { .. }) {
            let dm = &self.surface.dm;
            self.sampler = Some(SpectrumSampler::new(
                grid_n,
                window,
                pitch_m,
                extent_m,
                &dm.positions_m,
            ));
        }
        self
    }

    /// The mirror.
    pub fn dm(&self) -> &LatticeDm {
        &self.surface.dm
    }

    /// The commands of a pupil-grid estimate `opd_m` into the increment.
    pub fn project(&mut self, opd_m: &Array2<f64>) -> &[f64] {
        if !matches!(self.solver, Solver::LeastSquares { .. }) {
            sample_at_actuators(&self.surface.dm, opd_m, &mut self.samples);
        }
        self.solve(opd_m)
    }

    /// The commands of the phase at the actuators in `samples` (collocation and sampling),
    /// or of the pupil-grid estimate (least squares).
    fn solve(&mut self, opd_m: &Array2<f64>) -> &[f64] {
        let dm = &self.surface.dm;
        match &mut self.solver {
            Solver::LeastSquares {
                spd,
                weight,
                weighted,
            } => {
                ndarray::Zip::from(&mut *weighted)
                    .and(opd_m)
                    .and(&*weight)
                    .for_each(|o, &x, &w| *o = x * w);
                dm.adjoint(weighted, &mut self.increment);
                spd.solve(&mut self.increment);
            }
            Solver::CollocationSquare { spd } => {
                self.increment.copy_from_slice(&self.samples);
                spd.solve(&mut self.increment);
            }
            Solver::Collocation { spd, rows } => {
                self.increment.fill(0.0);
                for (row, &s) in rows.iter().zip(&self.samples) {
                    for &(d, b) in row {
                        self.increment[d] += b * s;
                    }
                }
                spd.solve(&mut self.increment);
            }
            Solver::Sampling { flat_gain, per_dof } => {
                self.increment.fill(0.0);
                for (&d, &s) in dm.dof.iter().zip(&self.samples) {
                    self.increment[d] += s / *flat_gain;
                }
                for (a, n) in self.increment.iter_mut().zip(per_dof.iter()) {
                    *a /= n;
                }
            }
        }
        if let Some(s) = &self.stitch {
            s.apply(&mut self.increment);
        }
        &self.increment
    }
}

/// The estimate at each actuator, bilinear on the pupil grid (clamped at its edge).
fn sample_at_actuators(dm: &LatticeDm, opd_m: &Array2<f64>, out: &mut [f64]) {
    let n = dm.pupil_side();
    let px = dm.pixel_m();
    let half = n as f64 * px / 2.0;
    let coord = |c: f64| ((c + half) / px - 0.5).clamp(0.0, (n - 1) as f64);
    for (o, &(x, y)) in out.iter_mut().zip(&dm.positions_m) {
        let (u, v) = (coord(x), coord(y));
        let (j, i) = (
            (u.floor() as usize).min(n - 2),
            (v.floor() as usize).min(n - 2),
        );
        let (fu, fv) = (u - j as f64, v - i as f64);
        *o = (1.0 - fv) * ((1.0 - fu) * opd_m[[i, j]] + fu * opd_m[[i, j + 1]])
            + fv * ((1.0 - fu) * opd_m[[i + 1, j]] + fu * opd_m[[i + 1, j + 1]]);
    }
}

/// The least-squares projection: `N = Sᵀ AᵀWA S` over the overlapping patches.
fn least_squares(dm: &LatticeDm, pupil: &Array2<f64>) -> Result<Solver, ParamError> {
    let w = pupil.as_slice().expect("standard layout");
    let mut m = BTreeMap::new();
    for k in 0..dm.n_actuators() {
        let d = dm.dof[k];
        add_upper(&mut m, d, d, overlap_product(dm, w, k, k));
    }
    for (a, b) in dm.neighbours(2.0 * dm.cut_radius_m()) {
        let v = overlap_product(dm, w, a, b);
        let (da, db) = (dm.dof[a], dm.dof[b]);
        // Off-diagonal pairs enter N twice (a, b and b, a); a slaved pair is on the diagonal.
        if da == db {
            add_upper(&mut m, da, da, 2.0 * v);
        } else {
            add_upper(&mut m, da, db, v);
        }
    }
    Ok(Solver::LeastSquares {
        spd: SparseSpd::new(dm.n_dof, m, 1e-6)?,
        weight: pupil.clone(),
        weighted: Array2::zeros(pupil.dim()),
    })
}

/// The collocation projection: `G` itself where every actuator has its own command and `G` is
/// positive definite (its factor has a quarter of the neighbours of `BᵀB`'s: a frame's solve
/// costs about half); otherwise `B_{i,d} = Σ_{j: dof j = d} IF_j(x_i)`, `K = BᵀB`.
fn collocation(dm: &LatticeDm) -> Result<Solver, ParamError> {
    if dm.n_dof == dm.n_actuators()
        && let Ok(spd) = SparseSpd::new(dm.n_dof, collocation_matrix(dm), 0.0)
    {
        return Ok(Solver::CollocationSquare { spd });
    }
    let mut rows: Vec<BTreeMap<usize, f64>> = (0..dm.n_actuators())
        .map(|k| BTreeMap::from([(dm.dof[k], 1.0)]))
        .collect();
    for (i, j) in dm.neighbours(dm.cut_radius_m()) {
        let (xi, yi) = dm.positions_m[i];
        let (xj, yj) = dm.positions_m[j];
        *rows[i].entry(dm.dof[j]).or_default() += dm.influence_at(j, xi, yi);
        *rows[j].entry(dm.dof[i]).or_default() += dm.influence_at(i, xj, yj);
    }
    let rows: Vec<Vec<(usize, f64)>> = rows
        .into_iter()
        .map(|r| r.into_iter().filter(|&(_, v)| v != 0.0).collect())
        .collect();
    let mut m = BTreeMap::new();
    for r in &rows {
        for (x, &(d, u)) in r.iter().enumerate() {
            for &(e, v) in &r[x..] {
                add_upper(&mut m, d, e, u * v);
            }
        }
    }
    Ok(Solver::Collocation {
        spd: SparseSpd::new(dm.n_dof, m, 1e-9)?,
        rows,
    })
}

/// The upper triangle of `G_ij = IF_j(x_i)` (symmetric: one radial influence per actuator,
/// cut at one radius, zero across a seam from either side).
fn collocation_matrix(dm: &LatticeDm) -> BTreeMap<(usize, usize), f64> {
    let mut g: BTreeMap<(usize, usize), f64> = (0..dm.n_actuators())
        .map(|k| {
            let (x, y) = dm.positions_m[k];
            ((k, k), dm.influence_at(k, x, y))
        })
        .collect();
    for (i, j) in dm.neighbours(dm.cut_radius_m()) {
        let (xi, yi) = dm.positions_m[i];
        add_upper(&mut g, i, j, dm.influence_at(j, xi, yi));
    }
    g
}

impl Corrector for LatticeCorrector {
    fn n_commands(&self) -> usize {
        self.increment.len()
    }

    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64] {
        if let Some(s) = &mut self.sampler {
            let scale = estimate.opd_per_rad_m();
            let spectrum = estimate.reconstructor().spectrum();
            if !spectrum.is_empty() {
                s.sample(spectrum, scale, &mut self.samples);
                return self.solve(&Array2::zeros((0, 0)));
            }
        }
        let opd = estimate.pupil_opd_m();
        self.project(opd)
    }

    fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        self.surface.residual(commands, turbulence_m, residual_m);
    }
}
