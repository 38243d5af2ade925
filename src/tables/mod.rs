//! Polars tables under `results/tables/`: one row per job (`<experiment>.{csv,parquet}`) and one
//! per sweep point (`<experiment>_summary.{csv,parquet}`: mean, standard deviation, 95 %
//! confidence interval of the mean and number of seeds), plus `<experiment>_provenance.toml`.
//! Aggregation is an exact, ordered fold in Rust; polars does the columnar I/O.

use crate::experiment::run::MODEL_VERSION;
use crate::experiment::spec::ExtensionName;
use crate::experiment::{JobRecord, Plan};
use crate::io::write_atomic;
use polars::prelude::*;
use std::path::Path;

/// Mean, sample standard deviation and 95 % CI half-width (Student t) of a sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stat {
    pub mean: f64,
    pub std: f64,
    pub ci95: f64,
    pub n: usize,
}

/// Two-sided 97.5 % Student-t quantile for `dof` degrees of freedom.
pub fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    if dof == 0 {
        f64::NAN
    } else if dof <= 30 {
        T[dof - 1]
    } else {
        1.96
    }
}

impl Stat {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n.max(1) as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let ci95 = if n > 1 {
            t975(n - 1) * std / (n as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, std, ci95, n }
    }
    pub fn lo(&self) -> f64 {
        self.mean - self.ci95
    }
    pub fn hi(&self) -> f64 {
        self.mean + self.ci95
    }
}

/// One sweep point aggregated over its seeds.
#[derive(Debug, Clone)]
pub struct PointSummary {
    pub experiment: String,
    pub point: usize,
    pub case: String,
    pub label: String,
    pub first: JobRecord,
    pub long_strehl: Stat,
    pub marechal: Stat,
    pub residual_rms_nm: Stat,
    pub eta: Option<f64>,
    pub eta_loop: Option<Stat>,
    pub long_strehl_peak: Option<Stat>,
}

/// Mean residual rms (nm) over a job's exposure frames.
pub fn exposure_rms_nm(r: &JobRecord) -> f64 {
    let w = r.config.loop_.warmup_frames;
    let v = &r.output.residual_rms_nm[w.min(r.output.residual_rms_nm.len())..];
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Aggregates records (already in (point, seed) order) per point.
pub fn summarise(records: &[JobRecord]) -> Vec<PointSummary> {
    let mut out: Vec<PointSummary> = Vec::new();
    let mut start = 0;
    while start < records.len() {
        let p = records[start].point;
        let end = start + records[start..].iter().take_while(|r| r.point == p).count();
        let g = &records[start..end];
        let col = |f: &dyn Fn(&JobRecord) -> f64| Stat::of(&g.iter().map(f).collect::<Vec<_>>());
        let peaks: Vec<f64> = g.iter().filter_map(|r| r.output.long_strehl_peak).collect();
        let loops: Vec<f64> = g.iter().filter_map(|r| r.eta_loop).collect();
        out.push(PointSummary {
            experiment: g[0].experiment.clone(),
            point: p,
            case: g[0].case.clone(),
            label: g[0].label.clone(),
            first: g[0].clone(),
            long_strehl: col(&|r| r.output.long_strehl),
            marechal: col(&|r| r.output.marechal),
            residual_rms_nm: col(&|r| exposure_rms_nm(r)),
            eta: g[0].eta,
            eta_loop: (!loops.is_empty()).then(|| Stat::of(&loops)),
            long_strehl_peak: (!peaks.is_empty()).then(|| Stat::of(&peaks)),
        });
        start = end;
    }
    out
}

fn config_columns<'a>(rows: impl Iterator<Item = &'a JobRecord> + Clone) -> Vec<Column> {
    let r = |f: fn(&JobRecord) -> String| rows.clone().map(f).collect::<Vec<String>>();
    vec![
        Column::new(
            "mode".into(),
            r(|j| format!("{:?}", j.config.loop_.mode).to_lowercase()),
        ),
        Column::new(
            "filter".into(),
            r(|j| j.config.reconstructor.filter.name().to_string()),
        ),
        Column::new(
            "extension".into(),
            r(|j| format!("{:?}", j.config.reconstructor.extension).to_lowercase()),
        ),
        Column::new(
            "iterations".into(),
            rows.clone()
                .map(|j| {
                    if j.config.reconstructor.extension == ExtensionName::Gerchberg {
                        j.config.reconstructor.iterations as u32
                    } else {
                        0
                    }
                })
                .collect::<Vec<u32>>(),
        ),
        Column::new(
            "window".into(),
            rows.clone()
                .map(|j| j.config.reconstructor.window as u32)
                .collect::<Vec<u32>>(),
        ),
        Column::new(
            "periodic".into(),
            rows.clone()
                .map(|j| j.config.reconstructor.periodic)
                .collect::<Vec<bool>>(),
        ),
        Column::new(
            "waffle_filters".into(),
            rows.clone()
                .map(|j| {
                    j.config.reconstructor.global_waffle || j.config.reconstructor.local_waffle
                })
                .collect::<Vec<bool>>(),
        ),
        Column::new(
            "gain".into(),
            rows.clone()
                .map(|j| j.config.loop_.gain)
                .collect::<Vec<f64>>(),
        ),
    ]
}

