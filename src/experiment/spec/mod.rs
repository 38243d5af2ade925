//! Experiment files (`experiments/*.toml`): plain serde data, one table per part of the optical
//! path, every field defaulting to the paper's Table 1 (see `paper_figures/README.md` for the
//! choices the paper leaves open). Unknown fields are errors.
//!
//! ```toml
//! [telescope]      # diameter_m, pupil = { shape = "circle" | "vlt" | "elt" | "elt-mini", … },
//!                  # petal_piston = { sector, opd_m }
//! [wfs]            # kind, n_lenslets, pixels_per_lenslet, min_illumination, band, detector_pixels,
//!                  # read_noise_e, noise, threshold_e, threshold_relative,
//!                  # pixel_scale_lambda_over_d, throughput
//! [source]         # magnitude (in the WFS band)
//! [science]        # band, psf_pad, coronagraph
//! [atmosphere]     # r0_m, r0_wavelength_m, outer_scale_m, layers, subharmonics
//! [reconstructor]  # kind, filter, extension, window, periodic, waffle filters, gamma
//! [corrector]      # kind ("ideal": the paper's no-DM loop)
//! [loop]           # mode, gain, delay_frames, warmup_frames, exposure_frames, frame_stride, frame_rate_hz
//! [controller]     # kind ("integrator": the paper's; "leaky", "ofc", "pfc" per Fourier mode), leak,
//!                  # update_every_frames, telemetry_frames, psd_frames, max_gain, gain_rate, layers,
//!                  # max_wind_m_per_s, wind_step_m_per_s, min_likelihood
//! [outputs]        # rerun, log_every, psf, psd, eta, loop_eta, snapshot
//! ```

mod controller;
pub mod dm;
mod wfs;

use crate::atmosphere::AtmosphereSpec;
use crate::control::{ControllerSpec, LoopParams};
use crate::correct::calibration::SvdTruncation;
use crate::correct::dm::DmProjection;
use crate::optics::PupilShape;
use crate::reconstruct::extension::DEFAULT_GERCHBERG_ITERATIONS;
use crate::reconstruct::{Extension, FilterKind, GerchbergIterate};
use crate::science::Coronagraph;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The telescope: the lenslet array's extent and the pupil shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TelescopeSpec {
    /// Extent of the lenslet array and of the pupil grid, metres (paper: the 8 m pupil
    /// diameter). The circle spans it; the other shapes have their own size in metres and must
    /// fit (`pupil.outer_diameter_m()`).
    pub diameter_m: f64,
    pub pupil: PupilShape,
    /// A static piston added to one petal of the pupil (what the sensor can and cannot see).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub petal_piston: Option<PetalPiston>,
}

/// A static OPD piston on one pupil fragment between spiders.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PetalPiston {
    /// The petal, `0..` its number (counter-clockwise from the first spider arm).
    pub sector: usize,
    /// OPD, metres.
    pub opd_m: f64,
}

impl Default for TelescopeSpec {
    fn default() -> Self {
        Self {
            diameter_m: 8.0,
            pupil: PupilShape::default(),
            petal_piston: None,
        }
    }
}

pub use wfs::{PyramidSpec, SensorKind, WfsSpec};

/// The guide star.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SourceSpec {
    /// Magnitude in the WFS band (paper: 8).
    pub magnitude: f64,
}

impl Default for SourceSpec {
    fn default() -> Self {
        Self { magnitude: 8.0 }
    }
}

/// The science camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScienceSpec {
    /// Photometric band of the camera (paper: K).
    pub band: String,
    /// PSF zero padding (≥ 1; 2 is Nyquist sampling).
    pub psf_pad: usize,
    /// `"none"` (default) or `"perfect"`: the accumulated image (`outputs.psf`) is then the raw
    /// contrast behind a perfect coronagraph, and the PSF-based Strehl ratios are not given.
    #[serde(skip_serializing_if = "Coronagraph::is_none")]
    pub coronagraph: Coronagraph,
}

