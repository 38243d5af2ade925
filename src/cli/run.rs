//! `fourier-ao run <file.toml>`: one experiment → tables, a figure (+ recordings), and the
//! loop-health advice before and verdicts after.

use super::distribute::{DistributeArgs, require_cached, run_shard};
use super::input_error;
use clap::Args;
use fourier_ao::experiment::Plan;
use fourier_ao::pipeline::{Context, run_and_tabulate};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// experiment file (TOML)
    pub file: PathBuf,
    /// number of seeds (overrides the file)
    #[arg(long)]
    pub seeds: Option<u64>,
    #[command(flatten)]
    pub dist: DistributeArgs,
}

/// Loads and validates an experiment file; errors are input errors (exit 2).
pub fn load_plan(file: &std::path::Path, quick: bool, seeds: Option<u64>) -> anyhow::Result<Plan> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| input_error(format!("{}: cannot read: {e}", file.display())))?;
    Plan::from_toml(&text, &file.display().to_string(), quick, seeds)
        .map_err(|e| input_error(e.to_string()))
}

pub fn run(a: &RunArgs, ctx: &Context) -> anyhow::Result<()> {
    let plan = load_plan(&a.file, ctx.quick, a.seeds)?;
    if let Some(spec) = &a.dist.shard {
        return run_shard(spec, &[plan], ctx);
    }
    if a.dist.cached_only {
        require_cached(std::slice::from_ref(&plan), ctx)?;
    }
    for advice in fourier_ao::health::advice(&plan) {
        eprintln!("warning: {advice}");
    }
    let result = run_and_tabulate(plan, ctx)?;
    let verdicts = fourier_ao::health::verdicts(&result.plan, &result.records);
    let figure = fourier_ao::figures::run::draw(&result.plan, &result.summary, &ctx.opts.out_dir)?;
    let summary = result.summary;
    println!(
        "{:<48} {:>8} {:>8} {:>8} {:>10}",
        "point", "SR_K", "±95%", "Maréchal", "rms [nm]"
    );
    for s in &summary {
        println!(
            "{:<48} {:>8.4} {:>8.4} {:>8.4} {:>10.1}",
            s.label,
            s.long_strehl.mean,
            s.long_strehl.ci95,
            s.marechal.mean,
            s.residual_rms_nm.mean
        );
    }
    eprintln!("figure: {}", figure.display());
    for v in &verdicts {
        eprintln!("warning: {v}");
    }
    if !verdicts.is_empty() {
        eprintln!(
            "warning: {} of {} runs did not converge; their rows are not converged results",
            verdicts.len(),
            result.records.len()
        );
    }
    Ok(())
}
