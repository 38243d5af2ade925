//! Control in the Fourier domain (fourier-control.md): the reconstructor's phase spectrum on the
//! extended grid is this frame's error `e_k(t)`; a controller per mode turns it into the command
//! spectrum `u_k(t)` before the inverse transform, and the corrector receives the phase of `u`.
//! Laws: a leaky integrator (one gain, the bootstrap of the others), OFC (one gain per mode from
//! its POL PSD, [`ofc`]) and PFC (a Kalman predictor per mode from the identified wind layers,
//! [`kalman`], [`identify`]). Hermitian symmetry is kept: coefficients are computed on one bin of
//! each `±k` pair and mirrored conjugate; bins that are their own pair (piston, the Nyquist
//! lines, [`ModeGrid`]) take real gains and no rotation; piston has gain 0.
//!
//! PFC's predictors run in closed-loop form: a mode's disturbance is this frame's error plus the
//! command that made this frame's correction, `z̃ = e + u(t − d)`, and the predictor's output is
//! the command. Fed the telemetry's slope-space pseudo-open loop instead (`open_loop_prediction`),
//! a predictor is an open-loop controller: every error of the reconstruct-and-apply path stays
//! uncorrected, and those lie along the wind. A supervisor returns a predicted mode to its
//! integrator when its running `|e|²` outgrows the replay's forecast 4 times;
//! a mode the replay rejects, or with no OFC gain (unseen), keeps its integrator.

mod estimate;
pub mod identify;
pub mod kalman;
pub mod modes;
pub mod ofc;
pub mod pol;
mod spec;
pub mod telemetry;

pub use identify::Layer;
pub use modes::ModeGrid;
pub use spec::{ControllerKind, ControllerSpec, MAX_DELAY_FRAMES};

use crate::reconstruct::ReconGrid;
use kalman::ModePredictor;
use num_complex::Complex64;
use std::collections::VecDeque;
use telemetry::Telemetry;

/// What the controller found at its last estimate (for the run's outputs).
#[derive(Debug, Clone, Default)]
pub struct ControlReport {
    /// Estimates made.
    pub estimates: usize,
    /// Wall time of all estimates, s.
    pub estimate_s: f64,
    /// The identified layers (PFC).
    pub layers: Vec<Layer>,
    /// Every estimate's layers with the frame it was made at (PFC): how the identification
    /// follows a changing wind.
    pub layer_history: Vec<(usize, Vec<Layer>)>,
    /// Canonical modes run by a predictor (PFC).
    pub predicted_modes: usize,
    /// Canonical modes controlled (non-zero gain or a predictor).
    pub controlled_modes: usize,
    /// Predicted modes the supervisor returned to their integrator, over the run.
    pub reverted_modes: usize,
}

/// Frames of the supervisor's running mean of a predicted mode's `|e|²`.
const SUPERVISOR_FRAMES: f64 = 50.0;
/// A predicted mode whose running `|e|²` exceeds its forecast this many times is reverted.
const SUPERVISOR_FACTOR: f64 = 4.0;

/// A controller acting per Fourier mode on the reconstruction grid.
#[derive(Debug, Clone)]
pub struct FourierController {
    modes: ModeGrid,
    spec: ControllerSpec,
    delay: usize,
    frame_s: f64,
    /// Integrator gain per bin (`N²`; the leaky law, OFC, and PFC's modes without a predictor).
    gains: Vec<f64>,
    /// PFC: the predictor of each canonical position (`None`: that mode integrates).
    predictors: Vec<Option<Box<ModePredictor>>>,
    /// PFC: per predicted mode, the error its replay foresaw and the running mean of `|e|²` the
    /// loop measures (the supervisor's watch: a mode whose error outgrows the forecast
    /// [`SUPERVISOR_FACTOR`] times returns to its integrator until the next estimate).
    watch: Vec<(f64, f64)>,
    /// `u(t − d) … u(t − 1)`, oldest first (`N²` each).
    history: VecDeque<Vec<Complex64>>,
    /// The POL frames of the canonical modes (OFC, PFC).
    telemetry: Option<Telemetry>,
    /// This frame's POL of the canonical modes.
    pol: Vec<Complex64>,
    frame: usize,
    report: ControlReport,
}

