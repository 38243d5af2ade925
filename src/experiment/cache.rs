//! The on-disk cache under an output folder: the model version, the keys (hashes of the physics
//! a result depends on) and the paths of job records, their PSFs, exact η values and calibrated
//! interaction matrices, and what a plan lacks of it. The runner and the calibration both key
//! their files here, so a change to a key is a change to this file alone.

use super::plan::{Plan, Point};
use super::spec::{CorrectorSpec, DEFAULT_STROKE_M, PointConfig};
use crate::control::ControllerKind;
use crate::correct::dm::DmProjection;
use crate::random::fnv1a;
use std::path::{Path, PathBuf};

/// Bump when the model changes on purpose: invalidates every cached job. Model 3: vectorised
/// phasors, SH spot kernel, transposed-layout FFTs and Hermitian-packed pupil interpolation (the
/// same physics, results equal to rounding and a different Poisson draw where rounding moves a
/// cumulative sum across the uniform). Model 4: the Poisson search's `e^{−λ}` from a vectorised
/// exponential (within 2 ulp of libm); results equal to model 2 to 10⁻¹⁵.
pub const MODEL_VERSION: &str = "fourier-ao model 4";

/// Configuration text that determines a job's numbers (recording options excluded). The calibrated
/// MVM's stroke is written as used (the default when not given), so that a record computed under
/// an earlier default is never taken for one of today's. Three changes of the model since model 4
/// are marked on the records they concern, so those alone are computed again: a wind scaled above
/// 1 (its screens are sized for the scaled wind; they wrapped around before), PFC (its
/// predictors run in closed-loop form, with a supervisor; its layers are searched on the
/// directional likelihood and its gains solved by doubling) and collocation on a lattice without
/// slaved seams (`G` factored itself instead of `BᵀB`).
fn physics_text(c: &PointConfig) -> String {
    let mut c = c.clone();
    c.outputs.rerun = false;
    c.outputs.log_every = 1;
    if let CorrectorSpec::Dm {
        projection: DmProjection::CalibratedMvm,
        stroke_m,
        ..
    } = &mut c.corrector
    {
        stroke_m.get_or_insert(DEFAULT_STROKE_M);
    }
    let mut text = serde_json::to_string(&c).expect("serialisable");
    if c.atmosphere.wind_scale > 1.0 {
        text += " screens sized for the scaled wind";
    }
    if let CorrectorSpec::Dm {
        layout,
        projection,
        slave_seams,
        ..
    } = &c.corrector
        && !layout.is_fried()
    {
        if matches!(
            projection,
            DmProjection::Deconvolution | DmProjection::Sampling
        ) {
            text += " lattice: the phase at the actuators from the spectrum padded to a smooth size (Keys weights of the screens)";
        }
        if *projection == DmProjection::Deconvolution && !slave_seams {
            text += " collocation: G factored itself";
        }
    }
    if c.controller.kind == ControllerKind::Pfc {
        text += " pfc: closed-loop form, supervisor; directional layer search, doubling Riccati";
    }
    text
}

/// A job's key: the model version, the random stream, its physics and its seed.
pub fn job_hash(plan: &Plan, c: &PointConfig, seed: u64) -> String {
    format!(
        "{:016x}",
        fnv1a(&[
            MODEL_VERSION.as_bytes(),
            plan.stream.as_bytes(),
            physics_text(c).as_bytes(),
            &seed.to_le_bytes()
        ])
    )
}

/// The folder of a plan's job records (one per random stream, shared by the experiments on it).
pub fn job_dir(out: &Path, plan: &Plan) -> PathBuf {
    out.join("cache").join(&plan.stream)
}

/// Cache record of one job in `dir` (its PSF beside it, [`psf_path`]).
pub fn job_path(dir: &Path, plan: &Plan, c: &PointConfig, seed: u64) -> PathBuf {
    dir.join(format!("{}.json", job_hash(plan, c, seed)))
}

/// The long-exposure PSF stored beside a job record.
pub fn psf_path(job: &Path) -> PathBuf {
    job.with_extension("psf.npy")
}

/// The residual's 2-D PSD beside a job record.
pub fn psd_2d_path(job: &Path) -> PathBuf {
    job.with_extension("psd2d.npy")
}