impl ScienceSpec {
    /// The camera's ranges; `psf` says whether the run accumulates the image. `Err((field, why))`.
    pub fn check(&self, psf: bool) -> Result<(), (String, String)> {
        crate::science::check_psf_pad(self.psf_pad)
            .map_err(|e| (format!("science.{}", e.field), e.message))?;
        if !self.coronagraph.is_none() && !psf {
            return Err((
                "science.coronagraph".into(),
                "needs outputs.psf = true (the coronagraphic image is the accumulated image)"
                    .into(),
            ));
        }
        Ok(())
    }
}

impl Default for ScienceSpec {
    fn default() -> Self {
        Self {
            band: "K".into(),
            psf_pad: 2,
            coronagraph: Coronagraph::None,
        }
    }
}

/// The corrector: one variant (and one build arm in `experiment::build`) per kind.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum CorrectorSpec {
    /// The paper's loop without a deformable mirror: the accumulated reconstruction itself is
    /// subtracted on the pupil grid.
    #[default]
    Ideal,
    /// No correction: the residual is the turbulence (the error budget's fitting run).
    None,
    /// A Fried-geometry deformable mirror (`nL + 1` actuators per side on the lenslet corners,
    /// Gaussian influence functions of `coupling` at one pitch, transmissive `OPD = Σ aᵢ IFᵢ`):
    /// each frame's pupil estimate is fitted by least squares on the valid actuators
    /// (`valid = "corners"`, OOMAO's rule, or `"radius"`, OOPAO's).
    Dm {
        #[serde(default = "default_coupling")]
        coupling: f64,
        #[serde(default)]
        valid: DmValidRule,
        /// `"least-squares"` (default), `"deconvolution"`, `"fourier-least-squares"`, or
        /// `"calibrated-mvm"` (push–pull interaction matrix on the noise-free sensor, truncated
        /// SVD, slopes → commands; the reconstructor is not used for the commands).
        #[serde(default, skip_serializing_if = "is_default_projection")]
        projection: DmProjection,
        /// Calibrated MVM: push–pull stroke, metres of OPD (default 1e-8).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        stroke_m: Option<f64>,
        /// Calibrated MVM: keep singular values above this fraction of the largest (default
        /// 1/30 when `svd_drop` is not given).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        svd_threshold: Option<f64>,
        /// Calibrated MVM: drop this many of the smallest singular values instead.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        svd_drop: Option<usize>,
        /// Where the actuators sit: `"fried"` (default, the lenslet corners), `"triangular"`,
        /// `"m4-like"` or `{ file = "actuators.npy" }` (`N × 2`, metres about the centre).
        #[serde(default, skip_serializing_if = "dm::LayoutSpec::is_fried")]
        layout: dm::LayoutSpec,
        /// Lattice layouts: nearest-neighbour pitch, m (default: one actuator per lenslet area,
        /// `d·√(2/√3)`; a file's median nearest-neighbour distance). `coupling` is the
        /// influence at this pitch.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pitch_m: Option<f64>,
        /// Lattice layouts: clocking, degrees counter-clockwise.
        #[serde(default, skip_serializing_if = "is_zero")]
        rotation_deg: f64,
        /// Lattice layouts: keep an actuator within this many pitches of a lit pupil pixel
        /// (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        margin_pitches: Option<f64>,
        /// M4-like: one command for each pair of actuators facing each other across a seam.
        #[serde(default, skip_serializing_if = "is_false")]
        slave_seams: bool,
        /// M4-like: set each petal's piston in every increment so that the increment is
        /// continuous across the seams (the pistons a sensor behind the spiders cannot see).
        #[serde(default, skip_serializing_if = "is_false")]
        stitch_petals: bool,
    },
}

