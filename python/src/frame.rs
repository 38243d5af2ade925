//! One frame of the reconstructor in one precision, with no Python in it: the state a
//! `FourierReconstructor` object locks for a call, its fixed settings, and the frame paths
//! (pupil grid, reconstruction grid, valid points, DM commands).

use crate::dm::DmState;
use fourier_ao_core::correct::dm::{DmProjection, FourierProjector};
use fourier_ao_core::fft::{Real, real};
use fourier_ao_core::reconstruct::fourier::remove_mean;
use fourier_ao_core::reconstruct::gerchberg::Stop;
use fourier_ao_core::reconstruct::{FourierReconstructor, FourierScratch};
use ndarray::Array2;
use num_complex::Complex64;

/// Which phase a frame writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum What {
    /// The `nL·P × nL·P` pupil pixel grid.
    Pupil,
    /// The `N × N` reconstruction grid (lenslet corners).
    Grid,
    /// The corners of the valid lenslets, in mask order (the real-time path).
    Points,
}

/// What a reconstructor object fixes at construction.
#[derive(Debug, Clone)]
pub struct Settings {
    pub n_lenslets: usize,
    pub n_valid: usize,
    pub grid_n: usize,
    pub window: usize,
    pub pupil_side: usize,
    pub stop: Stop,
    /// Gerchberg iterations of a fixed-count frame (0 for the other extensions).
    pub fixed_iterations: usize,
    /// Mean slopes taken out before the reconstruction and the plane added back after.
    pub tip_tilt: bool,
    /// Frames this costly run on a worker thread so that Ctrl-C interrupts the call.
    pub interruptible: bool,
    /// The valid lenslets `(row, col)` in mask (row-major) order.
    pub valid_lenslets: Vec<(usize, usize)>,
    pub preset: &'static str,
}

impl Settings {
    /// The output shape of `what`.
    pub fn shape(&self, what: What) -> Vec<usize> {
        match what {
            What::Pupil => vec![self.pupil_side, self.pupil_side],
            What::Grid => vec![self.grid_n, self.grid_n],
            What::Points => vec![self.n_valid],
        }
    }

    pub fn len(&self, what: What) -> usize {
        self.shape(what).iter().product()
    }
}

/// The reconstructor of one precision with every buffer its frames use.
pub struct State<T: Real> {
    pub plan: FourierReconstructor<T>,
    scratch: FourierScratch<T>,
    /// The slopes with their mean taken out (tip/tilt step).
    sx: Vec<T>,
    sy: Vec<T>,
    /// A frame's phase before it is converted into the caller's dtype.
    pub phase: Vec<T>,
    /// The phase spectrum in f64 for the Fourier projections.
    spectrum: Vec<Complex64>,
    /// The pupil phase in f64 for the least-squares projection.
    pupil: Array2<f64>,
    /// The Fourier projector of the last DM (its coupling bits, actuators per side, projection).
    projector: Option<((u64, usize, DmProjection), FourierProjector)>,
    /// Gerchberg iterations of the last frame.
    pub iterations: usize,
}

/// The reconstructor of either precision.
pub enum Engine {
    F64(State<f64>),
    F32(State<f32>),
}

/// A precision's state inside an [`Engine`] (the object's precision is fixed when it is built).
pub trait Pick: Real {
    fn state(e: &mut Engine) -> &mut State<Self>;
}

impl Pick for f64 {
    fn state(e: &mut Engine) -> &mut State<f64> {
        match e {
            Engine::F64(s) => s,
            Engine::F32(_) => unreachable!("the object's precision is f64"),
        }
    }
}

impl Pick for f32 {
    fn state(e: &mut Engine) -> &mut State<f32> {
        match e {
            Engine::F32(s) => s,
            Engine::F64(_) => unreachable!("the object's precision is f32"),
        }
    }
}

impl Engine {
    pub fn iterations(&self) -> usize {
        match self {
            Engine::F64(s) => s.iterations,
            Engine::F32(s) => s.iterations,
        }
    }
}

impl<T: Real> State<T> {
    pub fn new(plan: FourierReconstructor<T>, set: &Settings) -> Self {
        let scratch = plan.make_scratch();
        let longest = [What::Pupil, What::Grid, What::Points]
            .map(|w| set.len(w))
            .into_iter()
            .max()
            .unwrap_or(0);
        let n = set.grid_n;
        Self {
            plan,
            scratch,
            sx: Vec::with_capacity(set.n_lenslets * set.n_lenslets),
            sy: Vec::with_capacity(set.n_lenslets * set.n_lenslets),
            phase: vec![T::zero(); longest],
            spectrum: vec![Complex64::new(0.0, 0.0); n * n],
            pupil: Array2::zeros((set.pupil_side, set.pupil_side)),
            projector: None,
            iterations: 0,
        }
    }

