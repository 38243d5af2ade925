//! Python bindings of fourier-ao-core's Fourier reconstructor: built once from a valid-lenslet
//! mask and a configuration, then `reconstruct(sx, sy)` per frame, numpy in and out, the GIL
//! released while it runs. Conventions are the CLI's (`fourier-ao reconstruct --help`).

use fourier_ao_core::fft::Real;
use fourier_ao_core::reconstruct::{
    Extension, FilterKind, FourierConfig, FourierReconstructor, FourierScratch, GerchbergIterate,
    Mmse, ModeRemoval, ReconGrid, ShackHartmannModel,
};
use ndarray::Array2;
use numpy::{
    PyArray2, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// One precision of the reconstructor with its buffers.
struct Planned<T: Real> {
    plan: FourierReconstructor<T>,
    scratch: FourierScratch<T>,
    sx: Vec<T>,
    sy: Vec<T>,
}

impl<T: Real> Planned<T> {
    fn new(plan: FourierReconstructor<T>, n_lenslets: usize) -> Self {
        let scratch = plan.make_scratch();
        Self {
            plan,
            scratch,
            sx: vec![T::zero(); n_lenslets * n_lenslets],
            sy: vec![T::zero(); n_lenslets * n_lenslets],
        }
    }
}

enum Precision {
    F64(Box<Planned<f64>>),
    F32(Box<Planned<f32>>),
}

/// Fourier-domain wave-front reconstructor (Bond et al. 2017).
///
/// FourierReconstructor(valid, pitch_m=0.2, window=3, extension="gerchberg", iterations=2,
///     iterate="complex", periodic=False, filter="rigaut", pixels_per_lenslet=6,
///     waffle_filter=False, precision="f64", gamma=None, noise_var=None, r0_m=None,
///     outer_scale_m=30.0)
///
/// valid: nL×nL boolean (or 0/1) valid-lenslet mask, indexed [row = y][col = x].
/// Slopes given to `reconstruct` are nL×nL float arrays in the same layout: the phase difference
/// across one lenslet pitch d, in radians at the WFS wavelength, centred on the lenslet
/// (s_x = φ(x + d/2) − φ(x − d/2), x along the column index); values outside valid lenslets are
/// ignored. An angle θ (rad) on the sky gives s = 2π d θ / λ.
/// The result is the phase in radians on the pupil pixel grid (nL·P × nL·P, pixel centres at
/// (j + ½)·d/P from the pupil corner), piston removed over the valid lenslets' pixels;
/// `reconstruct_grid` gives it on the N×N reconstruction grid (lenslet corners, N = nL + 2·window,
/// the first lenslet's corner at index `window`).
#[pyclass(name = "FourierReconstructor", module = "fourier_ao._fourier_ao")]
struct FourierReconstructorPy {
    inner: Precision,
    n_lenslets: usize,
    n_valid: usize,
    grid_n: usize,
    pupil_side: usize,
}

fn parse_mask(valid: &Bound<'_, PyAny>) -> PyResult<Array2<bool>> {
    let arr = valid
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error("valid: expected a 2-D numpy array (bool, integer or float)"))?;
    if arr.ndim() != 2 || arr.shape()[0] != arr.shape()[1] {
        return Err(value_error(format!(
            "valid: expected a square nL×nL array, got shape {:?}",
            arr.shape()
        )));
    }
    let as_f64 = valid
        .call_method1("astype", ("float64",))?
        .extract::<PyReadonlyArray2<f64>>()?;
    let a = as_f64.as_array();
    if a.iter().any(|v| !v.is_finite()) {
        return Err(value_error("valid: contains NaN or infinity"));
    }
    Ok(a.mapv(|v| v != 0.0))
}

