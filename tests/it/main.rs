//! Integration tests, one binary (one link), one module per concept.

mod calibration;
mod cli;
mod common;
mod control;
mod dm;
mod dm_lattice;
mod dm_lattice_cli;
mod fuzz_cases;
mod harness;
mod health;
mod outputs;
mod physics;
mod pupils;
mod pyramid;
mod pyramid_loop;
mod reconstruct;
mod regression;
mod slurm;
mod spiders;
mod structure;
