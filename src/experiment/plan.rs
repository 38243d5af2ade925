//! Experiment file → validated [`Plan`]: sweep points (cases × cartesian sweeps) × seeds. The
//! only place that validates; if a `Plan` exists, every point builds.

use super::spec::{ExperimentFile, ExtensionName, PointConfig, WfsKind};
use crate::control::LoopMode;
use crate::optics::photometry::band_by_name;
use crate::wfs::MAX_SPOT_SIDE;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Bad experiment input: names the file, the line where known, and the field.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ConfigError {
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}:{line}: field `{field}`: {message}")]
    Field {
        file: String,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{0}")]
    Other(String),
}

/// One sweep point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub index: usize,
    pub case: String,
    /// `key=value` overrides that define the point (case `set` and sweep values).
    pub overrides: Vec<(String, String)>,
    pub config: PointConfig,
}

impl Point {
    /// Short label, e.g. `gerchberg iterations=2 window=3`.
    pub fn label(&self) -> String {
        let mut parts = vec![self.case.clone()];
        for (k, v) in &self.overrides {
            let short = k.rsplit('.').next().unwrap_or(k);
            parts.push(format!("{short}={v}"));
        }
        parts.join(" ")
    }

    /// File-name-safe label.
    pub fn slug(&self) -> String {
        self.label()
            .replace([' ', '='], "_")
            .replace(['/', '"', '\''], "")
    }
}

/// A validated experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub name: String,
    pub description: String,
    pub stream: String,
    pub file: String,
    pub seeds: Vec<u64>,
    pub points: Vec<Point>,
}

/// A case as expanded: label, fixed overrides, cartesian sweep.
type Case = (
    String,
    Vec<(String, toml::Value)>,
    BTreeMap<String, Vec<toml::Value>>,
);

/// Line (1-based) of the first `key =` in `text`, for error messages.
fn line_of(text: &str, key: &str) -> usize {
    let bare = key.rsplit('.').next().unwrap_or(key);
    text.lines()
        .position(|l| {
            let t = l.trim_start().trim_start_matches('"');
            t.starts_with(key)
                || t.starts_with(bare) && t[bare.len()..].trim_start().starts_with(['=', '"'])
        })
        .map_or(0, |i| i + 1)
}

