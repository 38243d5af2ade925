//! Paper Table 1: the simulation parameters as resolved from the configuration's defaults.

use super::{Figure, Source, no_claims, no_notes};
use crate::experiment_file;
use crate::io::write_atomic;
use std::fmt::Write as _;

const FILE: (&str, &str) = experiment_file!("table1");

pub const FIGURE: Figure = Figure {
    id: "table1",
    title: "Table 1",
    what: "simulation parameters as resolved from the configuration",
    file: FILE.0,
    text: FILE.1,
    source: Source::Parameters,
    cases: &[],
    images: &["table1.md"],
    numbers: &[],
    draw: |o, dir| {
        let rows = o
            .parameters()
            .ok_or_else(|| anyhow::anyhow!("table1 needs the resolved parameters"))?;
        let mut md = String::from(
            "# Table 1 — simulation parameters (resolved from the configuration)\n\n| Parameter | Ours | Paper |\n|---|---|---|\n",
        );
        for (k, v, p) in rows {
            let _ = writeln!(md, "| {k} | {v} | {p} |");
        }
        write_atomic(&dir.join("table1.md"), md.as_bytes())?;
        Ok(())
    },
    claims: no_claims,
    notes: no_notes,
};