/// One row per job.
pub fn runs_frame(records: &[JobRecord]) -> PolarsResult<DataFrame> {
    let mut cols = vec![
        Column::new(
            "experiment".into(),
            records
                .iter()
                .map(|r| r.experiment.as_str())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "point".into(),
            records.iter().map(|r| r.point as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "case".into(),
            records.iter().map(|r| r.case.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "label".into(),
            records.iter().map(|r| r.label.as_str()).collect::<Vec<_>>(),
        ),
    ];
    cols.extend(config_columns(records.iter()));
    cols.extend([
        Column::new(
            "seed".into(),
            records.iter().map(|r| r.seed).collect::<Vec<u64>>(),
        ),
        Column::new(
            "strehl_k".into(),
            records
                .iter()
                .map(|r| r.output.long_strehl)
                .collect::<Vec<f64>>(),
        ),
        Column::new(
            "strehl_k_peak".into(),
            records
                .iter()
                .map(|r| r.output.long_strehl_peak)
                .collect::<Vec<Option<f64>>>(),
        ),
        Column::new(
            "marechal_k".into(),
            records
                .iter()
                .map(|r| r.output.marechal)
                .collect::<Vec<f64>>(),
        ),
        Column::new(
            "residual_rms_nm".into(),
            records.iter().map(exposure_rms_nm).collect::<Vec<f64>>(),
        ),
        Column::new(
            "eta".into(),
            records.iter().map(|r| r.eta).collect::<Vec<Option<f64>>>(),
        ),
        Column::new(
            "eta_loop".into(),
            records
                .iter()
                .map(|r| r.eta_loop)
                .collect::<Vec<Option<f64>>>(),
        ),
        Column::new(
            "slope_noise_var_rad2".into(),
            records
                .iter()
                .map(|r| r.slope_noise_var_rad2)
                .collect::<Vec<f64>>(),
        ),
        Column::new(
            "wall_s".into(),
            records.iter().map(|r| r.wall_s).collect::<Vec<f64>>(),
        ),
    ]);
    DataFrame::new_infer_height(cols)
}

/// One row per sweep point.
pub fn summary_frame(s: &[PointSummary]) -> PolarsResult<DataFrame> {
    let stat = |name: &str, f: &dyn Fn(&PointSummary) -> Option<Stat>| -> Vec<Column> {
        let v: Vec<Option<Stat>> = s.iter().map(f).collect();
        vec![
            Column::new(
                format!("{name}_mean").into(),
                v.iter()
                    .map(|x| x.map(|x| x.mean))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                format!("{name}_std").into(),
                v.iter()
                    .map(|x| x.map(|x| x.std))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                format!("{name}_ci_low").into(),
                v.iter()
                    .map(|x| x.map(|x| x.lo()))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                format!("{name}_ci_high").into(),
                v.iter()
                    .map(|x| x.map(|x| x.hi()))
                    .collect::<Vec<Option<f64>>>(),
            ),
        ]
    };
    let mut cols = vec![
        Column::new(
            "experiment".into(),
            s.iter().map(|r| r.experiment.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "point".into(),
            s.iter().map(|r| r.point as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "case".into(),
            s.iter().map(|r| r.case.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "label".into(),
            s.iter().map(|r| r.label.as_str()).collect::<Vec<_>>(),
        ),
    ];
    cols.extend(config_columns(s.iter().map(|p| &p.first)));
    cols.push(Column::new(
        "n_seeds".into(),
        s.iter()
            .map(|r| r.long_strehl.n as u32)
            .collect::<Vec<u32>>(),
    ));
    cols.extend(stat("strehl_k", &|p| Some(p.long_strehl)));
    cols.extend(stat("strehl_k_peak", &|p| p.long_strehl_peak));
    cols.extend(stat("marechal_k", &|p| Some(p.marechal)));
    cols.extend(stat("residual_rms_nm", &|p| Some(p.residual_rms_nm)));
    cols.push(Column::new(
        "eta".into(),
        s.iter().map(|r| r.eta).collect::<Vec<Option<f64>>>(),
    ));
    cols.extend(stat("eta_loop", &|p| p.eta_loop));
    DataFrame::new_infer_height(cols)
}

/// Writes `stem.csv` and `stem.parquet` atomically.
pub fn write_frame(df: &mut DataFrame, stem: &Path) -> anyhow::Result<()> {
    let mut csv = Vec::new();
    CsvWriter::new(&mut csv).include_header(true).finish(df)?;
    write_atomic(&stem.with_extension("csv"), &csv)?;
    let mut pq = Vec::new();
    ParquetWriter::new(&mut pq).finish(df)?;
    write_atomic(&stem.with_extension("parquet"), &pq)?;
    Ok(())
}

/// Reads a parquet table back.
pub fn read_parquet(path: &Path) -> anyhow::Result<DataFrame> {
    Ok(ParquetReader::new(std::fs::File::open(path)?).finish()?)
}

/// Git commit of the working tree, if any.
pub fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Writes the per-job and per-point tables and the provenance file of one experiment.
pub fn write_experiment_tables(
    plan: &Plan,
    records: &[JobRecord],
    out_dir: &Path,
) -> anyhow::Result<Vec<PointSummary>> {
    let dir = out_dir.join("tables");
    let summary = summarise(records);
    write_frame(&mut runs_frame(records)?, &dir.join(&plan.name))?;
    write_frame(
        &mut summary_frame(&summary)?,
        &dir.join(format!("{}_summary", plan.name)),
    )?;
    let mut prov = format!(
        "# Provenance of {name}.csv / {name}_summary.csv\nexperiment = {name:?}\nfile = {file:?}\ncrate_version = {ver:?}\nmodel_version = {model:?}\ngit_commit = {git:?}\nseeds = {seeds:?}\n\n",
        name = plan.name,
        file = plan.file,
        ver = env!("CARGO_PKG_VERSION"),
        model = MODEL_VERSION,
        git = git_commit(),
        seeds = plan.seeds,
    );
    for p in &plan.points {
        prov.push_str(&format!(
            "[[point]]\nindex = {}\nlabel = {:?}\n",
            p.index,
            p.label()
        ));
        let body = toml::to_string(&p.config)?;
        prov.push_str(&format!("config = '''\n{body}'''\n\n"));
    }
    write_atomic(
        &dir.join(format!("{}_provenance.toml", plan.name)),
        prov.as_bytes(),
    )?;
    Ok(summary)
}

/// `bench.csv`: `n_lenslets, reconstructor, iterations, precision, us_per_frame` (+ shape columns).
pub fn bench_frame(rows: &[crate::bench::BenchRow]) -> PolarsResult<DataFrame> {
    DataFrame::new_infer_height(vec![
        Column::new(
            "n_lenslets".into(),
            rows.iter()
                .map(|r| r.n_lenslets as u32)
                .collect::<Vec<u32>>(),
        ),
        Column::new(
            "reconstructor".into(),
            rows.iter()
                .map(|r| r.reconstructor.as_str())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "iterations".into(),
            rows.iter()
                .map(|r| r.iterations as u32)
                .collect::<Vec<u32>>(),
        ),
        Column::new(
            "precision".into(),
            rows.iter()
                .map(|r| r.precision.as_str())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "us_per_frame".into(),
            rows.iter().map(|r| r.us_per_frame).collect::<Vec<f64>>(),
        ),
        Column::new(
            "iterate".into(),
            rows.iter().map(|r| r.iterate.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "window".into(),
            rows.iter().map(|r| r.window as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "n_modes".into(),
            rows.iter().map(|r| r.n_modes as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "n_slopes".into(),
            rows.iter().map(|r| r.n_slopes as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "exact_matrix".into(),
            rows.iter().map(|r| r.exact_matrix).collect::<Vec<bool>>(),
        ),
    ])
}

/// A table of string columns (for small hand-made tables such as Table 1 and paper_numbers).
pub fn string_frame(headers: &[&str], rows: &[Vec<String>]) -> PolarsResult<DataFrame> {
    DataFrame::new_infer_height(
        headers
            .iter()
            .enumerate()
            .map(|(i, h)| {
                Column::new(
                    (*h).into(),
                    rows.iter().map(|r| r[i].clone()).collect::<Vec<String>>(),
                )
            })
            .collect(),
    )
}
