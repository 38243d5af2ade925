//! `fourier-ao reproduce all|<id>`: every figure and table of the registry.

use super::distribute::{DistributeArgs, require_cached, run_shard};
use super::input_error;
use clap::Args;
use fourier_ao::experiment::Plan;
use fourier_ao::figures::{Figure, Judge, Outcome, REGISTRY, find};
use fourier_ao::pipeline::{Context, figure_plan, run_figure};
use fourier_ao::report;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// `all` or a figure / table id (see `fourier-ao list`)
    pub id: String,
    /// folder for the figures (PNG + SVG) and their README (`--quick` writes under FIGURES/quick)
    #[arg(long, default_value = "paper_figures")]
    pub figures: PathBuf,
    /// compare the fresh numbers with results/reference/ and exit non-zero on any failure
    #[arg(long)]
    pub check: bool,
    #[command(flatten)]
    pub dist: DistributeArgs,
}

/// The simulation plans of `figures` (the bench and the parameter table have none).
pub fn experiment_plans(figures: &[&Figure], quick: bool) -> anyhow::Result<Vec<Plan>> {
    figures
        .iter()
        .filter(|f| f.source.is_experiment())
        .map(|f| figure_plan(f, quick))
        .collect()
}

/// The figures an id names.
pub fn figures_of(id: &str) -> anyhow::Result<Vec<&'static Figure>> {
    if id == "all" {
        return Ok(REGISTRY.to_vec());
    }
    Ok(vec![find(id).ok_or_else(|| {
        input_error(format!(
            "unknown figure id '{id}'; known: all, {}",
            REGISTRY.iter().map(|f| f.id).collect::<Vec<_>>().join(", ")
        ))
    })?])
}

pub fn run(a: &ReproduceArgs, ctx: &Context) -> anyhow::Result<bool> {
    let figures = figures_of(&a.id)?;
    if let Some(spec) = &a.dist.shard {
        run_shard(spec, &experiment_plans(&figures, ctx.quick)?, ctx)?;
        return Ok(true);
    }
    if a.dist.cached_only {
        require_cached(&experiment_plans(&figures, ctx.quick)?, ctx)?;
    }
    let dir = if ctx.quick {
        a.figures.join("quick")
    } else {
        a.figures.clone()
    };
    let judge = Judge { quick: ctx.quick };
    let t0 = Instant::now();
    let mut outcomes: Vec<(&Figure, Outcome)> = Vec::new();
    for fig in figures {
        let outcome = run_figure(fig, ctx)?;
        (fig.draw)(&outcome, &dir)?;
        outcomes.push((fig, outcome));
    }
    let view: Vec<(&Figure, &Outcome)> = outcomes.iter().map(|(f, o)| (*f, o)).collect();
    report::paper_numbers(&view, &judge, &ctx.opts.out_dir)?;
    if a.id == "all" {
        report::readme(&view, &judge, &ctx.opts.out_dir, &dir)?;
    } else {
        for id in report::refresh_readme(&view, &judge, &dir)? {
            eprintln!(
                "{id}: a verdict on the paper's numbers changed; `reproduce all` rewrites the list of differences in {}",
                dir.join("README.md").display()
            );
        }
    }
    let cpu_s: f64 = view
        .iter()
        .filter_map(|(_, o)| o.experiment())
        .flat_map(|r| r.records.iter())
        .map(|r| r.wall_s)
        .sum();
    let jobs = view.iter().any(|(_, o)| o.experiment().is_some());
    eprintln!(
        "reproduce {}: {:.1} s{}",
        a.id,
        t0.elapsed().as_secs_f64(),
        if jobs {
            format!(" (the jobs' recorded compute time, cached ones included: {cpu_s:.0} CPU-s)")
        } else {
            String::new()
        }
    );
    if a.check {
        super::check::check(&view, ctx.quick)
    } else {
        Ok(true)
    }
}
