//! Controllers: what the loop does with a frame's command increment. Open loop applies it as it
//! is; the paper's closed loop integrates it with a pure delay (OOMAO's howto: `c ← c + g·u`, the
//! update reaching the corrector `delay` frames after its measurement).

use super::{LoopMode, LoopParams};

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

    /// Queues `gain·increment` and adds the update that is due into `commands`.
    pub fn push(&mut self, increment: &[f64], gain: f64, commands: &mut [f64]) {
        let mut buf = self
            .spare
            .pop()
            .unwrap_or_else(|| vec![0.0; increment.len()]);
        for (b, &r) in buf.iter_mut().zip(increment) {
            *b = r * gain;
        }
        self.queue.push_back(buf);
        if self.queue.len() >= self.delay {
            let update = self.queue.pop_front().expect("non-empty");
            for (c, &u) in commands.iter_mut().zip(&update) {
                *c += u;
            }
            self.spare.push(update);
        }
    }
}

/// The loop's controller.
#[derive(Debug, Clone)]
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

    /// Applies this frame's `increment` to `commands`.
    pub fn update(&mut self, increment: &[f64], commands: &mut [f64]) {
        match self {
            Controller::Open => commands.copy_from_slice(increment),
            Controller::Integrator { gain, delay } => delay.push(increment, *gain, commands),
        }
    }
}