#[pymethods]
impl FourierReconstructorPy {
    #[new]
    #[pyo3(signature = (
        valid, pitch_m = 0.2, window = 3, extension = "gerchberg", iterations = 2,
        iterate = "complex", periodic = false, filter = "rigaut", pixels_per_lenslet = 6,
        waffle_filter = false, precision = "f64", gamma = None, noise_var = None, r0_m = None,
        outer_scale_m = 30.0
    ))]
    #[allow(clippy::too_many_arguments)] // the Python keyword arguments
    fn new(
        valid: &Bound<'_, PyAny>,
        pitch_m: f64,
        window: usize,
        extension: &str,
        iterations: usize,
        iterate: &str,
        periodic: bool,
        filter: &str,
        pixels_per_lenslet: usize,
        waffle_filter: bool,
        precision: &str,
        gamma: Option<f64>,
        noise_var: Option<f64>,
        r0_m: Option<f64>,
        outer_scale_m: f64,
    ) -> PyResult<Self> {
        let valid = parse_mask(valid)?;
        let nl = valid.nrows();
        let iterate = match iterate {
            "complex" => GerchbergIterate::Complex,
            "real" => GerchbergIterate::Real,
            other => {
                return Err(value_error(format!(
                    "iterate: '{other}' is not 'complex' or 'real'"
                )));
            }
        };
        let extension = match Extension::from_name(extension) {
            Some(Extension::Gerchberg { .. }) => Extension::Gerchberg {
                iterations,
                iterate,
            },
            Some(e) => e,
            None => {
                return Err(value_error(format!(
                    "extension: '{extension}' is not one of none, hudgin, edge, gerchberg"
                )));
            }
        };
        let filter = FilterKind::ALL
            .into_iter()
            .find(|f| f.name() == filter)
            .ok_or_else(|| {
                value_error(format!(
                    "filter: '{filter}' is not one of rigaut, hudgin, modified-hudgin, fried, antialias"
                ))
            })?;
        if pixels_per_lenslet < 2 {
            return Err(value_error(format!(
                "pixels_per_lenslet must be ≥ 2, got {pixels_per_lenslet}"
            )));
        }
        let mmse = match (gamma, noise_var, r0_m) {
            (None, _, _) if !filter.antialias() => None,
            (gamma, Some(noise_var_rad2), Some(r0_m)) => Some(Mmse {
                gamma: gamma.unwrap_or(0.0),
                noise_var_rad2,
                r0_m,
                outer_scale_m,
            }),
            _ => {
                return Err(value_error(
                    "gamma and filter='antialias' need noise_var and r0_m",
                ));
            }
        };
        let config = FourierConfig {
            extension,
            periodic,
            modes: ModeRemoval {
                global_waffle: waffle_filter,
                local_waffle: waffle_filter,
                piston: false,
            },
            mmse,
            antialias: filter.antialias().then_some(1.0),
            pupil_samples_per_lenslet: pixels_per_lenslet,
        };
        let model = filter.model(Arc::new(ShackHartmannModel {
            samples_per_lenslet: pixels_per_lenslet,
        }));
        let grid = ReconGrid::new(nl, window, pitch_m).map_err(|e| value_error(e.to_string()))?;
        let inner = match precision {
            "f64" => Precision::F64(Box::new(Planned::new(
                FourierReconstructor::new(&grid, &valid, model.as_ref(), &config)
                    .map_err(|e| value_error(e.to_string()))?,
                nl,
            ))),
            "f32" => Precision::F32(Box::new(Planned::new(
                FourierReconstructor::new(&grid, &valid, model.as_ref(), &config)
                    .map_err(|e| value_error(e.to_string()))?,
                nl,
            ))),
            other => {
                return Err(value_error(format!(
                    "precision: '{other}' is not 'f64' or 'f32'"
                )));
            }
        };
        Ok(Self {
            inner,
            n_lenslets: nl,
            n_valid: valid.iter().filter(|&&v| v).count(),
            grid_n: grid.n(),
            pupil_side: nl * pixels_per_lenslet,
        })
    }

    /// Lenslets across the pupil, nL.
    #[getter]
    fn n_lenslets(&self) -> usize {
        self.n_lenslets
    }

    /// Number of valid lenslets.
    #[getter]
    fn n_valid(&self) -> usize {
        self.n_valid
    }

    /// Side N of the reconstruction grid.
    #[getter]
    fn grid_n(&self) -> usize {
        self.grid_n
    }

    /// Side nL·P of the pupil pixel grid.
    #[getter]
    fn pupil_side(&self) -> usize {
        self.pupil_side
    }

    /// "f64" or "f32".
    #[getter]
    fn precision(&self) -> &'static str {
        match self.inner {
            Precision::F64(_) => "f64",
            Precision::F32(_) => "f32",
        }
    }

    /// Phase (rad, float64) on the nL·P × nL·P pupil grid from nL×nL x and y slopes (rad across
    /// d). Float64 input is read in place when C-contiguous (f64 precision); anything else is
    /// converted once. Raises ValueError on a wrong shape, a non-float dtype or NaN/inf.
    fn reconstruct<'py>(
        &mut self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run(py, sx, sy, false)
    }

    /// Median µs per frame of `reconstruct_grid`'s work (reconstruction and grid phase) timed in
    /// Rust on these slopes over `frames` frames: the Python call overhead is the difference.
    fn native_grid_us(
        &mut self,
        sx: &Bound<'_, PyAny>,
        sy: &Bound<'_, PyAny>,
        frames: usize,
    ) -> PyResult<f64> {
        let nl = self.n_lenslets;
        let n = self.grid_n;
        fn time<T: Real + numpy::Element>(
            p: &mut Planned<T>,
            sx: &Bound<'_, PyAny>,
            sy: &Bound<'_, PyAny>,
            nl: usize,
            n: usize,
            frames: usize,
            dtype: &str,
        ) -> PyResult<f64> {
            let (ax, ay) = (
                checked::<T>("sx", sx, nl, dtype)?,
                checked::<T>("sy", sy, nl, dtype)?,
            );
            let (x, y) = (
                ax.as_array().iter().copied().collect::<Vec<T>>(),
                ay.as_array().iter().copied().collect::<Vec<T>>(),
            );
            let mut out = vec![T::zero(); n * n];
            let mut times: Vec<f64> = (0..frames.max(1))
                .map(|_| {
                    let t = std::time::Instant::now();
                    p.plan.reconstruct(&x, &y, &mut p.scratch);
                    p.plan.phase_grid(&mut p.scratch, &mut out);
                    t.elapsed().as_secs_f64() * 1e6
                })
                .collect();
            times.sort_by(|a, b| a.total_cmp(b));
            Ok(times[times.len() / 2])
        }
        match &mut self.inner {
            Precision::F64(p) => time(p, sx, sy, nl, n, frames, "float64"),
            Precision::F32(p) => time(p, sx, sy, nl, n, frames, "float32"),
        }
    }

    /// Phase (rad, float64) on the N×N reconstruction grid (lenslet corners), not masked.
    fn reconstruct_grid<'py>(
        &mut self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run(py, sx, sy, true)
    }
}

