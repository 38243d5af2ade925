//! The deformable mirror and the calibrated MVM from Python: `FriedDm` (the core crate's Fried
//! geometry DM with Gaussian influence functions, the target of
//! `FourierReconstructor.commands`) and `CalibratedMvm` (a truncated-SVD command matrix of the
//! user's own interaction matrix, applied as one dense product).

use crate::arrays::parse_mask;
use crate::arrays::{c_order, float_input, output, value_error};
use faer::{Accum, Mat, Par};
use fourier_ao_core::correct::calibration::{CommandMatrix, InteractionMatrix, SvdTruncation};
use fourier_ao_core::correct::dm::{Dm, DmFit, FitWork, ValidActuators};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// The DM with the buffers of its least-squares fit (built the first time it is used).
pub struct DmState {
    pub dm: Dm,
    /// Pupil transmission the least-squares fit weights by.
    weight: ndarray::Array2<f64>,
    fit: Option<(DmFit, FitWork)>,
    scratch: ndarray::Array2<f64>,
}

impl DmState {
    /// The least-squares commands of a pupil map `opd` (its unit) into `out` (`n_side²`).
    pub fn fit_into(&mut self, opd: &ndarray::Array2<f64>, out: &mut [f64]) -> Result<(), String> {
        if self.fit.is_none() {
            let fit = DmFit::new(&self.dm, &self.weight, 1e-6).map_err(|e| e.to_string())?;
            let work = fit.make_work(&self.dm);
            self.fit = Some((fit, work));
        }
        let (fit, work) = self.fit.as_mut().expect("built above");
        fit.fit_into(&self.dm, opd, &mut self.scratch, work, out);
        Ok(())
    }
}

/// Fried-geometry deformable mirror (actuators on the lenslet corners), Gaussian influence
/// functions IF(r) = coupling^((r/d)²), as OOPAO, OOMAO, COMPASS and HCIPy model it.
///
/// FriedDm(valid, coupling=0.35, pixels_per_lenslet=6, pitch_m=0.2, rule="radius",
///     obstruction=0.0, pupil=None)
///
/// valid: the nL×nL valid-lenslet mask of the reconstructor the DM is driven from.
/// coupling: the influence function at one pitch, in (0, 1) (OOPAO's mechCoupling).
/// rule: which of the (nL+1)² actuators are driven: "radius" (inside nL/2 + 0.75 pitches of the
/// centre and outside obstruction·nL/2 − 0.5, OOPAO's selection) or "corners" (a corner of a
/// valid lenslet, OOMAO's).
/// pupil: the nL·P × nL·P pupil transmission the least-squares fit weights by (default: the
/// pixels of the valid lenslets).
/// Commands are row-major (nL+1)×(nL+1), [row = y][col = x], zero at undriven actuators, in the
/// unit of the phase they came from; the surface is Σ aᵢ IFᵢ on the pupil pixel grid.
#[pyclass(frozen, name = "FriedDm", module = "fourier_ao._fourier_ao")]
pub struct FriedDmPy {
    pub state: Arc<Mutex<DmState>>,
    pub n_side: usize,
    pub n_lenslets: usize,
    pub pixels_per_lenslet: usize,
    valid: ndarray::Array2<bool>,
    coupling: f64,
}

