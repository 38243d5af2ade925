//! Experiment file → validated [`Plan`]: sweep points (cases × cartesian sweeps) × seeds. Every
//! point is resolved here by the numerics' own validators ([`resolve`]); if a `Plan` exists,
//! every point builds.

use super::diagnostics::{legacy_system_hint, line_of, plain_message, toml_error_line};
use super::limits::{check_identifier, check_label};
use super::resolve::{FieldError, Resolved, load_pupil_map, resolve};
use super::spec::{ExperimentFile, PointConfig};
use serde::Serialize;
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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    pub index: usize,
    pub case: String,
    /// `key=value` overrides that define the point (case `set` and sweep values).
    pub overrides: Vec<(String, String)>,
    pub config: PointConfig,
    /// Validated and derived numbers of `config`.
    #[serde(skip)]
    pub resolved: Resolved,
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

    /// The same point with another configuration, resolved again.
    pub fn reconfigured(&self, config: PointConfig) -> Result<Point, FieldError> {
        Ok(Point {
            resolved: resolve(&config)?,
            config,
            ..self.clone()
        })
    }

    /// File-name form of the label (ASCII letters, digits, '.', '-' and '_' only).
    pub fn slug(&self) -> String {
        super::limits::slug(&self.label())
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
    /// What `--quick` reduced (`field old → new`; empty without it): printed by the commands.
    pub quick_changes: Vec<String>,
}

/// A case as expanded: label, fixed overrides, cartesian sweep.
type Case = (
    String,
    Vec<(String, toml::Value)>,
    BTreeMap<String, Vec<toml::Value>>,
);

/// Sets `path` (dotted) in a TOML table, creating tables on the way. A method given by name
/// (`extension = "gerchberg"`) becomes the table `{ method = "gerchberg" }` when a key below it is
/// set (`extension.iterations = 3`).
fn set_path(root: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().ok_or("empty key")?;
    let mut t = root;
    for p in parts {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::String(name) = entry {
            let mut table = toml::Table::new();
            table.insert("method".into(), toml::Value::String(std::mem::take(name)));
            *entry = toml::Value::Table(table);
        }
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// A value as a label shows it: strings bare, an inline table named by its `method`, `shape` or
/// `kind` as `name(key=value …)` (`gerchberg(iterations=2)`, `circle(obstruction=0.1395)`),
/// other tables as `(key=value …)`.
fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Table(t) => {
            let name_key = ["method", "shape", "kind"]
                .into_iter()
                .find(|k| t.contains_key(*k));
            let rest: Vec<String> = t
                .iter()
                .filter(|(k, _)| Some(k.as_str()) != name_key)
                .map(|(k, v)| format!("{k}={}", show(v)))
                .collect();
            let method = name_key
                .and_then(|k| t.get(k))
                .map(show)
                .unwrap_or_default();
            if rest.is_empty() {
                method
            } else {
                format!("{method}({})", rest.join(" "))
            }
        }
        other => other.to_string(),
    }
}

