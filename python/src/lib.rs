//! Python bindings of fourier-ao-core: the Fourier reconstructor (`FourierReconstructor`), a
//! Fried DM to project its phase on (`FriedDm`) and the calibrated MVM (`CalibratedMvm`),
//! numpy in and out, the GIL released while a frame runs. Conventions are the CLI's
//! (`fourier-ao reconstruct --help`); the package docstring states them.

mod arrays;
mod call;
mod config;
mod dm;
mod frame;
mod reconstructor;

use pyo3::prelude::*;

/// The compiled part of the `fourier_ao` package.
#[pymodule]
fn _fourier_ao(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use fourier_ao_core::reconstruct::limits;
    m.add_class::<reconstructor::FourierReconstructorPy>()?;
    m.add_class::<dm::FriedDmPy>()?;
    m.add_class::<dm::CalibratedMvmPy>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_LENSLETS", limits::MAX_LENSLETS)?;
    m.add("MAX_WINDOW", limits::MAX_WINDOW)?;
    m.add("MAX_PIXELS_PER_LENSLET", limits::MAX_SAMPLES_PER_LENSLET)?;
    m.add("MAX_ITERATIONS", limits::MAX_ITERATIONS)?;
    Ok(())
}
