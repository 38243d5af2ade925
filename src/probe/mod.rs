//! Studies that measure an instrument rather than run a loop (a transfer function by pokes, a
//! reconstructor's open-loop error on test phases): the figure's own function parses its file and
//! returns a [`ProbeResult`] — a table of named columns and the quantities `reproduce --check`
//! compares with `results/reference/`. Deterministic: no seed stream, so no cache.

pub mod pyramid_og;
pub mod pyramid_ol;
pub mod pyramid_tf;

use crate::optics::aperture::circular_pupil;
use crate::reference::RefRow;
use crate::tables::write_frame;
use crate::wfs::{Pyramid, PyramidSettings};
use ndarray::Array2;
use polars::prelude::{Column, DataFrame};
use std::path::Path;

/// A probe: `(file text, file path, quick)` → its result. Bad input is an
/// [`InputError`](crate::pipeline::InputError).
pub type ProbeFn = fn(&str, &str, bool) -> anyhow::Result<ProbeResult>;

/// A probe's file, parsed: a TOML error is one line naming the file.
pub fn parse_file<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> anyhow::Result<T> {
    toml::from_str(text).map_err(|e| {
        crate::pipeline::input_error(format!("{file}: {}", e.to_string().replace('\n', " ")))
    })
}

/// A field's bad value: one line naming the file, the field, the value and the rule.
pub fn field_error(
    file: &str,
    field: &str,
    value: impl std::fmt::Display,
    why: &str,
) -> anyhow::Error {
    crate::pipeline::input_error(format!("{file}: {field} = {value}: {why}"))
}

/// `Ok` if `ok`, else [`field_error`].
pub fn require_field(
    ok: bool,
    file: &str,
    field: &str,
    value: impl std::fmt::Display,
    why: &str,
) -> anyhow::Result<()> {
    if ok {
        Ok(())
    } else {
        Err(field_error(file, field, value, why))
    }
}

/// The modulated pyramid of radius `r` λ/D on the harness's circle of `n_sub·p` pixels, OOPAO's
/// other defaults (noise off).
pub fn circle_pyramid(n_sub: usize, p: usize, r: f64, file: &str) -> anyhow::Result<Pyramid> {
    let settings = PyramidSettings {
        modulation_lambda_over_d: r,
        ..PyramidSettings::default()
    };
    Pyramid::new(&circular_pupil(n_sub * p, 0.0), n_sub, settings)
        .map_err(|e| crate::pipeline::input_error(format!("{file}: {e}")))
}