/// Where an override stands in a point's label: by section, then by the parameter's own name
/// (`reconstructor.extension.iterations` stands with the reconstructor's `iterations`).
fn label_order(key: &str) -> (&str, &str) {
    let section = key.split('.').next().unwrap_or(key);
    (section, key.rsplit('.').next().unwrap_or(key))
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
    /// The shortest name of a point that tells it apart in this plan: its case label where no
    /// other point shares the case, else the full [`Point::label`] (what viewers list).
    pub fn short_label(&self, point: usize) -> String {
        let p = &self.points[point];
        let unique = self.points.iter().filter(|q| q.case == p.case).count() == 1;
        if unique && !p.case.is_empty() {
            p.case.clone()
        } else {
            p.label()
        }
    }

    /// Parses and validates an experiment file's text. `quick` applies its `[quick]` reductions;
    /// `seeds` overrides the number of seeds.
    pub fn from_toml(
        text: &str,
        file: &str,
        quick: bool,
        seeds: Option<u64>,
    ) -> Result<Self, ConfigError> {
        if let Some((line, message)) = legacy_system_hint(text) {
            return Err(ConfigError::Field {
                file: file.into(),
                line,
                field: "system".into(),
                message: message.into(),
            });
        }
        let parsed: ExperimentFile = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.into(),
            message: toml_error_line(text, &e),
        })?;
        let field_error = |field: &str, message: String| ConfigError::Field {
            file: file.into(),
            line: line_of(text, field),
            field: field.into(),
            message,
        };
        check_identifier(&parsed.name).map_err(|m| field_error("name", m))?;
        if let Some(stream) = &parsed.stream {
            check_identifier(stream).map_err(|m| field_error("stream", m))?;
        }
        for case in &parsed.cases {
            check_label(&case.label).map_err(|m| field_error("label", m))?;
        }
        let base = parsed.base();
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
        let mut quick_changes = std::collections::BTreeSet::new();
        let mut points = Vec::new();
        for (label, set, sweep) in cases {
            for combo in cartesian(&sweep) {
                let mut table = base_value.clone();
                let mut overrides = Vec::new();
                for group in [&set, &combo] {
                    for (k, v) in group.iter() {
                        set_path(&mut table, k, v.clone()).map_err(|m| ConfigError::Field {
                            file: file.into(),
                            line: line_of(text, k),
                            field: k.clone(),
                            message: m,
                        })?;
                    }
                    let mut named: Vec<(String, String)> =
                        group.iter().map(|(k, v)| (k.clone(), show(v))).collect();
                    named.sort_by(|a, b| label_order(&a.0).cmp(&label_order(&b.0)));
                    overrides.extend(named);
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
                                message: plain_message(e.message()),
                            }
                        })?;
                let mut config = config;
                load_pupil_map(&mut config, file).map_err(|m| ConfigError::Field {
                    file: file.into(),
                    line: line_of(text, "file"),
                    field: "telescope.pupil.file".into(),
                    message: m,
                })?;
                if let crate::experiment::spec::CorrectorSpec::Dm { layout, .. } =
                    &mut config.corrector
                {
                    crate::experiment::spec::dm::load_actuator_file(layout, file).map_err(|m| {
                        ConfigError::Field {
                            file: file.into(),
                            line: line_of(text, "layout"),
                            field: "corrector.layout.file".into(),
                            message: m,
                        }
                    })?;
                }
                if quick {
                    reduce(
                        &mut config.loop_.warmup_frames,
                        parsed.quick.warmup_frames,
                        "loop.warmup_frames",
                        &mut quick_changes,
                    );
                    reduce(
                        &mut config.loop_.exposure_frames,
                        parsed.quick.exposure_frames,
                        "loop.exposure_frames",
                        &mut quick_changes,
                    );
                }
                let resolved = resolve(&config).map_err(|e| {
                    let from_sweep = overrides
                        .iter()
                        .find(|(k, _)| *k == e.field)
                        .map(|(k, _)| k.clone());
                    ConfigError::Field {
                        file: file.into(),
                        line: line_of(text, from_sweep.as_deref().unwrap_or(&e.field)),
                        field: e.field,
                        message: e.message,
                    }
                })?;
                points.push(Point {
                    index: points.len(),
                    case: label.clone(),
                    overrides,
                    config,
                    resolved,
                });
            }
        }
        let mut n_seeds = seeds.unwrap_or(parsed.seeds);
        if quick && seeds.is_none() {
            reduce(
                &mut n_seeds,
                parsed.quick.seeds,
                "seeds",
                &mut quick_changes,
            );
        }
        if n_seeds == 0 && seeds.is_some() {
            return Err(ConfigError::Other("--seeds: need at least one seed".into()));
        }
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
            quick_changes: quick_changes.into_iter().collect(),
        })
    }
}