/// Cache file of a point's exact η (keyed by what η depends on: pupil, sensor, source, frame
/// rate, r0 and reconstructor).
pub fn eta_path(out: &Path, p: &Point) -> anyhow::Result<PathBuf> {
    let c = &p.config;
    let key = fnv1a(&[
        MODEL_VERSION.as_bytes(),
        b"eta",
        serde_json::to_string(&(
            &c.telescope,
            &c.wfs,
            &c.source,
            &c.loop_.frame_rate_hz,
            &c.atmosphere.r0_m,
            &c.reconstructor,
        ))?
        .as_bytes(),
    ]);
    Ok(out
        .join("cache")
        .join("eta")
        .join(format!("{key:016x}.json")))
}

/// The hash of what the interaction matrix depends on.
pub fn interaction_key(p: &Point, stroke_m: f64) -> String {
    let c = &p.config;
    let (coupling, valid) = match &c.corrector {
        CorrectorSpec::Dm {
            coupling, valid, ..
        } => (*coupling, *valid),
        _ => (0.0, Default::default()),
    };
    let mut text = serde_json::json!({
        "telescope": c.telescope,
        "wfs": c.wfs,
        "source": c.source,
        "frame_rate_hz": c.loop_.frame_rate_hz,
        "coupling": coupling,
        "valid": valid,
        "stroke_m": stroke_m,
    });
    // A lattice mirror adds its layout (the Fried DM's key is unchanged).
    if let CorrectorSpec::Dm {
        layout,
        pitch_m,
        rotation_deg,
        margin_pitches,
        slave_seams,
        ..
    } = &c.corrector
        && !layout.is_fried()
    {
        text["layout"] = serde_json::json!({
            "layout": layout,
            "pitch_m": pitch_m,
            "rotation_deg": rotation_deg,
            "margin_pitches": margin_pitches,
            "slave_seams": slave_seams,
        });
    }
    let text = text.to_string();
    format!(
        "{:016x}",
        fnv1a(&[MODEL_VERSION.as_bytes(), b"push-pull", text.as_bytes()])
    )
}

/// The calibration cache folder under an output folder.
pub fn calibration_dir(out: &Path) -> PathBuf {
    out.join("cache").join("calibration")
}

/// What the cache under an output folder lacks of a plan, as readable labels in plan order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Missing {
    /// Jobs (`experiment: label seed S`) whose record, or whose PSF where one is kept, is absent.
    pub jobs: Vec<String>,
    /// Points (`experiment: η of label`) whose exact η is asked for and absent.
    pub etas: Vec<String>,
}

impl Missing {
    pub fn is_empty(&self) -> bool {
        self.jobs.is_empty() && self.etas.is_empty()
    }

    pub fn extend(&mut self, other: Missing) {
        self.jobs.extend(other.jobs);
        self.etas.extend(other.etas);
    }

    /// `""`, or `" and M η values"` to follow a count of jobs.
    pub fn eta_suffix(&self) -> String {
        match self.etas.len() {
            0 => String::new(),
            m => format!(" and {m} η values"),
        }
    }

    /// Every label, jobs first.
    pub fn labels(&self) -> impl Iterator<Item = &str> {
        self.jobs.iter().chain(&self.etas).map(|s| s.as_str())
    }
}

/// The jobs of `plan` not in the cache under `out`, and the points whose η is missing.
pub fn missing_jobs(plan: &Plan, out: &Path) -> anyhow::Result<Missing> {
    let dir = job_dir(out, plan);
    let mut missing = Missing::default();
    for p in &plan.points {
        if p.config.outputs.eta && !eta_path(out, p)?.exists() {
            missing
                .etas
                .push(format!("{}: η of {}", plan.name, p.label()));
        }
    }
    for &seed in &plan.seeds {
        for p in &plan.points {
            let path = job_path(&dir, plan, &p.config, seed);
            let psf_ok = (!p.config.outputs.psf || psf_path(&path).exists())
                && (!p.config.outputs.psd_2d || psd_2d_path(&path).exists());
            if !(path.exists() && psf_ok) {
                missing
                    .jobs
                    .push(format!("{}: {} seed {seed}", plan.name, p.label()));
            }
        }
    }
    Ok(missing)
}
