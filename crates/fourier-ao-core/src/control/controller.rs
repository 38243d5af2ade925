//! Controllers: what the loop does with a frame's command increment. Open loop applies it as it
//! is; the paper's closed loop integrates it with a pure delay (OOMAO's howto: `c ← c + g·u`, the
//! update reaching the corrector `delay` frames after its measurement). The Fourier controllers
//! ([`super::spectral`]) act on the reconstructor's spectrum before the corrector sees it; their
//! corrector output is the whole command, applied `delay` frames later.

use super::spectral::FourierController;
use super::spectral::pol::PolPath;
use super::{LoopMode, LoopParams};
use crate::correct::Estimate;
use crate::random::SimRng;
use crate::wfs::Slopes;
use ndarray::Array2;

/// The integrator's delayed updates: `gain·increment` reaches the commands `delay` frames later
/// (at least one); the buffers are recycled, so a frame allocates nothing.
#[derive(Debug, Clone)]
pub struct DelayLine {
    queue: std::collections::VecDeque<Vec<f64>>,
    spare: Vec<Vec<f64>>,
    delay: usize,
}

impl DelayLine {
    /// A delay of `delay_frames` (at least 1) whole frames.
    pub fn new(delay_frames: usize) -> Self {
        Self {
            queue: std::collections::VecDeque::new(),
            spare: Vec::new(),
            delay: delay_frames.max(1),
        }
    }

    /// Queues `value` and copies the one that is due into `commands` (a delayed command).
    pub fn push_set(&mut self, value: &[f64], commands: &mut [f64]) {
        self.cycle(
            value.len(),
            |b| b.copy_from_slice(value),
            |due| commands.copy_from_slice(due),
        );
    }

    /// Queues `gain·increment` and adds the update that is due into `commands`.
    pub fn push(&mut self, increment: &[f64], gain: f64, commands: &mut [f64]) {
        self.cycle(
            increment.len(),
            |b| {
                b.iter_mut()
                    .zip(increment)
                    .for_each(|(b, &r)| *b = r * gain)
            },
            |due| commands.iter_mut().zip(due).for_each(|(c, &u)| *c += u),
        );
    }

    /// One frame of the line: a recycled buffer of `len` filled by `fill` joins the queue, and
    /// the entry that is due (if any) is handed to `apply` and recycled.
    fn cycle(&mut self, len: usize, fill: impl FnOnce(&mut [f64]), apply: impl FnOnce(&[f64])) {
        let mut buf = self.spare.pop().unwrap_or_else(|| vec![0.0; len]);
        fill(&mut buf);
        self.queue.push_back(buf);
        if self.queue.len() >= self.delay {
            let due = self.queue.pop_front().expect("non-empty");
            apply(&due);
            self.spare.push(due);
        }
    }
}

/// The loop's controller.
#[derive(Debug)]
pub enum Controller {
    /// Open loop: the commands are this frame's increment.
    Open,
    /// Pure integrator with gain and delay.
    Integrator {
        /// Integrator gain `g`.
        gain: f64,
        /// The frames between a measurement and its correction.
        delay: DelayLine,
    },
    /// A controller per Fourier mode: the corrector receives its command spectrum's phase, which
    /// reaches the corrector `delay` frames after the measurement.
    Fourier {
        /// The per-mode law.
        law: Box<FourierController>,
        /// The frames between a measurement and its correction.
        delay: DelayLine,
        /// The pseudo-open-loop reconstruction, for the laws that need it.
        pol: Option<Box<PolPath>>,
    },
}

impl Controller {
    /// The controller of a loop's parameters.
    pub fn for_loop(params: &LoopParams) -> Self {
        match params.mode {
            LoopMode::Open => Controller::Open,
            LoopMode::Closed => Controller::Integrator {
                gain: params.gain,
                delay: DelayLine::new(params.delay_frames),
            },
        }
    }

    /// A Fourier controller of `law` for a loop of `delay_frames`, with the POL path `pol` when
    /// the law needs one ([`FourierController::needs_pol`]).
    pub fn fourier(law: FourierController, delay_frames: usize, pol: Option<PolPath>) -> Self {
        Controller::Fourier {
            law: Box::new(law),
            delay: DelayLine::new(delay_frames),
            pol: pol.map(Box::new),
        }
    }

    /// A Fourier controller's frame: the POL spectrum from the turbulence, the residual the sensor
    /// saw and its slopes, then the law on the estimate's spectrum. Nothing for the others.
    pub fn control_spectrum(
        &mut self,
        estimate: &mut Estimate<'_>,
        turbulence_m: &Array2<f64>,
        residual_m: &Array2<f64>,
        slopes: &Slopes,
        rng: &mut SimRng,
    ) {
        if let Controller::Fourier { law, pol, .. } = self {
            let z = pol
                .as_mut()
                .map(|p| p.reconstruct(turbulence_m, residual_m, slopes, rng));
            estimate.control(law, z);
        }
    }

    /// Applies this frame's `increment` to `commands`.
    pub fn update(&mut self, increment: &[f64], commands: &mut [f64]) {
        match self {
            Controller::Open => commands.copy_from_slice(increment),
            Controller::Integrator { gain, delay } => delay.push(increment, *gain, commands),
            Controller::Fourier { delay, .. } => delay.push_set(increment, commands),
        }
    }

    /// The law acting on the reconstructor's spectrum, for the Fourier controllers.
    pub fn spectral(&mut self) -> Option<&mut FourierController> {
        match self {
            Controller::Fourier { law, .. } => Some(law),
            _ => None,
        }
    }
}
