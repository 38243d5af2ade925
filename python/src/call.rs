//! One call of a `FourierReconstructor` from Python: the slopes read in precision `T` in any
//! layout, the frame run on the locked state with the GIL released — inline, or on a worker
//! thread the caller's thread watches for Ctrl-C when the frame is costly — and its phase written
//! into the caller's array in its dtype.

use crate::arrays::{Precision, c_order, float_input, output};
use crate::frame::{Engine, Pick, Settings, What};
use crate::reconstructor::FourierReconstructorPy;
use numpy::PyArrayDyn;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::sync::{Mutex, mpsc};
use std::time::Duration;

impl FourierReconstructorPy {
    /// A frame into a new array: float64 for the pupil and grid phases, the object's precision
    /// for the points (`native_dtype`).
    pub(crate) fn frame_new<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        what: What,
        native_dtype: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let shape = self.settings.shape(what);
        let out = if native_dtype && self.precision == "f32" {
            PyArrayDyn::<f32>::zeros(py, shape, false).into_any()
        } else {
            PyArrayDyn::<f64>::zeros(py, shape, false).into_any()
        };
        self.write(py, sx, sy, what, &out)?;
        Ok(out)
    }

    /// A frame written into `out` (float64, or the f32 object's float32).
    pub(crate) fn write<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        what: What,
        out: &Bound<'py, PyAny>,
    ) -> PyResult<()> {
        let shape = self.settings.shape(what);
        match self.precision {
            "f64" => self.write_as::<f64, f64>(py, sx, sy, what, out, &shape),
            _ if out.cast::<PyArrayDyn<f32>>().is_ok() => {
                self.write_as::<f32, f32>(py, sx, sy, what, out, &shape)
            }
            _ => self.write_as::<f32, f64>(py, sx, sy, what, out, &shape),
        }
    }

    /// A frame in precision `T` written into an output of dtype `O` (converted from `T` when
    /// they differ).
    fn write_as<'py, T: Precision + Pick, O: Precision>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        what: What,
        out: &Bound<'py, PyAny>,
        shape: &[usize],
    ) -> PyResult<()> {
        let mut w = output::<O>("out", out, shape)?;
        let dst = w.as_slice_mut().expect("C-contiguous, checked");
        self.with_inputs::<T, O, _>(py, sx, sy, dst, move |st, set, x, y, o| {
            let s = T::state(st);
            match same_precision::<T, O>(o) {
                Some(direct) => s.frame(set, x, y, what, direct),
                None => {
                    let mut phase = std::mem::take(&mut s.phase);
                    let n = set.len(what);
                    s.frame(set, x, y, what, &mut phase[..n]);
                    for (d, v) in o.iter_mut().zip(&phase[..n]) {
                        *d = fourier_ao_core::fft::real::<O>(v.to_f64().unwrap_or(f64::NAN));
                    }
                    s.phase = phase;
                }
            }
        })
    }

    /// Reads `sx`, `sy` in precision `T` (any layout), then runs `job` on the locked state with
    /// the GIL released, writing into `out`: inline, or, when the frame is costly, on a worker
    /// thread (into its own buffer, copied into `out` after) that the caller watches for Ctrl-C.
    pub(crate) fn with_inputs<'py, T, O, R>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        out: &mut [O],
        job: impl FnOnce(&mut Engine, &Settings, &[T], &[T], &mut [O]) -> R + Send + 'static,
    ) -> PyResult<R>
    where
        T: Precision,
        O: Precision,
        R: Send + 'static,
    {
        let nl = self.settings.n_lenslets;
        let (ax, ay) = (
            float_input::<T>("sx", sx, &[nl, nl])?,
            float_input::<T>("sy", sy, &[nl, nl])?,
        );
        let (mut bx, mut by) = (Vec::new(), Vec::new());
        let (x, y) = (c_order(&ax, &mut bx), c_order(&ay, &mut by));
        let (engine, set) = (self.engine.clone(), self.settings.clone());
        if !set.interruptible {
            return Ok(py.detach(|| {
                let mut st = engine.lock().expect("the reconstructor's lock");
                job(&mut st, &set, x, y, out)
            }));
        }
        let (x, y, mut owned) = (x.to_vec(), y.to_vec(), vec![O::zero(); out.len()]);
        let (tx, rx) = mpsc::channel();
        let rx = Mutex::new(rx);
        std::thread::spawn(move || {
            let mut st = engine.lock().expect("the reconstructor's lock");
            let r = job(&mut st, &set, &x, &y, &mut owned);
            let _ = tx.send((r, owned));
        });
        loop {
            let wait = || {
                let rx = rx.lock().expect("the worker's channel");
                rx.recv_timeout(Duration::from_millis(50))
            };
            match py.detach(wait) {
                Ok((r, owned)) => {
                    out.copy_from_slice(&owned);
                    return Ok(r);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "the reconstruction failed on its worker thread",
                    ));
                }
            }
        }
    }
}

/// `out` as a slice of `T` when `O` is `T` (the frame then writes into it directly).
fn same_precision<T: Precision, O: Precision>(out: &mut [O]) -> Option<&mut [T]> {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<O>() {
        // SAFETY: `T` and `O` are the same type, so the slice's layout and length are unchanged.
        Some(unsafe { std::slice::from_raw_parts_mut(out.as_mut_ptr().cast::<T>(), out.len()) })
    } else {
        None
    }
}