#[pymethods]
impl FriedDmPy {
    #[new]
    #[pyo3(signature = (valid, coupling = 0.35, pixels_per_lenslet = 6, pitch_m = 0.2,
        rule = "radius", obstruction = 0.0, pupil = None))]
    fn new(
        valid: &Bound<'_, PyAny>,
        coupling: f64,
        pixels_per_lenslet: usize,
        pitch_m: f64,
        rule: &str,
        obstruction: f64,
        pupil: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let lenslets = parse_mask(valid)?;
        let nl = lenslets.nrows();
        fourier_ao_core::reconstruct::limits::check_size(nl, 0, pixels_per_lenslet, 0)
            .map_err(|e| value_error(format!("{}: {}", e.field, e.message)))?;
        let rule = match rule {
            "radius" => ValidActuators::Radius { obstruction },
            "corners" => ValidActuators::Corners,
            other => {
                return Err(value_error(format!(
                    "rule: '{other}' is not 'radius' or 'corners'"
                )));
            }
        };
        let dm = Dm::fried(&lenslets, pixels_per_lenslet, pitch_m, coupling, rule)
            .map_err(|e| value_error(format!("{}: {}", e.field, e.message)))?;
        let side = dm.pupil_px();
        let weight = match pupil {
            Some(p) => {
                let a = float_input::<f64>("pupil", p, &[side, side])?;
                let mut buf = Vec::new();
                let v = c_order(&a, &mut buf).to_vec();
                ndarray::Array2::from_shape_vec((side, side), v).expect("side²")
            }
            None => ndarray::Array2::from_shape_fn((side, side), |(i, j)| {
                let p = pixels_per_lenslet;
                if lenslets[[i / p, j / p]] { 1.0 } else { 0.0 }
            }),
        };
        Ok(Self {
            n_side: dm.n_side,
            n_lenslets: nl,
            pixels_per_lenslet,
            valid: dm.valid.clone(),
            coupling,
            state: Arc::new(Mutex::new(DmState {
                scratch: dm.make_scratch(),
                dm,
                weight,
                fit: None,
            })),
        })
    }

    /// Actuators per side, nL + 1.
    #[getter]
    fn n_side(&self) -> usize {
        self.n_side
    }

    /// Number of driven actuators.
    #[getter]
    fn n_valid(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// The influence function at one pitch.
    #[getter]
    fn coupling(&self) -> f64 {
        self.coupling
    }

    /// The (nL+1)×(nL+1) boolean map of the driven actuators, [row = y][col = x]:
    /// `commands[dm.valid_actuators]` lists them in row-major order.
    #[getter]
    fn valid_actuators<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        PyArray2::from_owned_array(py, self.valid.clone())
    }

    /// The mirror's surface Σ aᵢ IFᵢ on the nL·P × nL·P pupil grid for (nL+1)×(nL+1) commands
    /// (their unit; undriven actuators are used as given).
    fn surface<'py>(
        &self,
        py: Python<'py>,
        commands: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n_side;
        let a = float_input::<f64>("commands", commands, &[n, n])?;
        let mut buf = Vec::new();
        let c = ndarray::ArrayView2::from_shape((n, n), c_order(&a, &mut buf)).expect("n²");
        let mut st = self.state.lock().expect("the DM's lock");
        let side = st.dm.pupil_px();
        let mut out = ndarray::Array2::zeros((side, side));
        let DmState { dm, scratch, .. } = &mut *st;
        dm.opd_m(c, scratch, &mut out);
        Ok(PyArray2::from_owned_array(py, out))
    }

    /// The least-squares commands of a pupil map (nL·P × nL·P, any unit), weighted by the DM's
    /// pupil: what `FourierReconstructor.commands(..., projection="least-squares")` applies to
    /// its phase.
    fn fit<'py>(
        &self,
        py: Python<'py>,
        phase: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let side = self.n_lenslets * self.pixels_per_lenslet;
        let a = float_input::<f64>("phase", phase, &[side, side])?;
        let mut buf = Vec::new();
        let v = c_order(&a, &mut buf).to_vec();
        let opd = ndarray::Array2::from_shape_vec((side, side), v).expect("side²");
        let n = self.n_side;
        let out = PyArray2::<f64>::zeros(py, [n, n], false);
        {
            let mut w = out.readwrite();
            let dst = w.as_slice_mut().expect("a new C-ordered array");
            let state = self.state.clone();
            py.detach(|| state.lock().expect("the DM's lock").fit_into(&opd, dst))
                .map_err(value_error)?;
        }
        Ok(out)
    }
}

