//! Subcommands. Library errors caused by what the user gave are wrapped in [`InputError`] so that
//! `main` exits with code 2.

mod reconstruct;

use clap::{Parser, Subcommand};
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
#[command(name = "fourier-ao", version, about = "Reproduction harness for Bond et al. 2017, iterative Fourier-domain wave-front reconstruction")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Reconstruct a phase from your own Shack–Hartmann slopes (.npy files).
    Reconstruct(reconstruct::ReconstructArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Reconstruct(args) => reconstruct::run(&args).map(|_| ExitCode::SUCCESS),
    }
}