/// The push–pull stroke when none is given, metres of OPD (λ/55 at 550 nm, the OOPAO script's).
/// On a binary pupil with 1-pixel spiders under a thresholded centre of gravity it linearises the
/// lenslets the spiders cut where no loop runs (ext-dm-pupils: the VLT UT3 MVM loses 2.5 K-Strehl
/// points that 50 nm keeps, but ELT-mini's loses 3.6 more at 50 nm; `health` advises).
pub const DEFAULT_STROKE_M: f64 = 1e-8;
/// The SVD threshold when neither `svd_threshold` nor `svd_drop` is given (OOPAO SPHERE-like).
pub const DEFAULT_SVD_THRESHOLD: f64 = 1.0 / 30.0;

/// The calibrated MVM's truncation from `[corrector]`: `svd_drop` when given, else
/// `svd_threshold` (default [`DEFAULT_SVD_THRESHOLD`]).
pub fn svd_truncation(svd_threshold: Option<f64>, svd_drop: Option<usize>) -> SvdTruncation {
    match svd_drop {
        Some(n) => SvdTruncation::Drop(n),
        None => SvdTruncation::MinRatio(svd_threshold.unwrap_or(DEFAULT_SVD_THRESHOLD)),
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_false(v: &bool) -> bool {
    !*v
}

fn is_default_projection(p: &DmProjection) -> bool {
    *p == DmProjection::default()
}

/// Which DM actuators are driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DmValidRule {
    /// Corners of valid lenslets (OOMAO).
    #[default]
    Corners,
    /// Within `D/2 + 0.7533 d` of the centre and outside the obstruction (OOPAO).
    Radius,
}

fn default_coupling() -> f64 {
    0.35
}

/// Fourier reconstructor, or the dense least-squares MVM on the same slope model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReconKind {
    Fourier,
    Mvm,
}

/// The reconstructor of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReconstructorSpec {
    /// `"fourier"` (default) or `"mvm"`: a dense pseudo-inverse of the filter's slope model on the
    /// corners of the valid lenslets (extension and periodic condition do not apply).
    pub kind: ReconKind,
    pub filter: FilterKind,
    /// `"none"`, `"hudgin"`, `"edge"`, `"gerchberg"` or
    /// `{ method = "gerchberg", iterations = 2, iterate = "complex" }` (the iterate kept between
    /// iterations: `"complex"` as the authors' code, `"real"` packed, half the transforms).
    pub extension: Extension,
    /// Extension window n (grid N = nL + 2n, must be even).
    pub window: usize,
    pub periodic: bool,
    pub global_waffle: bool,
    pub local_waffle: bool,
    /// MMSE weight γ of Eq. 3 with the WFS's analytic noise variance (0 = least squares).
    pub gamma: f64,
    /// Gain of the anti-alias filter's aliasing term.
    pub aliasing_gain: f64,
    /// Gerchberg re-insertion mask (OOMAO `GerchbergMask`): re-insert the measured slopes only of
    /// valid lenslets with at least this share of the brightest lenslet's light, and re-estimate
    /// the others (partial, spider-touched). Unset: every valid lenslet (the paper's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gerchberg_min_illumination: Option<f64>,
}

impl Default for ReconstructorSpec {
    fn default() -> Self {
        Self {
            kind: ReconKind::Fourier,
            filter: FilterKind::Rigaut,
            extension: Extension::Gerchberg {
                iterations: DEFAULT_GERCHBERG_ITERATIONS,
                iterate: GerchbergIterate::Complex,
            },
            window: 3,
            periodic: false,
            global_waffle: false,
            local_waffle: false,
            gamma: 0.0,
            aliasing_gain: 1.0,
            gerchberg_min_illumination: None,
        }
    }
}

/// Loop settings as written in files (`[loop]`): the loop engine's own parameters.
pub type LoopSpec = LoopParams;

/// What each run records beyond its scalars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Write a Rerun recording per run.
    pub rerun: bool,
    /// Log images every this many frames.
    pub log_every: usize,
    /// Accumulate the long-exposure PSF.
    pub psf: bool,
    /// Accumulate residual and turbulent PSDs.
    pub psd: bool,
    /// Keep the residual's 2-D PSD beside the record (needs `psd`).
    #[serde(skip_serializing_if = "is_false")]
    pub psd_2d: bool,
    /// Exact noise-propagation coefficient of the reconstructor (once per sweep point).
    pub eta: bool,
    /// Closed-loop noise propagation measured through the loop (per seed).
    pub loop_eta: bool,
    /// Keep the measured and extended slopes of the first exposure frame.
    pub snapshot: bool,
}

