//! Subcommands. Library errors caused by what the user gave are [`InputError`]s, so that `main`
//! exits with code 2.

mod bench;
mod check;
mod distribute;
mod pupil;
mod reconstruct;
mod reproduce;
mod run;
mod schema;
mod slurm;

use clap::{Parser, Subcommand};
use fourier_ao::pipeline::Context;
pub use fourier_ao::pipeline::{InputError, input_error};
use fourier_ao::tables::Provenance;
use std::path::PathBuf;
use std::process::ExitCode;

/// The output folder when `--out` is not given.
pub const DEFAULT_OUT: &str = "results";

#[derive(Parser, Debug)]
#[command(
    name = "fourier-ao",
    version,
    about = "Reproduction harness for Bond et al. 2017, iterative Fourier-domain wave-front reconstruction"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// output folder for tables, recordings and the run cache (`--quick` writes under OUT/quick)
    #[arg(long, global = true, default_value = DEFAULT_OUT)]
    pub out: PathBuf,
    /// worker threads, at least 1 (default: all cores)
    #[arg(long, global = true, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// few seeds and frames, for a fast look (written beside the full-scale results, never over them)
    #[arg(long, global = true)]
    pub quick: bool,
    /// do not write Rerun recordings
    #[arg(long, global = true)]
    pub no_rerun: bool,
    /// compute again the cached jobs whose recording is missing (computed with --no-rerun or under
    /// another experiment sharing their stream), to write it; the same numbers
    #[arg(long, global = true, conflicts_with = "no_rerun")]
    pub record_cached: bool,
}

/// Which of [`HARNESS_OPTIONS`] the command line gave under `reconstruct` (to refuse them).
pub fn harness_options_given(m: &clap::ArgMatches) -> Vec<&'static str> {
    let Some(("reconstruct", sub)) = m.subcommand() else {
        return Vec::new();
    };
    HARNESS_OPTIONS
        .into_iter()
        .filter(|(id, _)| sub.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
        .map(|(_, long)| long)
        .collect()
}

/// The global options of the experiment commands, which `reconstruct` does not use (its
/// `--out` is its own: the phase file).
const HARNESS_OPTIONS: [(&str, &str); 4] = [
    ("jobs", "jobs"),
    ("quick", "quick"),
    ("no_rerun", "no-rerun"),
    ("record_cached", "record-cached"),
];

/// The command line, with the experiment commands' global options hidden from `reconstruct`'s
/// help and refused there (they would mean nothing): the subcommand holds hidden options of the
/// same names, which take the place of the global ones.
pub fn command() -> clap::Command {
    use clap::{Arg, ArgAction};
    let cmd = <Cli as clap::CommandFactory>::command();
    cmd.mut_subcommand("reconstruct", |s| {
        HARNESS_OPTIONS.into_iter().fold(s, |s, (id, long)| {
            let arg = Arg::new(id).long(long).hide(true);
            s.arg(if id == "jobs" {
                arg.num_args(1).value_parser(parse_jobs)
            } else {
                arg.action(ArgAction::SetTrue)
            })
        })
    })
}

/// `--jobs`: a thread count of at least 1.
fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("'{s}' is not a thread count of at least 1")),
    }
}

/// Git commit of the working tree, if any (the edge of the harness runs programs, not the tables).
fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

impl Cli {
    /// Output folder of this invocation: quick runs go to `OUT/quick`.
    pub fn out_dir(&self) -> PathBuf {
        if self.quick {
            self.out.join("quick")
        } else {
            self.out.clone()
        }
    }

