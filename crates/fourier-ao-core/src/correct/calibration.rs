//! The calibrated matrix–vector reconstructor real systems run (reference `pupils-and-dm.md` §3.6;
//! OOMAO `calibration`, OOPAO `InteractionMatrix` + `CalibrationVault`): the interaction matrix
//! `D` measured by push–pull of every valid actuator on a noise-free sensor,
//! `D_j = (s(+δ IF_j) − s(−δ IF_j))/2δ` (push–pull cancels the sensor's even-order
//! non-linearity), inverted by a truncated SVD, `M = V Σ⁻¹ Uᵀ` over the kept modes, and applied
//! to each frame's slopes as one dense product: the increment `Δa = M s`.
//!
//! Sign: the sensor sees the OPD `+Σ aᵢ IFᵢ` during calibration, so `D` is the response to the
//! mirror's own shape; in the loop it sees `turbulence − Σ aᵢ IFᵢ` and `a ← a + g M s` drives the
//! residual to zero (the same convention as every other corrector here).

use super::dm::{Dm, DmSurface, Mirror};
use super::{Corrector, Estimate};
use crate::param::{ParamError, require};
use crate::random::SimRng;
use crate::reconstruct::mvm::truncated_pseudo_inverse;
use crate::wfs::{Slopes, WaveFrontSensor};
use faer::{Accum, Mat, Par};
use ndarray::Array2;
use rand::SeedableRng;

/// Which singular values of `D` the inversion keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SvdTruncation {
    /// Keep `σ > ratio · σ_max` (OOMAO `threshold`; the SPHERE-like setup: 1/30).
    MinRatio(f64),
    /// Drop the `n` smallest (OOPAO `nTrunc`, OOMAO `nThresholded`).
    Drop(usize),
}

impl SvdTruncation {
    /// The rule's own range for a matrix of `modes` singular values: a ratio in [0, 1), fewer
    /// modes dropped than there are.
    pub fn check(&self, modes: usize) -> Result<(), ParamError> {
        match *self {
            SvdTruncation::MinRatio(r) => require((0.0..1.0).contains(&r), "svd_threshold", || {
                format!("must be in [0, 1), got {r}")
            }),
            SvdTruncation::Drop(n) => require(n < modes, "svd_drop", || {
                format!("drops {n} of {modes} modes")
            }),
        }
    }
}

/// A measured interaction matrix: `2 N_s × N_a`, rows the x then y slopes of the valid lenslets
/// (row-major lenslet order), columns the valid actuators (row-major), radians per metre of
/// command.
#[derive(Debug, Clone)]
pub struct InteractionMatrix {
    /// The matrix, rad of slope per metre of command.
    pub matrix: Mat<f64>,
    /// Lenslet index `m·nL + q` of each slope row (x and y share them).
    pub lenslets: Vec<usize>,
    /// Actuator index `k·(nL+1) + l` of each column.
    pub actuators: Vec<usize>,
}

impl InteractionMatrix {
    /// Push–pull of each valid actuator of `dm` by `stroke_m` on `sensor`, which must be
    /// noise-free (the caller builds it so; a noisy sensor gives a noisy matrix).
    pub fn push_pull(
        sensor: &mut dyn WaveFrontSensor,
        dm: &dyn Mirror,
        stroke_m: f64,
    ) -> Result<Self, ParamError> {
        require(stroke_m > 0.0 && stroke_m.is_finite(), "stroke_m", || {
            format!("must be > 0, got {stroke_m}")
        })?;
        let g = sensor.geometry();
        let nl = g.n_lenslets;
        require(
            dm.pupil_px() == nl * g.samples_per_lenslet,
            "n_lenslets",
            || {
                format!(
                    "the DM's pupil grid has {} pixels per side, the sensor {}",
                    dm.pupil_px(),
                    nl * g.samples_per_lenslet
                )
            },
        )?;
        let (lenslets, actuators) = indices(dm, &g.valid);
        let ns = lenslets.len();
        let mut matrix = Mat::<f64>::zeros(2 * ns, actuators.len());
        let mut commands = vec![0.0; dm.n_commands()];
        let mut scratch = dm.make_scratch();
        let mut opd = Array2::<f64>::zeros((dm.pupil_px(), dm.pupil_px()));
        let (mut push, mut pull) = (Slopes::zeros(nl), Slopes::zeros(nl));
        // The sensor is noise-free: the generator is never drawn from in a meaningful way.
        let mut rng = SimRng::seed_from_u64(0);
        for (j, &a) in actuators.iter().enumerate() {
            commands[a] = stroke_m;
            dm.surface_m(&commands, &mut scratch, &mut opd);
            sensor.measure(&opd, &mut rng, &mut push);
            opd.mapv_inplace(|v| -v);
            sensor.measure(&opd, &mut rng, &mut pull);
            commands[a] = 0.0;
            let (px, py) = push.as_slices();
            let (qx, qy) = pull.as_slices();
            for (i, &k) in lenslets.iter().enumerate() {
                matrix[(i, j)] = (px[k] - qx[k]) / (2.0 * stroke_m);
                matrix[(ns + i, j)] = (py[k] - qy[k]) / (2.0 * stroke_m);
            }
        }
        Ok(Self {
            matrix,
            lenslets,
            actuators,
        })
    }