/// Sets `path` (dotted) in a TOML table, creating tables on the way.
fn set_path(root: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().ok_or("empty key")?;
    let mut t = root;
    for p in parts {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Cartesian product of a sweep table, in key order then value order.
fn cartesian(sweep: &BTreeMap<String, Vec<toml::Value>>) -> Vec<Vec<(String, toml::Value)>> {
    let mut out: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for (k, vals) in sweep {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                vals.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push((k.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    out
}

impl Plan {
    /// Parses and validates an experiment file's text. `quick` applies its `[quick]` reductions;
    /// `seeds` overrides the number of seeds.
    pub fn from_toml(
        text: &str,
        file: &str,
        quick: bool,
        seeds: Option<u64>,
    ) -> Result<Self, ConfigError> {
        let parsed: ExperimentFile = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().replace('\n', " | "),
        })?;
        let base = PointConfig {
            system: parsed.system.clone(),
            atmosphere: parsed.atmosphere.clone(),
            reconstructor: parsed.reconstructor.clone(),
            loop_: parsed.loop_,
            outputs: parsed.outputs.clone(),
        };
        let base_value =
            toml::Table::try_from(&base).map_err(|e| ConfigError::Other(e.to_string()))?;
        let cases: Vec<Case> = if parsed.cases.is_empty() {
            vec![(parsed.name.clone(), Vec::new(), parsed.sweep.clone())]
        } else {
            parsed
                .cases
                .iter()
                .map(|c| {
                    let mut sweep = parsed.sweep.clone();
                    sweep.extend(c.sweep.clone());
                    (
                        c.label.clone(),
                        c.set.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
                        sweep,
                    )
                })
                .collect()
        };
        let mut points = Vec::new();
        for (label, set, sweep) in cases {
            for combo in cartesian(&sweep) {
                let mut table = base_value.clone();
                let mut overrides = Vec::new();
                for (k, v) in set.iter().chain(combo.iter()) {
                    set_path(&mut table, k, v.clone()).map_err(|m| ConfigError::Field {
                        file: file.into(),
                        line: line_of(text, k),
                        field: k.clone(),
                        message: m,
                    })?;
                    overrides.push((k.clone(), show(v)));
                }
                let config: PointConfig =
                    toml::Value::Table(table)
                        .try_into()
                        .map_err(|e: toml::de::Error| {
                            let key = overrides.last().map(|(k, _)| k.clone()).unwrap_or_default();
                            ConfigError::Field {
                                file: file.into(),
                                line: line_of(text, &key),
                                field: key,
                                message: e.message().to_string(),
                            }
                        })?;
                let mut config = config;
                if quick {
                    if let Some(w) = parsed.quick.warmup_frames {
                        config.loop_.warmup_frames = w;
                    }
                    if let Some(x) = parsed.quick.exposure_frames {
                        config.loop_.exposure_frames = x;
                    }
                }
                validate(&config).map_err(|(field, message)| {
                    let from_sweep = overrides
                        .iter()
                        .find(|(k, _)| *k == field)
                        .map(|(k, _)| k.clone());
                    ConfigError::Field {
                        file: file.into(),
                        line: line_of(text, from_sweep.as_deref().unwrap_or(&field)),
                        field,
                        message,
                    }
                })?;
                points.push(Point {
                    index: points.len(),
                    case: label.clone(),
                    overrides,
                    config,
                });
            }
        }
        let n_seeds = seeds
            .or(if quick { parsed.quick.seeds } else { None })
            .unwrap_or(parsed.seeds);
        if n_seeds == 0 {
            return Err(ConfigError::Field {
                file: file.into(),
                line: line_of(text, "seeds"),
                field: "seeds".into(),
                message: "need at least one seed".into(),
            });
        }
        Ok(Self {
            stream: parsed.stream.clone().unwrap_or_else(|| parsed.name.clone()),
            name: parsed.name,
            description: parsed.description,
            file: file.into(),
            seeds: (0..n_seeds).collect(),
            points,
        })
    }
}

/// Physical and numerical validity of one point: `(field, message)` on failure. Comparisons are
/// written `!(x > 0)` on purpose so that NaN fails them.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn validate(c: &PointConfig) -> Result<(), (String, String)> {
    let err = |f: &str, m: String| Err((f.to_string(), m));
    let s = &c.system;
    if !(s.diameter_m > 0.0 && s.diameter_m.is_finite()) {
        return err(
            "system.diameter_m",
            format!("must be > 0, got {}", s.diameter_m),
        );
    }
    if s.n_lenslets < 2 {
        return err(
            "system.n_lenslets",
            format!("must be ≥ 2, got {}", s.n_lenslets),
        );
    }
    if !(2..=MAX_SPOT_SIDE).contains(&s.pixels_per_lenslet) {
        return err(
            "system.pixels_per_lenslet",
            format!(
                "must be in 2..={MAX_SPOT_SIDE}, got {}",
                s.pixels_per_lenslet
            ),
        );
    }
    if !(0.0..1.0).contains(&s.obstruction) {
        return err(
            "system.obstruction",
            format!("must be in [0, 1), got {}", s.obstruction),
        );
    }
    if !(s.frame_rate_hz > 0.0) {
        return err(
            "system.frame_rate_hz",
            format!("must be > 0, got {}", s.frame_rate_hz),
        );
    }
    for (f, b) in [
        ("system.wfs_band", &s.wfs_band),
        ("system.science_band", &s.science_band),
    ] {
        if band_by_name(b).is_none() {
            return err(f, format!("unknown band '{b}' (U B V0 V R I J H K Ks)"));
        }
    }
    if !(s.throughput > 0.0 && s.throughput <= 1.0) {
        return err(
            "system.throughput",
            format!("must be in (0, 1], got {}", s.throughput),
        );
    }
    if !(s.read_noise_e >= 0.0) {
        return err(
            "system.read_noise_e",
            format!("must be ≥ 0, got {}", s.read_noise_e),
        );
    }
    if !(2..=MAX_SPOT_SIDE).contains(&s.detector_pixels) {
        return err(
            "system.detector_pixels",
            format!("must be in 2..={MAX_SPOT_SIDE}, got {}", s.detector_pixels),
        );
    }
    if s.psf_pad < 1 {
        return err("system.psf_pad", "must be ≥ 1".into());
    }
    let a = &c.atmosphere;
    if !(a.r0_m > 0.0 && a.r0_m.is_finite()) {
        return err("atmosphere.r0_m", format!("must be > 0, got {}", a.r0_m));
    }
    if !(a.outer_scale_m > 0.0) {
        return err(
            "atmosphere.outer_scale_m",
            format!("must be > 0, got {}", a.outer_scale_m),
        );
    }
    if !(a.r0_wavelength_m > 0.0) {
        return err(
            "atmosphere.r0_wavelength_m",
            format!("must be > 0, got {}", a.r0_wavelength_m),
        );
    }
    if a.layers.is_empty() {
        return err("atmosphere.layers", "need at least one layer".into());
    }
    for l in &a.layers {
        if !(l.fraction > 0.0) || !(l.wind_speed_m_per_s >= 0.0) {
            return err(
                "atmosphere.layers",
                format!("fractions must be > 0 and wind speeds ≥ 0, got {l:?}"),
            );
        }
    }
    let r = &c.reconstructor;
    let n = s.n_lenslets + 2 * r.window;
    if !n.is_multiple_of(2) {
        return err(
            "reconstructor.window",
            format!(
                "grid N = n_lenslets + 2·window = {} + 2·{} = {n} is odd; it must be even",
                s.n_lenslets, r.window
            ),
        );
    }
    if r.extension == ExtensionName::Edge && r.window == 0 {
        return err(
            "reconstructor.window",
            "edge correction needs window ≥ 1".into(),
        );
    }
    if !(r.gamma >= 0.0 && r.gamma.is_finite()) {
        return err(
            "reconstructor.gamma",
            format!("must be ≥ 0, got {}", r.gamma),
        );
    }
    if s.wfs == WfsKind::Geometric && r.gamma > 0.0 && !s.noise {
        return err(
            "reconstructor.gamma",
            "MMSE needs WFS noise (system.noise = true)".into(),
        );
    }
    let l = &c.loop_;
    if l.mode == LoopMode::Closed && !(l.gain > 0.0 && l.gain < 2.0) {
        return err("loop.gain", format!("must be in (0, 2), got {}", l.gain));
    }
    if l.delay_frames < 1 {
        return err("loop.delay_frames", "must be ≥ 1".into());
    }
    if l.exposure_frames < 1 {
        return err("loop.exposure_frames", "must be ≥ 1".into());
    }
    if c.outputs.log_every < 1 {
        return err("outputs.log_every", "must be ≥ 1".into());
    }
    Ok(())
}