/// `--quick`'s reduction of one setting: `to` where it is smaller (never raised), recorded as
/// `field old → new`.
fn reduce<T: Copy + Ord + std::fmt::Display>(
    value: &mut T,
    to: Option<T>,
    field: &str,
    changes: &mut std::collections::BTreeSet<String>,
) {
    if let Some(to) = to.filter(|to| to < value) {
        changes.insert(format!("{field} {value} → {to}"));
        *value = to;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn int(v: i64) -> toml::Value {
        toml::Value::Integer(v)
    }

    #[test]
    fn cartesian_expands_in_key_then_value_order() {
        let mut sweep = BTreeMap::new();
        sweep.insert("b".to_string(), vec![int(1), int(2)]);
        sweep.insert("a".to_string(), vec![int(10), int(20), int(30)]);
        let combos = cartesian(&sweep);
        assert_eq!(combos.len(), 6);
        let flat: Vec<(i64, i64)> = combos
            .iter()
            .map(|c| {
                assert_eq!((c[0].0.as_str(), c[1].0.as_str()), ("a", "b"));
                (c[0].1.as_integer().unwrap(), c[1].1.as_integer().unwrap())
            })
            .collect();
        assert_eq!(
            flat,
            vec![(10, 1), (10, 2), (20, 1), (20, 2), (30, 1), (30, 2)]
        );
        assert_eq!(cartesian(&BTreeMap::new()), vec![Vec::new()]);
    }

    #[test]
    fn set_path_creates_tables_and_refines_a_named_method() {
        let mut t = toml::Table::new();
        set_path(&mut t, "a.b.c", int(1)).unwrap();
        assert_eq!(t["a"]["b"]["c"].as_integer(), Some(1));
        set_path(
            &mut t,
            "x.extension",
            toml::Value::String("gerchberg".into()),
        )
        .unwrap();
        set_path(&mut t, "x.extension.iterations", int(5)).unwrap();
        assert_eq!(t["x"]["extension"]["method"].as_str(), Some("gerchberg"));
        assert_eq!(t["x"]["extension"]["iterations"].as_integer(), Some(5));
        set_path(&mut t, "a.b.c", int(2)).unwrap();
        assert!(
            set_path(&mut t, "a.b.c.d", int(3)).is_err(),
            "an integer is not a table"
        );
    }

    #[test]
    fn overrides_make_labels_and_override_the_base() {
        let text = r#"
name = "t"
[wfs]
n_lenslets = 10
[[case]]
label = "g"
set = { "reconstructor.extension" = "gerchberg", "reconstructor.periodic" = true }
sweep = { "reconstructor.extension.iterations" = [0, 3], "reconstructor.window" = [1, 3] }
[[case]]
label = "h"
set = { "reconstructor.extension" = "hudgin" }
"#;
        let plan = Plan::from_toml(text, "t.toml", false, Some(2)).unwrap();
        assert_eq!(plan.points.len(), 5);
        assert_eq!(plan.seeds, vec![0, 1]);
        assert_eq!(
            plan.points[1].label(),
            "g extension=gerchberg periodic=true iterations=0 window=3"
        );
        let c = &plan.points[2].config;
        assert_eq!(c.reconstructor.extension.iterations(), 3);
        assert_eq!(c.reconstructor.window, 1);
        assert!(c.reconstructor.periodic);
        assert_eq!(c.wfs.n_lenslets, 10, "base value kept");
        assert_eq!(
            plan.points[4].config.reconstructor.extension.name(),
            "hudgin"
        );
        assert_eq!(plan.points[4].resolved.grid.n(), 16);
    }

    #[test]
    fn iterations_exist_only_for_gerchberg() {
        let text =
            "name = \"t\"\n[reconstructor]\nextension = { method = \"hudgin\", iterations = 2 }\n";
        let e = Plan::from_toml(text, "t.toml", false, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("iterations") && e.contains("t.toml"), "{e}");
    }

    #[test]
    fn a_legacy_system_table_gets_a_migration_hint() {
        let e = Plan::from_toml(
            "name = \"t\"\n[system]\nn_lenslets = 12\n",
            "old.toml",
            false,
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("old.toml:2") && e.contains("[wfs]"), "{e}");
    }

    #[test]
    fn labels_order_parameters_by_section_then_name() {
        let text = r#"
name = "t"
[[case]]
label = "g"
set = { "reconstructor.extension" = "gerchberg", "reconstructor.extension.iterations" = 2, "reconstructor.global_waffle" = false, "loop.gain" = 0.3 }
"#;
        let plan = Plan::from_toml(text, "t.toml", false, Some(1)).unwrap();
        assert_eq!(
            plan.points[0].label(),
            "g gain=0.3 extension=gerchberg global_waffle=false iterations=2"
        );
        assert_eq!(
            plan.points[0].config.reconstructor.extension.iterations(),
            2
        );
    }
}