    /// A matrix measured earlier (read from a cache) for `dm` and a sensor of valid lenslets
    /// `valid`: an error unless it is `2 N_s × N_a` and finite, so that a matrix of another
    /// geometry or a damaged one is never used.
    pub fn from_matrix(
        matrix: Mat<f64>,
        dm: &dyn Mirror,
        valid: &Array2<bool>,
    ) -> Result<Self, ParamError> {
        let (lenslets, actuators) = indices(dm, valid);
        let want = (2 * lenslets.len(), actuators.len());
        let got = (matrix.nrows(), matrix.ncols());
        require(got == want, "interaction_matrix", || {
            format!("shape {got:?}, expected {want:?}")
        })?;
        let finite = (0..got.1).all(|j| (0..got.0).all(|i| matrix[(i, j)].is_finite()));
        require(finite, "interaction_matrix", || "non-finite entries".into())?;
        Ok(Self {
            matrix,
            lenslets,
            actuators,
        })
    }
}

/// The valid lenslets of `valid` (`m·nL + q`) and the driven commands of `dm` (for the Fried
/// DM, actuator `k·(nL+1) + l`), ascending: the rows and columns of an interaction matrix.
fn indices(dm: &dyn Mirror, valid: &Array2<bool>) -> (Vec<usize>, Vec<usize>) {
    let nl = valid.nrows();
    (
        (0..nl * nl).filter(|&k| valid[[k / nl, k % nl]]).collect(),
        dm.driven(),
    )
}

/// The command matrix `M` (`N_a × 2N_s`) of a truncated SVD of `D`, with the singular values.
#[derive(Debug, Clone)]
pub struct CommandMatrix {
    /// The matrix, metres of command per rad of slope.
    pub matrix: Mat<f64>,
    /// Lenslet index `m·nL + q` of each slope column (x then y share them).
    pub lenslets: Vec<usize>,
    /// Actuator index of each row, row-major on the DM's side.
    pub actuators: Vec<usize>,
    /// Singular values of `D`, descending.
    pub singular_values: Vec<f64>,
    /// How many of them the inversion kept.
    pub kept: usize,
}

impl CommandMatrix {
    /// `M = V Σ⁻¹ Uᵀ` over the singular values `truncation` keeps (the SVD pseudo-inverse the
    /// slope-model MVM uses, [`truncated_pseudo_inverse`]).
    pub fn truncated_svd(
        d: &InteractionMatrix,
        truncation: SvdTruncation,
    ) -> Result<Self, ParamError> {
        let modes = d.matrix.nrows().min(d.matrix.ncols());
        truncation.check(modes)?;
        let keep = |j: usize, s: f64, smax: f64| match truncation {
            SvdTruncation::MinRatio(r) => s > r * smax,
            SvdTruncation::Drop(n) => j + n < modes,
        };
        let (matrix, sigma) =
            truncated_pseudo_inverse(&d.matrix, keep).map_err(|e| ParamError {
                field: "svd",
                message: format!("the SVD of the interaction matrix failed: {e}"),
            })?;
        let smax = sigma.first().copied().unwrap_or(0.0);
        let kept = (0..sigma.len())
            .filter(|&j| keep(j, sigma[j], smax))
            .count();
        require(kept > 0 && smax > 0.0, "svd_threshold", || {
            "keeps no mode of the interaction matrix".into()
        })?;
        Ok(Self {
            matrix,
            lenslets: d.lenslets.clone(),
            actuators: d.actuators.clone(),
            singular_values: sigma,
            kept,
        })
    }
}

/// The calibrated MVM as the loop's corrector: the increment is `M s` of the frame's measured
/// slopes (the reconstructor is not run for it), the residual `turbulence − Σ aᵢ IFᵢ`.
pub struct MvmDmCorrector<M: Mirror = Dm> {
    surface: DmSurface<M>,
    matrix: std::sync::Arc<CommandMatrix>,
    input: Mat<f64>,
    output: Mat<f64>,
    increment: Vec<f64>,
}

impl<M: Mirror> MvmDmCorrector<M> {
    /// The MVM corrector of `dm` with its command matrix (error when their sizes differ).
    pub fn new(dm: M, matrix: std::sync::Arc<CommandMatrix>) -> Result<Self, ParamError> {
        require(
            matrix.matrix.nrows() == matrix.actuators.len()
                && matrix.actuators.iter().all(|&a| a < dm.n_commands()),
            "corrector",
            || "the command matrix does not fit the DM".into(),
        )?;
        Ok(Self {
            input: Mat::zeros(matrix.matrix.ncols(), 1),
            output: Mat::zeros(matrix.matrix.nrows(), 1),
            increment: vec![0.0; dm.n_commands()],
            surface: DmSurface::new(dm),
            matrix,
        })
    }
}

impl<M: Mirror> Corrector for MvmDmCorrector<M> {
    fn n_commands(&self) -> usize {
        self.increment.len()
    }

    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64] {
        let (sx, sy) = estimate.slopes();
        let m = &self.matrix;
        let ns = m.lenslets.len();
        for (i, &k) in m.lenslets.iter().enumerate() {
            self.input[(i, 0)] = sx[k];
            self.input[(ns + i, 0)] = sy[k];
        }
        faer::linalg::matmul::matmul(
            self.output.as_mut(),
            Accum::Replace,
            m.matrix.as_ref(),
            self.input.as_ref(),
            1.0,
            Par::Seq,
        );
        for (j, &a) in m.actuators.iter().enumerate() {
            self.increment[a] = self.output[(j, 0)];
        }
        &self.increment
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