impl OutputSpec {
    /// The outputs' dependencies. `Err((field, why))`.
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.psd_2d && !self.psd {
            return Err(("outputs.psd_2d".into(), "needs outputs.psd = true".into()));
        }
        Ok(())
    }
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            rerun: true,
            log_every: 25,
            psf: false,
            psd: false,
            psd_2d: false,
            eta: false,
            loop_eta: false,
            snapshot: false,
        }
    }
}

/// Reduced settings applied by `--quick`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickSpec {
    pub seeds: Option<u64>,
    pub warmup_frames: Option<usize>,
    pub exposure_frames: Option<usize>,
}

impl Default for QuickSpec {
    fn default() -> Self {
        Self {
            seeds: Some(2),
            warmup_frames: Some(20),
            exposure_frames: Some(40),
        }
    }
}

/// One resolved configuration (a sweep point): everything a run depends on except its seed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointConfig {
    #[serde(default)]
    pub telescope: TelescopeSpec,
    #[serde(default)]
    pub wfs: WfsSpec,
    #[serde(default)]
    pub source: SourceSpec,
    #[serde(default)]
    pub science: ScienceSpec,
    #[serde(default)]
    pub atmosphere: AtmosphereSpec,
    #[serde(default)]
    pub reconstructor: ReconstructorSpec,
    #[serde(default)]
    pub corrector: CorrectorSpec,
    #[serde(default, rename = "loop")]
    pub loop_: LoopSpec,
    /// The controller (left out when it is the paper's integrator, so older points keep their keys).
    #[serde(default, skip_serializing_if = "ControllerSpec::is_default")]
    pub controller: ControllerSpec,
    #[serde(default)]
    pub outputs: OutputSpec,
}

/// One `[[case]]`: fixed overrides and its own cartesian sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    pub label: String,
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    #[serde(default)]
    pub sweep: BTreeMap<String, Vec<toml::Value>>,
}

/// The top level of an experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Number of seeds (0, 1, … seeds − 1).
    #[serde(default = "default_seeds")]
    pub seeds: u64,
    /// Key of the random streams (default: `name`); experiments sharing it and a configuration
    /// share results.
    #[serde(default)]
    pub stream: Option<String>,
    #[serde(default)]
    pub telescope: TelescopeSpec,
    #[serde(default)]
    pub wfs: WfsSpec,
    #[serde(default)]
    pub source: SourceSpec,
    #[serde(default)]
    pub science: ScienceSpec,
    #[serde(default)]
    pub atmosphere: AtmosphereSpec,
    #[serde(default)]
    pub reconstructor: ReconstructorSpec,
    #[serde(default)]
    pub corrector: CorrectorSpec,
    #[serde(default, rename = "loop")]
    pub loop_: LoopSpec,
    #[serde(default)]
    pub controller: ControllerSpec,
    #[serde(default)]
    pub outputs: OutputSpec,
    #[serde(default)]
    pub sweep: BTreeMap<String, Vec<toml::Value>>,
    #[serde(default, rename = "case")]
    pub cases: Vec<CaseSpec>,
    #[serde(default)]
    pub quick: QuickSpec,
}

impl ExperimentFile {
    /// The file's base configuration (every sweep point starts from it).
    pub fn base(&self) -> PointConfig {
        PointConfig {
            telescope: self.telescope.clone(),
            wfs: self.wfs.clone(),
            source: self.source.clone(),
            science: self.science.clone(),
            atmosphere: self.atmosphere.clone(),
            reconstructor: self.reconstructor.clone(),
            corrector: self.corrector.clone(),
            loop_: self.loop_,
            controller: self.controller.clone(),
            outputs: self.outputs.clone(),
        }
    }
}

fn default_seeds() -> u64 {
    10
}
