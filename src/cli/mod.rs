//! Subcommands. Library errors caused by what the user gave are wrapped in [`InputError`] so that
//! `main` exits with code 2.

mod bench;
mod check;
mod reconstruct;
mod report;
mod reproduce;
mod run;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Bad input (a file, field or value the user gave): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Shorthand: an `anyhow` error that exits with code 2.
pub fn input_error(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

#[derive(Parser, Debug)]
#[command(
    name = "fourier-ao",
    version,
    about = "Reproduction harness for Bond et al. 2017, iterative Fourier-domain wave-front reconstruction"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// output folder for tables, recordings and the run cache
    #[arg(long, global = true, default_value = "results")]
    pub out: PathBuf,
    /// worker threads (default: all cores)
    #[arg(long, global = true)]
    pub jobs: Option<usize>,
    /// few seeds and frames, for a fast look
    #[arg(long, global = true)]
    pub quick: bool,
    /// do not write Rerun recordings
    #[arg(long, global = true)]
    pub no_rerun: bool,
}

impl Cli {
    pub fn run_options(&self) -> fourier_ao::experiment::RunOptions {
        use std::io::IsTerminal;
        fourier_ao::experiment::RunOptions {
            out_dir: self.out.clone(),
            rerun: !self.no_rerun,
            progress: std::io::stderr().is_terminal(),
            threads: self.jobs,
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Reconstruct a phase from your own Shack–Hartmann slopes (.npy files).
    ///
    /// Inputs are 2-D nL×nL arrays in C order indexed [row = y][col = x]. Slopes are f64 (or f32)
    /// phase differences across one lenslet pitch d, in radians at the WFS wavelength, centred on
    /// each lenslet; values outside valid lenslets are ignored. The mask may be bool, uint8 or
    /// float (non-zero = valid). The output is the f64 phase in radians on the pupil pixel grid
    /// (nL·P × nL·P, pixel centres at (j + ½)·d/P from the pupil corner), piston removed over the
    /// valid lenslets; --out-grid adds the N×N reconstruction grid (lenslet corners).
    #[command(verbatim_doc_comment)]
    Reconstruct(reconstruct::ReconstructArgs),
    /// Run one experiment file: tables under OUT/tables, recordings under OUT/recordings.
    Run(run::RunArgs),
    /// List the experiments and figure ids.
    List,
    /// Reproduce every figure and table of the paper (`all`) or one of them.
    Reproduce(reproduce::ReproduceArgs),
    /// `reference update [--fast]`: rewrite the regression references from a fresh run.
    Reference(check::ReferenceArgs),
    /// Time the reconstructors (tables/bench.csv) and the end-to-end loop (tables/bench_e2e.csv).
    Bench(bench::BenchArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let opts = cli.run_options();
    let quick = cli.quick;
    match &cli.command {
        Command::Reconstruct(args) => reconstruct::run(args).map(|_| ExitCode::SUCCESS),
        Command::Run(args) => run::run(args, &opts, quick).map(|_| ExitCode::SUCCESS),
        Command::List => {
            println!("{:<22} {:<36} what", "id", "experiment file");
            for i in fourier_ao::experiment::registry::ITEMS {
                println!("{:<22} {:<36} {}", i.id, i.file, i.what);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench(args) => bench::run(args, &cli.out, quick).map(|_| ExitCode::SUCCESS),
        Command::Reference(args) => check::reference(args, &opts, quick).map(|_| ExitCode::SUCCESS),
        Command::Reproduce(args) => reproduce::run(args, &opts, quick).map(|ok| {
            if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }),
    }
}
