//! numpy arrays in and out. Every input is read in numpy's logical order, whatever its memory
//! layout: a C-contiguous array is read in place, anything else (Fortran order, a transpose, a
//! strided, negative-stride or broadcast view) is copied once element by element in `[row][col]`
//! order. Outputs given by the caller must be C-contiguous, writeable and of the exact shape and
//! dtype, so a frame writes into them without allocating.

use fourier_ao_core::fft::Real;
use fourier_ao_core::reconstruct::limits;
use ndarray::Array2;
use numpy::{
    Element, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyReadwriteArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;

pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

pub fn memory_error(msg: impl Into<String>) -> PyErr {
    PyMemoryError::new_err(msg.into())
}

/// The two precisions of the reconstructor, with the numpy dtype name of each.
pub trait Precision: Real + Element {
    const DTYPE: &'static str;
}

impl Precision for f64 {
    const DTYPE: &'static str = "float64";
}

impl Precision for f32 {
    const DTYPE: &'static str = "float32";
}

/// `a` as a numpy array of `shape`, or a ValueError naming `name`.
fn untyped<'a, 'py>(
    name: &str,
    a: &'a Bound<'py, PyAny>,
    shape: &[usize],
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let arr = a
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error(format!("{name}: expected a numpy array")))?;
    if arr.shape() != shape {
        return Err(value_error(format!(
            "{name}: shape {:?} differs from the expected {shape:?}",
            arr.shape()
        )));
    }
    Ok(arr)
}

/// A float input checked (float dtype, `shape`, finite) and viewed in precision `T` (converted
/// once when its dtype differs).
pub fn float_input<'py, T: Precision>(
    name: &str,
    a: &Bound<'py, PyAny>,
    shape: &[usize],
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    let arr = untyped(name, a, shape)?;
    if arr.dtype().kind() != b'f' {
        return Err(value_error(format!(
            "{name}: dtype {} is not a float type (float64 or float32)",
            arr.dtype()
        )));
    }
    let typed = match a.extract::<PyReadonlyArrayDyn<T>>() {
        Ok(t) => t,
        Err(_) => a
            .call_method1("astype", (T::DTYPE,))?
            .extract::<PyReadonlyArrayDyn<T>>()?,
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

/// The elements of `a` in C (`[row][col]`) order: its own buffer when it is C-contiguous, else
/// a copy into `buf`. (`as_slice` alone also accepts a Fortran-ordered buffer, which would be
/// read as its transpose.)
pub fn c_order<'a, T: Element + Copy>(
    a: &'a PyReadonlyArrayDyn<'_, T>,
    buf: &'a mut Vec<T>,
) -> &'a [T] {
    if a.is_c_contiguous()
        && let Ok(s) = a.as_slice()
    {
        return s;
    }
    buf.clear();
    buf.extend(a.as_array().iter().copied());
    buf
}

/// A caller's output array: `dtype` `T`, `shape`, C-contiguous and writeable, borrowed for
/// writing.
pub fn output<'py, T: Precision>(
    name: &str,
    out: &Bound<'py, PyAny>,
    shape: &[usize],
) -> PyResult<PyReadwriteArrayDyn<'py, T>> {
    let arr = untyped(name, out, shape)?;
    let typed = out.cast::<PyArrayDyn<T>>().map_err(|_| {
        value_error(format!(
            "{name}: dtype {} is not {} (the output is written in place, not converted)",
            arr.dtype(),
            T::DTYPE
        ))
    })?;
    if !arr.is_c_contiguous() {
        return Err(value_error(format!(
            "{name}: must be C-contiguous (np.empty(shape) or np.ascontiguousarray)"
        )));
    }
    typed.try_readwrite().map_err(|_| {
        value_error(format!(
            "{name}: not writeable (read-only, or borrowed elsewhere)"
        ))
    })
}

/// A whole number in `0..=max` from a Python int, or a ValueError naming `name` (negative, too
/// large, or not an integer at all), so that no size reaches an allocation unchecked.
pub fn count(name: &str, value: &Bound<'_, PyAny>, max: usize) -> PyResult<usize> {
    let out_of_range = || value_error(format!("{name}: must be in 0..={max}, got {value}"));
    // Any integer type (numpy's too) through `__index__`; a float or a string is not a count.
    let index = value
        .call_method0("__index__")
        .map_err(|_| value_error(format!("{name}: expected an integer, got {value}")))?;
    let n = index.extract::<i128>().map_err(|_| out_of_range())?;
    if n < 0 || n > max as i128 {
        return Err(value_error(format!(
            "{name}: must be in 0..={max}, got {n}"
        )));
    }
    Ok(n as usize)
}

/// Memory of this machine in bytes, as Python's `os.sysconf` reports it (pages × page size);
/// 8 GiB where the platform does not say.
pub fn machine_bytes(py: Python<'_>) -> f64 {
    let ask = || -> PyResult<f64> {
        let os = py.import("os")?;
        let pages: f64 = os.call_method1("sysconf", ("SC_PHYS_PAGES",))?.extract()?;
        let page: f64 = os.call_method1("sysconf", ("SC_PAGE_SIZE",))?.extract()?;
        Ok(pages * page)
    };
    ask()
        .ok()
        .filter(|b| *b > 0.0)
        .unwrap_or(8.0 * (1u64 << 30) as f64)
}

/// The valid-lenslet mask: a square 2-D array, non-zero = valid, at most the lenslet limit.
pub fn parse_mask(valid: &Bound<'_, PyAny>) -> PyResult<Array2<bool>> {
    let arr = valid
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error("valid: expected a 2-D numpy array (bool, integer or float)"))?;
    if arr.ndim() != 2 || arr.shape()[0] != arr.shape()[1] {
        return Err(value_error(format!(
            "valid: expected a square nL×nL array, got shape {:?}",
            arr.shape()
        )));
    }
    if arr.shape()[0] > limits::MAX_LENSLETS {
        return Err(value_error(format!(
            "valid: {} lenslets across; at most {}",
            arr.shape()[0],
            limits::MAX_LENSLETS
        )));
    }
    let as_f64 = valid.call_method1("astype", ("float64",))?;
    let a = float_input::<f64>("valid", &as_f64, arr.shape())
        .map_err(|_| value_error("valid: contains NaN or infinity"))?;
    let view = a.as_array();
    let n = view.shape()[0];
    Ok(Array2::from_shape_fn((n, n), |(i, j)| view[[i, j]] != 0.0))
}