    pub fn context(&self) -> Context {
        use std::io::IsTerminal;
        Context {
            opts: fourier_ao::experiment::RunOptions {
                out_dir: self.out_dir(),
                rerun: !self.no_rerun,
                progress: std::io::stderr().is_terminal(),
                threads: self.jobs,
                shard: None,
                record_cached: self.record_cached,
            },
            quick: self.quick,
            provenance: Provenance {
                git_commit: git_commit(),
            },
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Reconstruct a phase from your own Shack–Hartmann slopes (.npy files).
    ///
    /// Layout: 2-D nL×nL arrays in C order indexed [row = y][col = x]; the mask may be bool,
    /// uint8 or float (non-zero = valid); values of the slopes outside valid lenslets are ignored,
    /// NaN and infinity included (inside, they are an error naming the lenslet).
    ///
    /// Slopes: the phase difference across one lenslet pitch d, in radians at the WFS
    /// wavelength, centred on the lenslet: s_x = φ(x + d/2) − φ(x − d/2) with x along the column
    /// index, s_y likewise along the row index. A wave-front angle θ (radians) gives
    /// s = 2π·d·θ/λ; a centroid shift of c pixels of p radians on the sky gives s = 2π·d·c·p/λ.
    ///
    /// Output: the f64 phase in radians on the pupil pixel grid (nL·P × nL·P, pixel centres at
    /// (j + ½)·d/P from the pupil's corner), piston removed over the valid lenslets' pixels.
    /// --out-grid adds the N×N reconstruction grid of lenslet corners (N = nL + 2·window; the
    /// first lenslet's lower-left corner is grid index [window, window]), piston of the filter.
    ///
    /// Presets: --preset single-frame (the default) applies the periodic condition, iterates
    /// Gerchberg until the extrapolated slopes converge (the count is reported) and takes
    /// tip/tilt from the mean slopes, adding the plane back after; --preset closed-loop is the
    /// paper's loop setting (2 iterations, no periodic condition, no tip/tilt step), right for a
    /// loop's residual slopes but not for one frame of full turbulence. Each flag overrides its
    /// preset (--iterations N, --no-periodic, --no-tip-tilt, …).
    #[command(verbatim_doc_comment)]
    Reconstruct(Box<reconstruct::ReconstructArgs>),
    /// Run one experiment file: tables under OUT/tables, recordings under OUT/recordings.
    Run(run::RunArgs),
    /// List the figure and table ids and their experiment files.
    List,
    /// Reproduce every figure and table of the paper (`all`) or one of them.
    Reproduce(reproduce::ReproduceArgs),
    /// `reference update [ID …] [--fast]`: rewrite the regression references (of these ids only)
    /// from a fresh run.
    Reference(check::ReferenceArgs),
    /// Time the reconstructors (tables/bench.csv) and the end-to-end loop (tables/bench_e2e.csv).
    Bench(bench::BenchArgs),
    /// `slurm submit <reproduce|run …> --tasks N`, `slurm status <run-id>`: run on a Slurm cluster.
    Slurm(slurm::SlurmArgs),
    /// Write the pupil transmission of an experiment's case as a .npy map (for another simulator).
    Pupil(pupil::PupilArgs),
    /// Print the experiment file's field reference (Markdown): every table and field with its
    /// type, unit, default, allowed values and meaning.
    Schema(schema::SchemaArgs),
}

pub fn run(cli: Cli, given: &[&'static str]) -> anyhow::Result<ExitCode> {
    let ctx = cli.context();
    match &cli.command {
        Command::Reconstruct(args) => {
            if let Some(id) = given.first() {
                return Err(input_error(format!(
                    "reconstruct: --{id} is an option of the experiment commands (run, reproduce, \
                     bench, slurm); reconstruct writes only --out PHASE.npy"
                )));
            }
            reconstruct::run(args).map(|_| ExitCode::SUCCESS)
        }
        Command::Run(args) => run::run(args, &ctx).map(|_| ExitCode::SUCCESS),
        Command::Pupil(args) => {
            if let Some(id) = given.first() {
                return Err(input_error(format!(
                    "pupil: --{id} is an option of the experiment commands (run, reproduce, \
                     bench, slurm); pupil writes only OUT.npy"
                )));
            }
            pupil::run(args).map(|_| ExitCode::SUCCESS)
        }
        Command::Schema(args) => schema::run(args).map(|_| ExitCode::SUCCESS),
        Command::List => {
            println!("{:<22} {:<36} what", "id", "experiment file");
            for f in fourier_ao::figures::REGISTRY {
                println!("{:<22} {:<36} {}", f.id, f.file, f.what);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench(args) => {
            bench::run(args, &cli.out_dir(), cli.quick).map(|_| ExitCode::SUCCESS)
        }
        Command::Reference(args) => check::reference(args, &ctx).map(|_| ExitCode::SUCCESS),
        Command::Slurm(args) => slurm::run(args, &cli).map(|_| ExitCode::SUCCESS),
        Command::Reproduce(args) => reproduce::run(args, &ctx).map(|ok| {
            if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }),
    }
}
