//! `FourierReconstructor`: the Python class and the calls that run a frame (its configuration
//! is `config`'s, the frame itself `frame`'s). A call reads its arrays with the GIL held, then releases it
//! and locks the object's state, so two objects run in parallel in two threads and one object
//! shared by two threads serialises their calls. A frame too costly to wait for blindly runs on
//! a worker thread while the caller's thread watches for Ctrl-C.

use crate::arrays::{c_order, float_input, output, value_error};
use crate::config::{Options, build};
use crate::dm::FriedDmPy;
use crate::frame::{Engine, Pick, Settings, State, What};
use fourier_ao_core::correct::dm::DmProjection;
use fourier_ao_core::fft::Real;
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// Fourier-domain wave-front reconstructor of Shack–Hartmann slopes (Bond et al. 2017,
/// Opt. Express 25, 11452): built once for a valid-lenslet mask, then one call per frame.
///
/// Layout and units. Every array is indexed [row = y][col = x] and read in numpy's logical
/// order whatever its memory layout (C or Fortran order, transposed, strided or broadcast
/// views; MATLAB data from scipy.io.loadmat included). A slope is the phase difference across
/// one lenslet pitch d, in radians at the WFS wavelength, centred on the lenslet:
/// s_x = φ(x + d/2) − φ(x − d/2), x along the column index. An angle θ (rad) on the sky gives
/// s = 2π d θ / λ; OOPAO's `wfs.signal_2D` (pixels) times 2π d · pixel_scale / λ, with
/// `wfs.pixel_scale` in arcsec converted to rad. Values at invalid lenslets are ignored but
/// must be finite. Phases are returned in radians at the WFS wavelength.
///
/// Parameters
/// ----------
/// valid : (nL, nL) array, bool, integer or float
///     Valid-lenslet mask, non-zero = valid; nL even (with an even window) and ≤ MAX_LENSLETS.
/// pitch_m : float, default 0.2
///     Lenslet pitch d in metres (sets the frequencies of the MMSE and anti-alias filters).
/// window : int or "auto", default "auto"
///     Extension window n: grid points added on each side, N = nL + 2n must be even. "auto"
///     picks n in [3, 10] whose N has the smallest prime factors (the fastest transforms; 4 at
///     nL = 40, N = 48, where the paper's n = 3 gives N = 46 = 2·23, five times slower).
/// extension : {"gerchberg", "hudgin", "edge", "none"}, default "gerchberg"
///     How the slopes are extended outside the pupil (paper §3).
/// iterations : int, "auto" or None, default None
///     Gerchberg iterations, 0..=MAX_ITERATIONS; "auto" iterates until the extrapolated slopes
///     move by less than `tolerance` (at most `max_iterations`); None takes the preset's
///     (closed-loop: 2; single-frame: "auto").
/// iterate : {"complex", "real"}, default "complex"
///     Gerchberg iterate: the authors' complex one, or the real one of Algorithm 1 (half the
///     transforms; equal but for the Nyquist lines). "real" with precision="f32" is the
///     real-time path the Rust bench times.
/// periodic : bool or None, default None
///     The periodic condition (paper Eq. 5) after the extension; None takes the preset's
///     (closed-loop: off; single-frame: on).
/// filter : {"rigaut", "hudgin", "modified-hudgin", "fried", "antialias"}, default "rigaut"
///     Slope model of the reconstruction filter (the paper's is "rigaut").
/// pixels_per_lenslet : int, default 6
///     WFS pixels P per lenslet (the model's d − d/P difference) and output samples per
///     lenslet; 2..=MAX_PIXELS_PER_LENSLET.
/// waffle_filter : bool, default False
///     Remove global and local waffle from the reconstruction.
/// precision : {"f64", "f32"}, default "f64"
///     Arithmetic of the reconstruction; pupil and grid phases are returned as float64, the
///     points of `reconstruct_points` in the precision itself.
/// gamma : float or None
///     MMSE weight γ (0 = least squares, 1 = MMSE, paper Eq. 3); needs noise_var and r0_m.
/// noise_var : float or None
///     Slope-noise variance, rad² of phase difference across d.
/// r0_m : float or None
///     Fried parameter at the WFS wavelength, metres.
/// outer_scale_m : float, default 30.0
///     Outer scale L0, metres.
/// preset : {"closed-loop", "single-frame"}, default "closed-loop"
///     Defaults for a loop (the paper's closed-loop settings: 2 iterations, no periodic
///     condition, no tip/tilt step) or one frame on its own (the CLI's default: periodic
///     condition, Gerchberg to convergence, tip/tilt from the mean slopes added back).
/// tip_tilt : bool or None, default None
///     Take the mean slopes out before the reconstruction and add their plane back after;
///     None takes the preset's.
/// tolerance : float, default 0.01
///     Convergence of iterations="auto": the rms change of the extrapolated slopes per
///     iteration relative to the rms of the measured slopes.
/// max_iterations : int, default 100
///     Cap of iterations="auto".
/// pyramid_modulation : float or None, default None
///     The slopes are a modulated pyramid's slopes-maps (nL × nL, the harness's sign: OOPAO's
///     negated, signal per radian of phase) of this modulation radius in λ/D — the radius its
///     optics realise (OOPAO's `R·N/(N − 1)`); the reconstructor then uses the pyramid's own
///     model and no tip/tilt step, and filter must stay "rigaut".
/// pyramid_eta : float, default 1.0
///     The pyramid's η: mean valid-pixel light per incident subaperture flux (the global
///     normalisation's gain 1/η).
/// pyramid_model : {"closed-form", "oomao-1d", "gradient"}, default "closed-form"
///     The pyramid's response: the 2-D closed form, or for comparison OOMAO's separable filter
///     and the gradient approximation.
///
/// Raises ValueError naming the parameter for a value out of range, MemoryError when the
/// reconstructor would need more than half of this machine's memory. One object may be shared
/// by threads (calls are serialised); objects in different threads run in parallel (the GIL is
/// released during a frame). A frame of tens of milliseconds or more can be interrupted with
/// Ctrl-C (it completes in the background and the object stays usable).
#[pyclass(
    frozen,
    name = "FourierReconstructor",
    module = "fourier_ao._fourier_ao"
)]
pub struct FourierReconstructorPy {
    pub(crate) engine: Arc<Mutex<Engine>>,
    pub(crate) settings: Arc<Settings>,
    pub(crate) precision: &'static str,
    extension: &'static str,
}

