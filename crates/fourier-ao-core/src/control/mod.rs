//! The AO loop (paper §4), composed of parts behind interfaces and run in the order of the optical
//! path: atmosphere ([`Turbulence`]) → corrector ([`Corrector`]) → sensor ([`WaveFrontSensor`]) →
//! reconstructor ([`Reconstructor`]) → controller ([`Controller`]) → corrector, and the science
//! path ([`SciencePath`]) on the residual.
//!
//! Closed loop: pure integrator `c_{k+1} = c_k + g·u(s_{k+1−delay})` with a one-frame delay by
//! default (the slopes of the residual at frame k correct from frame k+1 on); the camera sees the
//! residual the sensor measured. Open loop: the sensor sees the turbulence and the camera the
//! turbulence minus this frame's reconstruction. OPD travels in metres; the sensor converts to
//! radians at its wavelength, the camera at its own.

pub mod controller;
mod frame;
mod lane;
mod noise;
mod output;
mod params;
pub mod spectral;

pub use controller::{Controller, DelayLine};
pub use frame::run;
pub use lane::{Lane, SciencePath};
pub use noise::loop_noise_propagation;
pub use output::{
    ControlSummary, FrameObserver, FrameView, LayerTriple, NoObserver, Products, RunOutput,
    Snapshot, StageTimes,
};
pub use params::{LoopMode, LoopParams};
pub use spectral::{ControllerKind, ControllerSpec, FourierController};

use crate::atmosphere::{NoTurbulence, Turbulence};
use crate::correct::{Corrector, Estimate, IdealCorrector, opd_per_rad_m};
use crate::metrics::{PetalMetric, PsdEstimator, masked_variance, masked_variance_pair};
use crate::param::{ParamError, require};
use crate::random::SimRng;
use crate::reconstruct::{ReconGrid, Reconstructor};
use crate::science::{CameraScratch, ScienceCamera};
use crate::wfs::{GeometricSh, LensletGeometry, Slopes, WaveFrontSensor};
use ndarray::Array2;
use std::f64::consts::PI;
use std::time::Instant;