/// An entity name of `label`: its letters and digits, the rest `_`.
pub fn slug(label: &str) -> String {
    label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// `log10` of `a` relative to its maximum, floored at `10^-floor_decades` (an image's dynamic range).
pub fn log10_of_peak(a: &Array2<f64>, floor_decades: f64) -> Array2<f64> {
    let peak = a.iter().cloned().fold(f64::MIN_POSITIVE, f64::max);
    a.mapv(|v| (v / peak).max(10f64.powf(-floor_decades)).log10())
}

/// `phi` less its mean over `pixels`, scaled to an rms of `rms` there.
pub fn scaled_to_rms(phi: Array2<f64>, pixels: &[(usize, usize)], rms: f64) -> Array2<f64> {
    let np = pixels.len() as f64;
    let mean = pixels.iter().map(|&ij| phi[ij]).sum::<f64>() / np;
    let sd = (pixels
        .iter()
        .map(|&ij| (phi[ij] - mean).powi(2))
        .sum::<f64>()
        / np)
        .sqrt();
    phi.mapv(|v| (v - mean) * rms / sd)
}

/// Test helper: each `(from, to, want)` edit of `text` makes `run` fail with one line naming the
/// file and containing `want`.
#[cfg(test)]
pub(crate) fn assert_one_line_errors(
    run: ProbeFn,
    text: &str,
    quick: bool,
    cases: &[(&str, &str, &str)],
) {
    for (from, to, want) in cases {
        let edited = text.replace(from, to);
        assert_ne!(edited, text, "{from}");
        let e = format!("{:#}", run(&edited, "x.toml", quick).unwrap_err());
        assert!(e.contains("x.toml") && e.contains(want), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

/// A column of a probe's table.
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeColumn {
    Text(Vec<String>),
    Number(Vec<f64>),
}

/// What a probe measured.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProbeResult {
    /// The experiment's name (the table's file name, the references' `experiment`).
    pub name: String,
    /// Named columns of equal length, in the table's order.
    pub columns: Vec<(String, ProbeColumn)>,
    /// The quantities regression-checked, with their tolerances.
    pub checked: Vec<RefRow>,
    /// One line per choice made to fit the time (or by `--quick`), printed and kept in the notes.
    pub notes: Vec<String>,
    /// Maps for the probe's recording (`recordings/<name>/probe.rrd`).
    pub maps: Vec<ProbeMap>,
}

/// A map of a probe's recording: its entity path, view title (with the unit) and values.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeMap {
    pub entity: String,
    pub title: String,
    pub data: Array2<f64>,
}

impl ProbeResult {
    pub fn new(name: &str) -> Self {
        Self {
            name: name.into(),
            ..Self::default()
        }
    }

    pub fn text(&mut self, name: &str, v: Vec<String>) {
        self.columns.push((name.into(), ProbeColumn::Text(v)));
    }

    pub fn number(&mut self, name: &str, v: Vec<f64>) {
        self.columns.push((name.into(), ProbeColumn::Number(v)));
    }

    /// Adds a map to the probe's recording.
    pub fn map(&mut self, entity: &str, title: &str, data: Array2<f64>) {
        self.maps.push(ProbeMap {
            entity: entity.into(),
            title: title.into(),
            data,
        });
    }

    /// Regression-checks `value` of `label` within `tolerance`.
    pub fn check(&mut self, label: &str, quantity: &str, value: f64, tolerance: f64) {
        self.checked.push(RefRow {
            experiment: self.name.clone(),
            label: label.into(),
            quantity: quantity.into(),
            reference: value,
            tolerance,
            n_seeds: 1,
        });
    }

    /// The numbers of column `name`.
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find_map(|(n, c)| match c {
            ProbeColumn::Number(v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }

    /// The distinct numbers of column `name`, in order of first appearance.
    pub fn distinct_numbers(&self, name: &str) -> Vec<f64> {
        let mut v: Vec<f64> = Vec::new();
        for &x in self.numbers(name).unwrap_or(&[]) {
            if !v.contains(&x) {
                v.push(x);
            }
        }
        v
    }

    /// The distinct texts of column `name`, in order of first appearance.
    pub fn distinct_texts(&self, name: &str) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for t in self.texts(name).unwrap_or(&[]) {
            if !v.contains(t) {
                v.push(t.clone());
            }
        }
        v
    }

    /// The text of column `name`.
    pub fn texts(&self, name: &str) -> Option<&[String]> {
        self.columns.iter().find_map(|(n, c)| match c {
            ProbeColumn::Text(v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| match c {
            ProbeColumn::Text(v) => v.len(),
            ProbeColumn::Number(v) => v.len(),
        })
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The table as a polars frame.
    pub fn frame(&self) -> polars::prelude::PolarsResult<DataFrame> {
        DataFrame::new_infer_height(
            self.columns
                .iter()
                .map(|(n, c)| match c {
                    ProbeColumn::Text(v) => Column::new(n.as_str().into(), v.clone()),
                    ProbeColumn::Number(v) => Column::new(n.as_str().into(), v.clone()),
                })
                .collect(),
        )
    }

    /// Writes `tables/<name>.csv` and `.parquet`.
    pub fn write(&self, tables: &Path) -> anyhow::Result<()> {
        write_frame(&mut self.frame()?, &tables.join(&self.name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_found_by_name_and_checked_rows_carry_the_experiment() {
        let mut r = ProbeResult::new("ext-x");
        r.text("line", vec!["axis".into(), "diagonal".into()]);
        r.number("tf", vec![1.0, 0.5]);
        r.check("axis", "tf", 1.0, 0.01);
        assert_eq!(r.len(), 2);
        assert_eq!(r.numbers("tf"), Some(&[1.0, 0.5][..]));
        assert_eq!(r.numbers("line"), None);
        assert_eq!(r.texts("line").map(|t| t[1].as_str()), Some("diagonal"));
        assert_eq!(r.checked[0].experiment, "ext-x");
        assert_eq!(r.frame().unwrap().shape(), (2, 2));
    }
}
