//! Experiment files (`experiments/*.toml`): plain serde data, one struct per physical object,
//! every field defaulting to the paper's Table 1 (see `paper_figures/README.md` for the choices
//! the paper leaves open). Unknown fields are errors.

use crate::atmosphere::AtmosphereSpec;
use crate::control::LoopParams;
use crate::reconstruct::FilterKind;
use crate::reconstruct::extension::GerchbergIterate;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Telescope, WFS and science camera (paper Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SystemSpec {
    pub diameter_m: f64,
    pub n_lenslets: usize,
    pub pixels_per_lenslet: usize,
    /// Central obstruction, fraction of the diameter.
    pub obstruction: f64,
    /// Minimum illuminated fraction of a valid lenslet.
    pub min_illumination: f64,
    pub frame_rate_hz: f64,
    pub wfs_band: String,
    pub science_band: String,
    pub magnitude: f64,
    pub throughput: f64,
    pub read_noise_e: f64,
    pub detector_pixels: usize,
    /// `"diffractive"` (photon + read noise) or `"geometric"` (noise-free d − d_px model).
    pub wfs: WfsKind,
    /// Photon and read noise on the diffractive WFS.
    pub noise: bool,
    /// CoG threshold in electrons (0 = none).
    pub threshold_e: f64,
    /// Science PSF zero padding (≥ 2).
    pub psf_pad: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WfsKind {
    Diffractive,
    Geometric,
}

impl Default for SystemSpec {
    fn default() -> Self {
        Self {
            diameter_m: 8.0,
            n_lenslets: 40,
            pixels_per_lenslet: 6,
            obstruction: 0.0,
            min_illumination: 0.5,
            frame_rate_hz: 1000.0,
            wfs_band: "V".into(),
            science_band: "K".into(),
            magnitude: 8.0,
            throughput: 1.0,
            read_noise_e: 2.0,
            detector_pixels: 6,
            wfs: WfsKind::Diffractive,
            noise: true,
            threshold_e: 0.0,
            psf_pad: 2,
        }
    }
}

/// Slope extension named in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExtensionName {
    None,
    Hudgin,
    Edge,
    Gerchberg,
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
    pub extension: ExtensionName,
    /// Gerchberg iterations (ignored by the other extensions).
    pub iterations: usize,
    /// Gerchberg iterate kept between iterations: `"complex"` (the authors' code, default) or
    /// `"real"` (Algorithm 1 read literally: packed, half the transforms).
    pub gerchberg_iterate: GerchbergIterate,
    /// Extension window n (grid N = nL + 2n, must be even).
    pub window: usize,
    pub periodic: bool,
    pub global_waffle: bool,
    pub local_waffle: bool,
    /// MMSE weight γ of Eq. 3 with the WFS's analytic noise variance (0 = least squares).
    pub gamma: f64,
    pub aliasing_gain: f64,
}

impl Default for ReconstructorSpec {
    fn default() -> Self {
        Self {
            kind: ReconKind::Fourier,
            filter: FilterKind::Rigaut,
            extension: ExtensionName::Gerchberg,
            iterations: 2,
            gerchberg_iterate: GerchbergIterate::Complex,
            window: 3,
            periodic: false,
            global_waffle: false,
            local_waffle: false,
            gamma: 0.0,
            aliasing_gain: 1.0,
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
    /// Exact noise-propagation coefficient of the reconstructor (once per sweep point).
    pub eta: bool,
    /// Closed-loop noise propagation measured through the loop (per seed).
    pub loop_eta: bool,
    /// Keep the measured and extended slopes of the first exposure frame.
    pub snapshot: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            rerun: true,
            log_every: 25,
            psf: false,
            psd: false,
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointConfig {
    #[serde(default)]
    pub system: SystemSpec,
    #[serde(default)]
    pub atmosphere: AtmosphereSpec,
    #[serde(default)]
    pub reconstructor: ReconstructorSpec,
    #[serde(default, rename = "loop")]
    pub loop_: LoopSpec,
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
    pub system: SystemSpec,
    #[serde(default)]
    pub atmosphere: AtmosphereSpec,
    #[serde(default)]
    pub reconstructor: ReconstructorSpec,
    #[serde(default, rename = "loop")]
    pub loop_: LoopSpec,
    #[serde(default)]
    pub outputs: OutputSpec,
    #[serde(default)]
    pub sweep: BTreeMap<String, Vec<toml::Value>>,
    #[serde(default, rename = "case")]
    pub cases: Vec<CaseSpec>,
    #[serde(default)]
    pub quick: QuickSpec,
}

fn default_seeds() -> u64 {
    10
}