    /// One frame of `nL × nL` slopes `x`, `y` (C order) into `out` (`set.len(what)` values).
    pub fn frame(&mut self, set: &Settings, x: &[T], y: &[T], what: What, out: &mut [T]) {
        let (mx, my) = if set.tip_tilt {
            self.plan.mean_slopes(x, y)
        } else {
            (T::zero(), T::zero())
        };
        let State {
            plan,
            scratch,
            sx,
            sy,
            ..
        } = self;
        let (x, y) = if set.tip_tilt {
            sx.clear();
            sx.extend(x.iter().map(|&v| v - mx));
            sy.clear();
            sy.extend(y.iter().map(|&v| v - my));
            (&sx[..], &sy[..])
        } else {
            (x, y)
        };
        self.iterations = match (what, set.stop) {
            (What::Points, Stop::After(_)) => {
                plan.reconstruct_valid_points(x, y, scratch, out);
                set.fixed_iterations
            }
            _ => {
                let done = plan.reconstruct_until(x, y, scratch, set.stop);
                match what {
                    What::Pupil => plan.phase_pupil(scratch, out),
                    What::Grid => plan.phase_grid(scratch, out),
                    What::Points => plan.phase_valid_points(scratch, out),
                }
                done
            }
        };
        if set.tip_tilt {
            match what {
                What::Pupil => plan.add_tip_tilt_pupil(out, mx, my),
                What::Grid => plan.add_tip_tilt_grid(out, mx, my),
                What::Points => {
                    for (o, &(m, q)) in out.iter_mut().zip(&set.valid_lenslets) {
                        *o = *o + mx * real::<T>(q as f64) + my * real::<T>(m as f64);
                    }
                    remove_mean(out);
                }
            }
        }
    }

    /// One frame projected on `dm`: `n_side²` commands (row-major, zero at invalid actuators)
    /// in the unit of the phase (radians at the WFS wavelength) into `out`.
    pub fn commands(
        &mut self,
        set: &Settings,
        x: &[T],
        y: &[T],
        dm: &mut DmState,
        projection: DmProjection,
        out: &mut [f64],
    ) -> Result<(), String> {
        match projection {
            DmProjection::LeastSquares => {
                let mut phase = std::mem::take(&mut self.phase);
                let n = set.len(What::Pupil);
                self.frame(set, x, y, What::Pupil, &mut phase[..n]);
                for (p, v) in self.pupil.iter_mut().zip(&phase[..n]) {
                    *p = v.to_f64().unwrap_or(f64::NAN);
                }
                self.phase = phase;
                dm.fit_into(&self.pupil, out)
            }
            DmProjection::Deconvolution
            | DmProjection::FourierLeastSquares
            | DmProjection::Sampling => {
                if set.tip_tilt {
                    return Err(
                        "projection: the tip/tilt step (tip_tilt=True, the single-frame \
                                preset) is added back on the pupil grid; use \
                                projection='least-squares' or tip_tilt=False"
                            .into(),
                    );
                }
                let (n_side, window, n) = (dm.dm.n_side, set.window, set.grid_n);
                if n < n_side + window {
                    return Err(format!(
                        "dm: the reconstruction grid ({n}) does not hold the DM's {n_side} actuators per side at window {window}"
                    ));
                }
                self.iterations = self
                    .plan
                    .reconstruct_until(x, y, &mut self.scratch, set.stop);
                for (d, s) in self.spectrum.iter_mut().zip(self.scratch.spectrum.iter()) {
                    *d = Complex64::new(
                        s.re.to_f64().unwrap_or(f64::NAN),
                        s.im.to_f64().unwrap_or(f64::NAN),
                    );
                }
                let key = (dm.dm.coupling.to_bits(), n_side, projection);
                if self.projector.as_ref().is_none_or(|(k, _)| *k != key) {
                    let p = FourierProjector::new(n, window, dm.dm.coupling, projection);
                    self.projector = Some((key, p));
                }
                let (_, p) = self.projector.as_mut().expect("built above");
                p.commands(&self.spectrum, &dm.dm.valid, 1.0, out);
                Ok(())
            }
            DmProjection::CalibratedMvm => {
                Err("projection: the calibrated MVM is fourier_ao.CalibratedMvm".into())
            }
        }
    }
}
