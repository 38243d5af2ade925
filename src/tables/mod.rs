//! Polars tables under `results/tables/`: one row per job (`<experiment>.{csv,parquet}`) and one
//! per sweep point (`<experiment>_summary.{csv,parquet}`: mean, standard deviation, 95 %
//! confidence interval of the mean and number of seeds), plus `<experiment>_provenance.toml`, and
//! any [`Tabular`] rows (the benchmarks). Aggregation is an exact, ordered fold in Rust
//! ([`crate::results`]); polars does the columnar I/O.

use crate::experiment::cache::MODEL_VERSION;
use crate::experiment::{JobRecord, Plan};
use crate::io::write_atomic;
use crate::results::{
    BenchRow, Cell, PointSummary, Stat, Tabular, exposure_petal_rms_nm, exposure_rms_nm, summarise,
};
use polars::prelude::*;
use std::path::Path;

/// Where a table came from, as the caller knows it (the tables stage runs no programs). Not
/// written into the experiment tables (a commit there would change at every commit, so a
/// regenerated table would never match its committed copy); the regression references keep it.
#[derive(Debug, Clone, Default)]
pub struct Provenance {
    /// Commit of the working tree (`unknown` outside a checkout).
    pub git_commit: String,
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
            r(|j| j.config.reconstructor.extension.name().to_string()),
        ),
        Column::new(
            "iterations".into(),
            rows.clone()
                .map(|j| j.config.reconstructor.extension.iterations() as u32)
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
            "strehl_k_otf".into(),
            records
                .iter()
                .map(|r| r.output.long_strehl_otf)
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
            "health".into(),
            records
                .iter()
                .map(|r| crate::health::health(r).word())
                .collect::<Vec<&str>>(),
        ),
    ]);
    // Pupils with petals only (the paper's tables keep their columns).
    let petals: Vec<Option<f64>> = records.iter().map(exposure_petal_rms_nm).collect();
    if petals.iter().any(Option::is_some) {
        cols.push(Column::new("petal_rms_nm".into(), petals));
    }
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
    cols.extend(stat("strehl_k_otf", &|p| p.long_strehl_otf));
    cols.extend(stat("marechal_k", &|p| Some(p.marechal)));
    cols.extend(stat("residual_rms_nm", &|p| Some(p.residual_rms_nm)));
    cols.push(Column::new(
        "eta".into(),
        s.iter().map(|r| r.eta).collect::<Vec<Option<f64>>>(),
    ));
    cols.extend(stat("eta_loop", &|p| p.eta_loop));
    cols.push(Column::new(
        "unconverged_runs".into(),
        s.iter().map(|r| r.unconverged as u32).collect::<Vec<u32>>(),
    ));
    if s.iter().any(|p| p.petal_rms_nm.is_some()) {
        cols.extend(stat("petal_rms_nm", &|p| p.petal_rms_nm));
    }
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

/// Writes the per-job and per-point tables and the provenance file of one experiment.
pub fn write_experiment_tables(
    plan: &Plan,
    records: &[JobRecord],
    out_dir: &Path,
) -> anyhow::Result<Vec<PointSummary>> {
    let dir = out_dir.join("tables");
    anyhow::ensure!(
        crate::experiment::limits::contained(out_dir, &dir.join(&plan.name)),
        "table {} is not under the output folder {}",
        plan.name,
        out_dir.display()
    );
    let summary = summarise(records);
    write_frame(&mut runs_frame(records)?, &dir.join(&plan.name))?;
    write_frame(
        &mut summary_frame(&summary)?,
        &dir.join(format!("{}_summary", plan.name)),
    )?;
    let mut prov = format!(
        "# Provenance of {name}.csv / {name}_summary.csv\n# Every job draws its atmosphere and noise from (stream, seed) only: the stream is the file's\n# `stream`, or its `name` when it has none, so renaming an experiment changes every draw.\nexperiment = {name:?}\nfile = {file:?}\ncrate_version = {ver:?}\nmodel_version = {model:?}\nstream = {stream:?}\nseeds = {seeds:?}\n\n",
        name = plan.name,
        file = plan.file,
        ver = env!("CARGO_PKG_VERSION"),
        model = MODEL_VERSION,
        stream = plan.stream,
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

/// A table of any [`Tabular`] rows, one column per field.
pub fn frame_of<T: Tabular>(rows: &[T]) -> PolarsResult<DataFrame> {
    let cells: Vec<Vec<Cell>> = rows.iter().map(|r| r.cells()).collect();
    let columns = T::COLUMNS
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let name: PlSmallStr = (*name).into();
            let col = cells.iter().map(|r| &r[i]);
            match cells.first().map(|r| &r[i]) {
                Some(Cell::U(_)) => Column::new(
                    name,
                    col.map(|c| match c {
                        Cell::U(v) => *v,
                        _ => 0,
                    })
                    .collect::<Vec<u64>>(),
                ),
                Some(Cell::F(_) | Cell::OptF(_)) => Column::new(
                    name,
                    col.map(|c| match c {
                        Cell::F(v) => Some(*v),
                        Cell::OptF(v) => *v,
                        _ => None,
                    })
                    .collect::<Vec<Option<f64>>>(),
                ),
                Some(Cell::B(_)) => Column::new(
                    name,
                    col.map(|c| matches!(c, Cell::B(true)))
                        .collect::<Vec<bool>>(),
                ),
                _ => Column::new(
                    name,
                    col.map(|c| match c {
                        Cell::S(v) => v.clone(),
                        _ => String::new(),
                    })
                    .collect::<Vec<String>>(),
                ),
            }
        })
        .collect();
    DataFrame::new_infer_height(columns)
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

/// The rows of a `bench.csv` that [`write_frame`] wrote (`fourier-ao bench`), so a figure can be
/// drawn from a committed measurement instead of timing this machine again.
pub fn read_bench_csv(text: &str) -> Result<Vec<BenchRow>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let cells: Vec<&str> = line.split(',').map(|c| c.trim_matches('"')).collect();
        let get = |name: &str| -> Result<&str, String> {
            let i = header.iter().position(|h| *h == name);
            i.and_then(|i| cells.get(i).copied())
                .ok_or_else(|| format!("line {}: no column {name}", k + 2))
        };
        let num = |name: &str| -> Result<f64, String> {
            get(name)?
                .parse::<f64>()
                .map_err(|e| format!("line {}: {name}: {e}", k + 2))
        };
        let count = |name: &str| -> Result<usize, String> {
            get(name)?
                .parse::<usize>()
                .map_err(|e| format!("line {}: {name}: {e}", k + 2))
        };
        rows.push(BenchRow {
            n_lenslets: count("n_lenslets")?,
            reconstructor: get("reconstructor")?.to_string(),
            iterations: count("iterations")?,
            precision: get("precision")?.to_string(),
            us_per_frame: num("us_per_frame")?,
            transform_us: num("transform_us")?,
            iterate: get("iterate")?.to_string(),
            window: count("window")?,
            n_modes: count("n_modes")?,
            n_slopes: count("n_slopes")?,
            exact_matrix: get("exact_matrix")? == "true",
        });
    }
    Ok(rows)
}