impl FourierController {
    /// The controller of `spec` on `grid`'s bins, bootstrapped as an integrator of `gain`, for a
    /// loop of `delay` frames at `frame_s` seconds per frame.
    pub fn new(
        spec: &ControllerSpec,
        grid: &ReconGrid,
        gain: f64,
        delay: usize,
        frame_s: f64,
    ) -> Self {
        let modes = ModeGrid::new(grid);
        let (n2, nc) = (modes.len(), modes.canonical().len());
        let mut gains = vec![gain; n2];
        gains[modes.piston()] = 0.0;
        let telemetry = matches!(spec.kind, ControllerKind::Ofc | ControllerKind::Pfc)
            .then(|| Telemetry::new(modes.canonical().len(), spec.telemetry_frames));
        let zero = Complex64::new(0.0, 0.0);
        Self {
            predictors: vec![None; nc],
            watch: vec![(0.0, 0.0); nc],
            history: (0..delay.max(1)).map(|_| vec![zero; n2]).collect(),
            modes,
            spec: spec.clone(),
            delay: delay.max(1),
            frame_s,
            gains,
            telemetry,
            pol: Vec::new(),
            frame: 0,
            report: ControlReport::default(),
        }
    }

    /// The grid's modes.
    pub fn modes(&self) -> &ModeGrid {
        &self.modes
    }

    /// The integrator gain of each bin (`N²`, transposed layout).
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// What the last estimate found.
    pub fn report(&self) -> &ControlReport {
        &self.report
    }

    /// Whether the law needs the pseudo-open-loop spectrum each frame ([`pol::PolPath`]).
    pub fn needs_pol(&self) -> bool {
        self.telemetry.is_some() && !self.spec.spectrum_telemetry
    }

    /// One frame: `spectrum` holds this frame's reconstruction `e(t)` (`N²`, transposed layout,
    /// radians) and is replaced by the command `u(t)`; `pol` is this frame's pseudo-open-loop
    /// spectrum (same layout), which OFC and PFC need unless they form it on the spectrum
    /// (`spectrum_telemetry`).
    pub fn step(&mut self, spectrum: &mut [Complex64], pol: Option<&[Complex64]>) {
        self.modes.hermitise(spectrum);
        if let Some(t) = &mut self.telemetry {
            let m = &self.modes;
            self.pol.clear();
            match pol {
                Some(z) => self
                    .pol
                    .extend(m.canonical().iter().map(|&i| m.hermitian_part(z, i))),
                // the spectrum form: this frame's error plus the command that made its correction
                None => {
                    let u = self.history.front().expect("delay ≥ 1");
                    self.pol.extend(
                        m.canonical()
                            .iter()
                            .map(|&i| m.hermitian_part(spectrum, i) + m.hermitian_part(u, i)),
                    );
                }
            }
            t.push(self.pol.iter().copied());
        }
        self.frame += 1;
        let due = self.frame.is_multiple_of(self.spec.update_every_frames);
        if due && self.telemetry.as_ref().is_some_and(Telemetry::full) {
            let t0 = std::time::Instant::now();
            self.estimate();
            self.report.estimate_s += t0.elapsed().as_secs_f64();
            self.report.estimates += 1;
        }
        // u(t − d) is recycled as u(t): each ±k pair is read before it is written
        let mut u = self.history.pop_front().expect("delay ≥ 1");
        let last = self.history.back();
        let leak = self.spec.leak;
        for (pos, &i) in self.modes.canonical().iter().enumerate() {
            let e = spectrum[i];
            if self.predictors[pos].is_some() {
                let w = &mut self.watch[pos];
                w.1 += (e.norm_sqr() - w.1) / SUPERVISOR_FRAMES;
                if w.1 > SUPERVISOR_FACTOR * w.0 {
                    self.predictors[pos] = None;
                    self.report.reverted_modes += 1;
                }
            }
            let v = match &mut self.predictors[pos] {
                // closed-loop form: the disturbance is this frame's error plus the command
                // that made this frame's correction, `z̃ = e + u(t − d)`
                Some(p) if self.spec.open_loop_prediction => p.step(self.pol[pos]),
                Some(p) => p.step(e + u[i]),
                None => last.map_or(u[i], |l| l[i]) * leak + e * self.gains[i],
            };
            let j = self.modes.conjugate(i);
            u[i] = v;
            if i != j {
                u[j] = v.conj();
            }
        }
        spectrum.copy_from_slice(&u);
        self.history.push_back(u);
    }
}
