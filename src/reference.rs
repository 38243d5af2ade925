//! Reference numbers for regression checks: one row per (experiment, sweep point, quantity) with
//! a tolerance derived from the seed spread, `max(3 × standard error of the mean, floor)`.
//! Written by `fourier-ao reference update`, read by `reproduce --check` and the tests.

use crate::results::PointSummary;

/// Absolute tolerance floor on a Strehl ratio.
pub const STREHL_FLOOR: f64 = 0.002;
/// Relative tolerance floor on the (deterministic) exact noise-propagation coefficient.
pub const ETA_REL_FLOOR: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq)]
pub struct RefRow {
    pub experiment: String,
    pub label: String,
    pub quantity: String,
    pub reference: f64,
    pub tolerance: f64,
    pub n_seeds: usize,
}

pub const HEADER: &str = "experiment,label,quantity,reference,tolerance,n_seeds";

/// Reference rows of a set of summaries: K Strehl for every point, η where computed.
pub fn rows_of(summaries: &[PointSummary]) -> Vec<RefRow> {
    let mut v = Vec::new();
    for s in summaries {
        let sem = s.long_strehl.std / (s.long_strehl.n as f64).sqrt();
        v.push(RefRow {
            experiment: s.experiment.clone(),
            label: s.label.clone(),
            quantity: "strehl_k".into(),
            reference: s.long_strehl.mean,
            tolerance: (3.0 * sem).max(STREHL_FLOOR),
            n_seeds: s.long_strehl.n,
        });
        if let Some(eta) = s.eta {
            v.push(RefRow {
                experiment: s.experiment.clone(),
                label: s.label.clone(),
                quantity: "eta".into(),
                reference: eta,
                tolerance: ETA_REL_FLOOR * eta.abs(),
                n_seeds: 1,
            });
        }
    }
    v
}

pub fn to_csv(rows: &[RefRow]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{:.6},{:.6},{}\n",
            r.experiment,
            r.label.replace(',', ";"),
            r.quantity,
            r.reference,
            r.tolerance,
            r.n_seeds
        ));
    }
    s
}

pub fn from_csv(text: &str) -> Result<Vec<RefRow>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 6 {
            return Err(format!(
                "line {}: expected 6 columns, got {}",
                i + 1,
                c.len()
            ));
        }
        let num = |k: usize| {
            c[k].parse::<f64>()
                .map_err(|_| format!("line {}: bad number '{}'", i + 1, c[k]))
        };
        out.push(RefRow {
            experiment: c[0].into(),
            label: c[1].into(),
            quantity: c[2].into(),
            reference: num(3)?,
            tolerance: num(4)?,
            n_seeds: c[5]
                .parse()
                .map_err(|_| format!("line {}: bad seed count", i + 1))?,
        });
    }
    Ok(out)
}

/// One comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub row: RefRow,
    pub now: Option<f64>,
}

impl Comparison {
    pub fn pass(&self) -> bool {
        self.now
            .is_some_and(|v| (v - self.row.reference).abs() <= self.row.tolerance)
    }
}

/// Compares fresh summaries with the reference rows of the same experiments.
pub fn compare(refs: &[RefRow], fresh: &[PointSummary]) -> Vec<Comparison> {
    compare_rows(refs, &rows_of(fresh))
}

/// Compares fresh rows (summaries' or probes') with the reference rows of the same experiments.
pub fn compare_rows(refs: &[RefRow], now: &[RefRow]) -> Vec<Comparison> {
    let experiments: std::collections::BTreeSet<&str> =
        now.iter().map(|s| s.experiment.as_str()).collect();
    refs.iter()
        .filter(|r| experiments.contains(r.experiment.as_str()))
        .map(|r| Comparison {
            row: r.clone(),
            now: now
                .iter()
                .find(|n| {
                    n.experiment == r.experiment
                        && n.label.replace(',', ";") == r.label
                        && n.quantity == r.quantity
                })
                .map(|n| n.reference),
        })
        .collect()
}
