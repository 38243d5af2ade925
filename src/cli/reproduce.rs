//! `fourier-ao reproduce all|<id>`: every figure and table of the paper.

use super::input_error;
use super::report;
use clap::Args;
use fourier_ao::bench::bench_all;
use fourier_ao::experiment::registry::{ITEMS, Item, find};
use fourier_ao::experiment::{Plan, RunOptions, run_plan};
use fourier_ao::figures::{self, ExperimentResult};
use fourier_ao::tables::{bench_frame, write_experiment_tables, write_frame};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// `all` or a figure / table id (see `fourier-ao list`)
    pub id: String,
    /// folder for the figures (PNG + SVG) and their README
    #[arg(long, default_value = "paper_figures")]
    pub figures: PathBuf,
    /// compare the fresh numbers with results/reference/ and exit non-zero on any failure
    #[arg(long)]
    pub check: bool,
}

/// `experiments/fig-ops.toml`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpsSpec {
    pub name: String,
    pub description: String,
    pub n_lenslets: Vec<usize>,
    pub iterations: Vec<usize>,
    pub frames: usize,
    pub mvm_exact_max_lenslets: usize,
    #[serde(default)]
    pub quick: Option<OpsQuick>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpsQuick {
    pub n_lenslets: Option<Vec<usize>>,
    pub frames: Option<usize>,
}

pub fn ops_spec(item: &Item, quick: bool) -> anyhow::Result<OpsSpec> {
    let mut s: OpsSpec = toml::from_str(item.text).map_err(|e| {
        input_error(format!(
            "{}: {}",
            item.file,
            e.to_string().replace('\n', " | ")
        ))
    })?;
    if quick && let Some(q) = &s.quick {
        if let Some(n) = &q.n_lenslets {
            s.n_lenslets = n.clone();
        }
        if let Some(f) = q.frames {
            s.frames = f;
        }
    }
    if s.n_lenslets.iter().any(|&n| n < 2) || s.frames == 0 {
        return Err(input_error(format!(
            "{}: n_lenslets must be ≥ 2 and frames ≥ 1",
            item.file
        )));
    }
    Ok(s)
}

/// Runs one experiment item and writes its tables.
pub fn run_item(item: &Item, opts: &RunOptions, quick: bool) -> anyhow::Result<ExperimentResult> {
    let plan = Plan::from_toml(item.text, item.file, quick, None)
        .map_err(|e| input_error(e.to_string()))?;
    run_and_tabulate(plan, opts)
}

/// Runs a plan (cached jobs are loaded), writes its tables and reports the wall time.
pub fn run_and_tabulate(plan: Plan, opts: &RunOptions) -> anyhow::Result<ExperimentResult> {
    let t0 = Instant::now();
    let records = run_plan(&plan, opts)?;
    let summary = write_experiment_tables(&plan, &records, &opts.out_dir)?;
    eprintln!(
        "  {:<20} {:>4} jobs {:>7.1} s",
        plan.name,
        records.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(ExperimentResult {
        plan,
        records,
        summary,
    })
}

pub fn run(a: &ReproduceArgs, opts: &RunOptions, quick: bool) -> anyhow::Result<bool> {
    let items: Vec<&Item> = if a.id == "all" {
        ITEMS.iter().collect()
    } else {
        vec![find(&a.id).ok_or_else(|| {
            input_error(format!(
                "unknown figure id '{}'; known: all, {}",
                a.id,
                ITEMS.iter().map(|i| i.id).collect::<Vec<_>>().join(", ")
            ))
        })?]
    };
    let t0 = Instant::now();
    let mut results: BTreeMap<&str, ExperimentResult> = BTreeMap::new();
    let mut bench_rows = Vec::new();
    let dir = &a.figures;
    for item in items {
        match item.id {
            "table1" => {
                let plan = Plan::from_toml(item.text, item.file, quick, None)
                    .map_err(|e| input_error(e.to_string()))?;
                report::table1(&plan, dir, &opts.out_dir)?;
            }
            "fig-ops" => {
                let spec = ops_spec(item, quick)?;
                let t = Instant::now();
                eprintln!("  {}: {}", spec.name, spec.description);
                let rows = bench_all(
                    &spec.n_lenslets,
                    &spec.iterations,
                    spec.frames,
                    spec.mvm_exact_max_lenslets,
                );
                write_frame(
                    &mut bench_frame(&rows)?,
                    &opts.out_dir.join("tables").join("bench"),
                )?;
                figures::fig_ops(&rows, dir)?;
                eprintln!(
                    "  {:<20} {:>4} rows {:>7.1} s",
                    "fig-ops",
                    rows.len(),
                    t.elapsed().as_secs_f64()
                );
                bench_rows = rows;
            }
            id => {
                let r = run_item(item, opts, quick)?;
                match id {
                    "fig-extended-slopes" => figures::fig_extended_slopes(&r, dir)?,
                    "fig-ol-strehl" => figures::fig_ol_strehl(&r, dir)?,
                    "fig-ol-psd" => figures::fig_ol_psd(&r, dir)?,
                    "fig-ol-noise" => figures::fig_ol_noise(&r, dir)?,
                    "fig-cl-strehl" => figures::fig_cl_strehl(&r, dir)?,
                    "fig-cl-noise" => figures::fig_cl_noise(&r, dir)?,
                    "fig-cl-stability" => figures::fig_cl_stability(&r, dir)?,
                    "fig-cl-psf" => figures::fig_cl_psf(&r, dir)?,
                    other => unreachable!("registry item {other} has no figure"),
                }
                results.insert(item.id, r);
            }
        }
    }
    report::paper_numbers(&results, &opts.out_dir)?;
    if a.id == "all" {
        report::readme(
            &results,
            &bench_rows,
            dir,
            quick,
            t0.elapsed().as_secs_f64(),
        )?;
    }
    eprintln!("reproduce {}: {:.1} s", a.id, t0.elapsed().as_secs_f64());
    let ok = if a.check {
        super::check::check(&results, quick)?
    } else {
        true
    };
    Ok(ok)
}