#[pymethods]
impl FourierReconstructorPy {
    #[new]
    #[pyo3(signature = (
        valid, pitch_m = 0.2, window = None, extension = "gerchberg", iterations = None,
        iterate = "complex", periodic = None, filter = "rigaut", pixels_per_lenslet = None,
        waffle_filter = false, precision = "f64", gamma = None, noise_var = None, r0_m = None,
        outer_scale_m = 30.0, preset = "closed-loop", tip_tilt = None, tolerance = 1e-2,
        max_iterations = None, pyramid_modulation = None, pyramid_eta = 1.0,
        pyramid_model = "closed-form"
    ))]
    #[pyo3(
        text_signature = "(valid, pitch_m=0.2, window='auto', extension='gerchberg', iterations=None, iterate='complex', periodic=None, filter='rigaut', pixels_per_lenslet=6, waffle_filter=False, precision='f64', gamma=None, noise_var=None, r0_m=None, outer_scale_m=30.0, preset='closed-loop', tip_tilt=None, tolerance=0.01, max_iterations=100, pyramid_modulation=None, pyramid_eta=1.0, pyramid_model='closed-form')"
    )]
    #[allow(clippy::too_many_arguments)] // the Python keyword arguments
    fn new(
        py: Python<'_>,
        valid: &Bound<'_, PyAny>,
        pitch_m: f64,
        window: Option<&Bound<'_, PyAny>>,
        extension: &str,
        iterations: Option<&Bound<'_, PyAny>>,
        iterate: &str,
        periodic: Option<bool>,
        filter: &str,
        pixels_per_lenslet: Option<&Bound<'_, PyAny>>,
        waffle_filter: bool,
        precision: &str,
        gamma: Option<f64>,
        noise_var: Option<f64>,
        r0_m: Option<f64>,
        outer_scale_m: f64,
        preset: &str,
        tip_tilt: Option<bool>,
        tolerance: f64,
        max_iterations: Option<&Bound<'_, PyAny>>,
        pyramid_modulation: Option<f64>,
        pyramid_eta: f64,
        pyramid_model: &str,
    ) -> PyResult<Self> {
        let b = build(
            py,
            Options {
                valid,
                pitch_m,
                window,
                extension,
                iterations,
                iterate,
                periodic,
                filter,
                pixels_per_lenslet,
                waffle_filter,
                precision,
                gamma,
                noise_var,
                r0_m,
                outer_scale_m,
                preset,
                tip_tilt,
                tolerance,
                max_iterations,
                pyramid: pyramid_modulation.map(|r| (r, pyramid_eta, pyramid_model)),
            },
        )?;
        Ok(Self {
            engine: Arc::new(Mutex::new(b.engine)),
            settings: Arc::new(b.settings),
            precision: b.precision,
            extension: b.extension,
        })
    }

    /// Lenslets across the pupil, nL.
    #[getter]
    fn n_lenslets(&self) -> usize {
        self.settings.n_lenslets
    }

    /// Number of valid lenslets (and of the phase points `reconstruct_points` returns).
    #[getter]
    fn n_valid(&self) -> usize {
        self.settings.n_valid
    }

    /// Side N = nL + 2·window of the reconstruction grid.
    #[getter]
    fn grid_n(&self) -> usize {
        self.settings.grid_n
    }

    /// The extension window n (grid points added on each side), as chosen.
    #[getter]
    fn window(&self) -> usize {
        self.settings.window
    }

    /// Side nL·P of the pupil pixel grid.
    #[getter]
    fn pupil_side(&self) -> usize {
        self.settings.pupil_side
    }

    /// "f64" or "f32".
    #[getter]
    fn precision(&self) -> &'static str {
        self.precision
    }

    /// "closed-loop" or "single-frame".
    #[getter]
    fn preset(&self) -> &'static str {
        self.settings.preset
    }

    /// The slope extension: "none", "hudgin", "edge" or "gerchberg".
    #[getter]
    fn extension(&self) -> &'static str {
        self.extension
    }

    /// Whether the tip/tilt step is on (mean slopes out before, the plane added back after).
    #[getter]
    fn tip_tilt(&self) -> bool {
        self.settings.tip_tilt
    }

    /// Gerchberg iterations of the last frame (with iterations="auto": until it converged).
    #[getter]
    fn last_iterations(&self, py: Python<'_>) -> usize {
        let engine = self.engine.clone();
        py.detach(|| {
            engine
                .lock()
                .expect("the reconstructor's lock")
                .iterations()
        })
    }

    /// Phase (rad, float64) on the nL·P × nL·P pupil pixel grid from nL×nL x and y slopes (rad
    /// across d), piston removed over the valid lenslets' pixels.
    fn reconstruct<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.frame_new(py, sx, sy, What::Pupil, false)
    }

    /// Phase (rad, float64) on the N×N reconstruction grid (lenslet corners), not masked.
    fn reconstruct_grid<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.frame_new(py, sx, sy, What::Grid, false)
    }

    /// Phase (rad) at the corners of the valid lenslets, in mask (row-major) order, piston
    /// removed over them: the real-time path. The dtype is the object's precision.
    fn reconstruct_points<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.frame_new(py, sx, sy, What::Points, true)
    }

    /// Writes a frame's phase into `out` without allocating: `what` = "pupil" (nL·P × nL·P),
    /// "grid" (N×N) or "points" (n_valid); `out` C-contiguous and writeable, float64, or
    /// float32 when the precision is f32. Returns `out`.
    #[pyo3(signature = (sx, sy, out, what = "pupil"))]
    fn reconstruct_into<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        out: &Bound<'py, PyAny>,
        what: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let what = match what {
            "pupil" => What::Pupil,
            "grid" => What::Grid,
            "points" => What::Points,
            other => {
                return Err(value_error(format!(
                    "what: '{other}' is not 'pupil', 'grid' or 'points'"
                )));
            }
        };
        self.write(py, sx, sy, what, out)?;
        Ok(out.clone())
    }

    /// One frame projected on `dm` (a `FriedDm` of the same lenslets): (nL+1)×(nL+1) commands
    /// (rad of phase at the WFS wavelength; × λ/2π for metres), zero at undriven actuators.
    /// projection: "fourier-least-squares" (the least-squares fit in the Fourier domain, one
    /// extra inverse transform), "deconvolution" (the phase divided by the DM transfer),
    /// "sampling" (the phase at the actuators divided by Hd(0)) or "least-squares" (the
    /// weighted fit of the pupil-grid phase by the influence functions).
    #[pyo3(signature = (sx, sy, dm, projection = "fourier-least-squares", out = None))]
    fn commands<'py>(
        &self,
        py: Python<'py>,
        sx: &Bound<'py, PyAny>,
        sy: &Bound<'py, PyAny>,
        dm: &FriedDmPy,
        projection: &str,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let projection = match projection {
            "fourier-least-squares" => DmProjection::FourierLeastSquares,
            "deconvolution" => DmProjection::Deconvolution,
            "sampling" => DmProjection::Sampling,
            "least-squares" => DmProjection::LeastSquares,
            other => {
                return Err(value_error(format!(
                    "projection: '{other}' is not 'fourier-least-squares', 'deconvolution', 'sampling' or 'least-squares'"
                )));
            }
        };
        let set = &self.settings;
        if dm.n_lenslets != set.n_lenslets
            || dm.pixels_per_lenslet * set.n_lenslets != set.pupil_side
        {
            return Err(value_error(format!(
                "dm: built for {} lenslets at {} pixels each, the reconstructor has {} at {}",
                dm.n_lenslets,
                dm.pixels_per_lenslet,
                set.n_lenslets,
                set.pupil_side / set.n_lenslets
            )));
        }
        let n = dm.n_side;
        let target = match out {
            Some(o) => o.clone(),
            None => numpy::PyArray2::<f64>::zeros(py, [n, n], false).into_any(),
        };
        let mut w = output::<f64>("out", &target, &[n, n])?;
        let dst = w.as_slice_mut().expect("C-contiguous, checked");
        let dm_state = dm.state.clone();
        let result = match self.precision {
            "f64" => self.with_inputs::<f64, f64, _>(py, sx, sy, dst, move |st, set, x, y, o| {
                let mut d = dm_state.lock().expect("the DM's lock");
                f64::state(st).commands(set, x, y, &mut d, projection, o)
            }),
            _ => self.with_inputs::<f32, f64, _>(py, sx, sy, dst, move |st, set, x, y, o| {
                let mut d = dm_state.lock().expect("the DM's lock");
                f32::state(st).commands(set, x, y, &mut d, projection, o)
            }),
        };
        result?.map_err(value_error)?;
        drop(w);
        Ok(target)
    }

    /// Median µs per frame of `what` ("points", "grid" or "pupil") timed in Rust on these
    /// slopes over `frames` frames after `frames / 5` warm-up frames, with the object's
    /// settings: the work of one call without Python (for "points", the frame the Rust bench
    /// times); the call overhead is the difference to the same call timed from Python.
    #[pyo3(signature = (sx, sy, frames = 300, what = "points"))]
    fn native_us(
        &self,
        py: Python<'_>,
        sx: &Bound<'_, PyAny>,
        sy: &Bound<'_, PyAny>,
        frames: usize,
        what: &str,
    ) -> PyResult<f64> {
        let what = match what {
            "points" => What::Points,
            "grid" => What::Grid,
            _ => What::Pupil,
        };
        let frames = frames.clamp(1, 100_000);
        let len = self.settings.len(what);
        /// `frames` timed frames (µs each) after `frames / 5 + 1` warm-up ones.
        fn timed<T: Real>(
            s: &mut State<T>,
            set: &Settings,
            (x, y): (&[T], &[T]),
            what: What,
            len: usize,
            frames: usize,
        ) -> Vec<f64> {
            let mut out = vec![T::zero(); len];
            for _ in 0..frames / 5 + 1 {
                s.frame(set, x, y, what, &mut out);
            }
            (0..frames)
                .map(|_| {
                    let t = std::time::Instant::now();
                    s.frame(set, x, y, what, &mut out);
                    t.elapsed().as_secs_f64() * 1e6
                })
                .collect()
        }
        let time = move |st: &mut Engine, set: &Settings, x: &[f64], y: &[f64]| -> Vec<f64> {
            match st {
                Engine::F64(s) => timed(s, set, (x, y), what, len, frames),
                Engine::F32(s) => {
                    let (x, y): (Vec<f32>, Vec<f32>) = (
                        x.iter().map(|&v| v as f32).collect(),
                        y.iter().map(|&v| v as f32).collect(),
                    );
                    timed(s, set, (&x, &y), what, len, frames)
                }
            }
        };
        let nl = self.settings.n_lenslets;
        let (ax, ay) = (
            float_input::<f64>("sx", sx, &[nl, nl])?,
            float_input::<f64>("sy", sy, &[nl, nl])?,
        );
        let (mut bx, mut by) = (Vec::new(), Vec::new());
        let (x, y) = (c_order(&ax, &mut bx), c_order(&ay, &mut by));
        let (engine, set) = (self.engine.clone(), self.settings.clone());
        let mut times = py.detach(|| {
            time(
                &mut engine.lock().expect("the reconstructor's lock"),
                &set,
                x,
                y,
            )
        });
        times.sort_by(f64::total_cmp);
        Ok(times[times.len() / 2])
    }
}