/// A calibrated matrix–vector reconstructor: the truncated-SVD command matrix M = V Σ⁻¹ Uᵀ of
/// your interaction matrix D (2·N_s × N_a: x then y slopes of the valid lenslets, per unit
/// command of each actuator, as OOPAO's `calib.D`), applied to a frame's slope vector as one
/// dense product.
///
/// CalibratedMvm(interaction_matrix, threshold=1/30, drop=None)
///
/// threshold: keep the singular values σ > threshold·σ_max (OOMAO's rule); drop: instead, drop
/// the `drop` smallest (OOPAO's nTrunc).
#[pyclass(frozen, name = "CalibratedMvm", module = "fourier_ao._fourier_ao")]
pub struct CalibratedMvmPy {
    matrix: CommandMatrix,
    work: Mutex<(Mat<f64>, Mat<f64>)>,
}

#[pymethods]
impl CalibratedMvmPy {
    #[new]
    #[pyo3(signature = (interaction_matrix, threshold = 1.0 / 30.0, drop = None))]
    fn new(
        py: Python<'_>,
        interaction_matrix: &Bound<'_, PyAny>,
        threshold: f64,
        drop: Option<usize>,
    ) -> PyResult<Self> {
        let name = "interaction_matrix";
        let shape = interaction_matrix
            .cast::<PyUntypedArray>()
            .map(|a| a.shape().to_vec())
            .map_err(|_| value_error(format!("{name}: expected a 2-D numpy float array")))?;
        let [rows, cols] = shape[..] else {
            return Err(value_error(format!(
                "{name}: expected 2-D, got shape {shape:?}"
            )));
        };
        if rows == 0 || cols == 0 {
            return Err(value_error(format!("{name}: empty, shape {shape:?}")));
        }
        let a = float_input::<f64>(name, interaction_matrix, &shape)?;
        let d = a.as_array();
        let matrix = Mat::from_fn(rows, cols, |i, j| d[[i, j]]);
        let im = InteractionMatrix {
            matrix,
            lenslets: (0..rows / 2).collect(),
            actuators: (0..cols).collect(),
        };
        let truncation = match drop {
            Some(n) => SvdTruncation::Drop(n),
            None => SvdTruncation::MinRatio(threshold),
        };
        let matrix = py
            .detach(|| CommandMatrix::truncated_svd(&im, truncation))
            .map_err(|e| value_error(format!("{}: {}", e.field, e.message)))?;
        Ok(Self {
            work: Mutex::new((Mat::zeros(rows, 1), Mat::zeros(cols, 1))),
            matrix,
        })
    }

    /// Singular values of the interaction matrix, largest first.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.matrix.singular_values)
    }

    /// How many singular values the inversion kept.
    #[getter]
    fn kept(&self) -> usize {
        self.matrix.kept
    }

    /// The N_a × 2·N_s command matrix M.
    #[getter]
    fn command_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = &self.matrix.matrix;
        let a = ndarray::Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]);
        PyArray2::from_owned_array(py, a)
    }

    /// Commands M·s (N_a, the unit of D's columns) of one slope vector s (2·N_s, the unit of
    /// D's rows), into `out` when given (float64, C-contiguous) instead of a new array.
    #[pyo3(signature = (slopes, out = None))]
    fn commands<'py>(
        &self,
        py: Python<'py>,
        slopes: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (na, ns2) = (self.matrix.matrix.nrows(), self.matrix.matrix.ncols());
        let s = float_input::<f64>("slopes", slopes, &[ns2])?;
        let target = match out {
            Some(o) => o.clone(),
            None => PyArray1::<f64>::zeros(py, na, false).into_any(),
        };
        let mut w = output::<f64>("out", &target, &[na])?;
        let mut buf = Vec::new();
        let x = c_order(&s, &mut buf);
        let dst = w.as_slice_mut().expect("C-contiguous, checked");
        let m = &self.matrix.matrix;
        py.detach(|| {
            let mut work = self.work.lock().expect("the MVM's lock");
            let (input, result) = &mut *work;
            for (i, v) in x.iter().enumerate() {
                input[(i, 0)] = *v;
            }
            faer::linalg::matmul::matmul(
                result.as_mut(),
                Accum::Replace,
                m.as_ref(),
                input.as_ref(),
                1.0,
                Par::Seq,
            );
            for (j, d) in dst.iter_mut().enumerate() {
                *d = result[(j, 0)];
            }
        });
        drop(w);
        Ok(target)
    }
}