/// A slope array checked (float dtype, nL×nL, finite) and viewed in precision `T` (converted
/// once when its dtype differs).
fn checked<'py, T: Real + numpy::Element>(
    name: &str,
    a: &Bound<'py, PyAny>,
    nl: usize,
    dtype: &str,
) -> PyResult<PyReadonlyArray2<'py, T>> {
    let arr = a
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error(format!("{name}: expected a 2-D numpy float array")))?;
    if arr.dtype().kind() != b'f' {
        return Err(value_error(format!(
            "{name}: dtype {} is not a float type (float64 or float32)",
            arr.dtype()
        )));
    }
    if arr.shape() != [nl, nl] {
        return Err(value_error(format!(
            "{name}: shape {:?} differs from the mask's ({nl}, {nl})",
            arr.shape()
        )));
    }
    let typed = match a.extract::<PyReadonlyArray2<T>>() {
        Ok(t) => t,
        Err(_) => a
            .call_method1("astype", (dtype,))?
            .extract::<PyReadonlyArray2<T>>()?,
    };
    // Branch-free over a contiguous buffer (vectorised), element by element otherwise.
    let finite = match typed.as_slice() {
        Ok(s) => s.iter().fold(true, |ok, v| ok & v.is_finite()),
        Err(_) => typed.as_array().iter().all(|v| v.is_finite()),
    };
    if !finite {
        return Err(value_error(format!("{name}: contains NaN or infinity")));
    }
    Ok(typed)
}

/// The array's own buffer when it is C-contiguous, else a copy into `buf`.
fn slice_of<'a, T: Real + numpy::Element>(
    a: &'a PyReadonlyArray2<'_, T>,
    buf: &'a mut Vec<T>,
) -> &'a [T] {
    match a.as_slice() {
        Ok(s) => s,
        Err(_) => {
            buf.clear();
            buf.extend(a.as_array().iter().copied());
            buf
        }
    }
}

/// One frame in precision `T`: slopes read in place where possible, phase into `out`.
#[allow(clippy::too_many_arguments)] // the frame's inputs, its output and how to read them
fn frame<T: Real + numpy::Element>(
    p: &mut Planned<T>,
    py: Python<'_>,
    sx: &Bound<'_, PyAny>,
    sy: &Bound<'_, PyAny>,
    nl: usize,
    grid: bool,
    dtype: &str,
    out: &mut [T],
) -> PyResult<()> {
    let (ax, ay) = (
        checked::<T>("sx", sx, nl, dtype)?,
        checked::<T>("sy", sy, nl, dtype)?,
    );
    let Planned {
        plan,
        scratch,
        sx: bx,
        sy: by,
    } = p;
    let (x, y) = (slice_of(&ax, bx), slice_of(&ay, by));
    py.detach(|| {
        plan.reconstruct(x, y, scratch);
        if grid {
            plan.phase_grid(scratch, out);
        } else {
            plan.phase_pupil(scratch, out);
        }
    });
    Ok(())
}

impl FourierReconstructorPy {
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        grid: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nl = self.n_lenslets;
        let side = if grid { self.grid_n } else { self.pupil_side };
        let out = PyArray2::<f64>::zeros(py, [side, side], false);
        match &mut self.inner {
            Precision::F64(p) => {
                let mut w = out.readwrite();
                let dst = w.as_slice_mut().expect("a new C-ordered array");
                frame(p, py, sx, sy, nl, grid, "float64", dst)?;
            }
            Precision::F32(p) => {
                let mut phase = vec![0.0f32; side * side];
                frame(p, py, sx, sy, nl, grid, "float32", &mut phase)?;
                let mut w = out.readwrite();
                for (d, v) in w.as_slice_mut().expect("C-ordered").iter_mut().zip(&phase) {
                    *d = *v as f64;
                }
            }
        }
        Ok(out)
    }
}

/// The compiled part of the `fourier_ao` package.
#[pymodule]
fn _fourier_ao(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FourierReconstructorPy>()?;
    Ok(())
}
