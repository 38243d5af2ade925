//! The one path from a figure's file to its outcome: parse and validate (plan), run (rayon, cache),
//! tabulate (polars) and write the experiment's comparison recording — shared by `reproduce`,
//! `--check`, `reference update` and `run`. Errors the user caused are [`InputError`]s (exit
//! code 2).

use crate::bench::{OpsSpec, bench_all};
use crate::experiment::describe;
use crate::experiment::run::missing_recordings;
use crate::experiment::{Plan, RunOptions, run_plan};
use crate::figures::{Figure, Outcome, Source};
use crate::results::ExperimentResult;
use crate::tables::{
    Provenance, frame_of, read_bench_csv, string_frame, write_experiment_tables, write_frame,
};
use std::time::Instant;

/// Bad input (a file, field or value the user gave): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Shorthand: an `anyhow` error that exits with code 2.
pub fn input_error(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

/// How a pipeline run goes: where to write, whether it is a quick run, what to stamp on tables.
#[derive(Debug, Clone)]
pub struct Context {
    pub opts: RunOptions,
    pub quick: bool,
    pub provenance: Provenance,
}

/// A figure's plan, validated, with the cases the figure reads checked.
pub fn figure_plan(fig: &Figure, quick: bool) -> anyhow::Result<Plan> {
    let plan =
        Plan::from_toml(fig.text, fig.file, quick, None).map_err(|e| input_error(e.to_string()))?;
    fig.check_cases(&plan)
        .map_err(|e| input_error(e.to_string()))?;
    Ok(plan)
}

/// Runs a plan (cached jobs are loaded), writes its tables and reports the wall time.
pub fn run_and_tabulate(plan: Plan, ctx: &Context) -> anyhow::Result<ExperimentResult> {
    let t0 = Instant::now();
    if !plan.quick_changes.is_empty() {
        eprintln!(
            "  {:<20} --quick: {}",
            plan.name,
            plan.quick_changes.join(", ")
        );
    }
    let records = run_plan(&plan, &ctx.opts)?;
    let unrecorded = missing_recordings(&plan, &ctx.opts);
    if unrecorded > 0 {
        eprintln!(
            "  {:<20} {unrecorded} jobs came from the cache without their recording under {} \
             (computed with --no-rerun or under another experiment on their stream); \
             --record-cached computes them again with it",
            plan.name,
            ctx.opts
                .out_dir
                .join("recordings")
                .join(&plan.name)
                .display()
        );
    }
    let summary = write_experiment_tables(&plan, &records, &ctx.opts.out_dir)?;
    let result = ExperimentResult {
        plan,
        records,
        summary,
    };
    #[cfg(feature = "viz")]
    if ctx.opts.rerun {
        crate::record::write_summary(&ctx.opts.out_dir, &result)?;
    }
    let unconverged: usize = result.summary.iter().map(|s| s.unconverged).sum();
    let health = match unconverged {
        0 => String::new(),
        1 => " (1 run not converged)".to_string(),
        k => format!(" ({k} runs not converged)"),
    };
    eprintln!(
        "  {:<20} {:>4} jobs {:>7.1} s{health}",
        result.plan.name,
        result.records.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(result)
}

/// Runs one figure's source and writes its tables.
pub fn run_figure(fig: &Figure, ctx: &Context) -> anyhow::Result<Outcome> {
    let tables = ctx.opts.out_dir.join("tables");
    match fig.source {
        Source::Experiment => Ok(Outcome::Experiment(run_and_tabulate(
            figure_plan(fig, ctx.quick)?,
            ctx,
        )?)),
        Source::Parameters => {
            let plan = figure_plan(fig, ctx.quick)?;
            let rows = describe::table1(&plan.points[0])?;
            let cells: Vec<Vec<String>> = rows
                .iter()
                .map(|(k, v, p)| vec![k.clone(), v.clone(), p.clone()])
                .collect();
            write_frame(
                &mut string_frame(&["parameter", "ours", "paper"], &cells)?,
                &tables.join(fig.id),
            )?;
            Ok(Outcome::Parameters(rows))
        }
        Source::Probe(probe) => {
            let t = Instant::now();
            let r = probe(fig.text, fig.file, ctx.quick)?;
            for n in &r.notes {
                eprintln!("  {:<20} {n}", r.name);
            }
            r.write(&tables)?;
            #[cfg(feature = "viz")]
            if ctx.opts.rerun {
                crate::record::write_probe(&ctx.opts.out_dir, &r)?;
            }
            eprintln!(
                "  {:<20} {:>4} rows {:>7.1} s",
                r.name,
                r.len(),
                t.elapsed().as_secs_f64()
            );
            Ok(Outcome::Probe(r))
        }
        Source::Bench => {
            // Timings are this machine's: a full run draws the figure from the measurement in
            // `tables/bench.csv` (`fourier-ao bench`), so regenerating it changes nothing; only
            // without that file (or with --quick) is the machine timed here.
            let committed = tables.join("bench.csv");
            if !ctx.quick
                && let Ok(text) = std::fs::read_to_string(&committed)
            {
                let rows = read_bench_csv(&text)
                    .map_err(|e| input_error(format!("{}: {e}", committed.display())))?;
                eprintln!(
                    "  {:<20} {:>4} rows from {} (`fourier-ao bench` measures this machine)",
                    fig.id,
                    rows.len(),
                    committed.display()
                );
                return Ok(Outcome::Bench(rows));
            }
            let spec = OpsSpec::from_toml(fig.text, fig.file, ctx.quick)
                .map_err(|e| input_error(e.to_string()))?;
            let t = Instant::now();
            eprintln!("  {}: {}", spec.name, spec.description);
            let rows = bench_all(&spec)?;
            write_frame(&mut frame_of(&rows)?, &tables.join("bench"))?;
            eprintln!(
                "  {:<20} {:>4} rows {:>7.1} s",
                fig.id,
                rows.len(),
                t.elapsed().as_secs_f64()
            );
            Ok(Outcome::Bench(rows))
        }
    }
}
