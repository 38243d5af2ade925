//! `fourier-ao schema [--write docs/experiments.md]`: the experiment file's field reference,
//! generated from the definitions that parse and validate a file.

use super::input_error;
use clap::Args;
use fourier_ao::experiment::schema::{MARKERS, markdown, with_reference};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SchemaArgs {
    /// replace the generated part of this Markdown file (between its two marker lines) instead
    /// of printing the reference
    #[arg(long)]
    pub write: Option<PathBuf>,
}

pub fn run(a: &SchemaArgs) -> anyhow::Result<()> {
    let reference = markdown();
    let Some(path) = &a.write else {
        print!("{reference}");
        return Ok(());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| input_error(format!("{}: cannot read: {e}", path.display())))?;
    let updated = with_reference(&text, &reference).ok_or_else(|| {
        input_error(format!(
            "{}: no generated part: the file needs the lines {:?} and {:?}",
            path.display(),
            MARKERS.0.trim_end(),
            MARKERS.1.trim_end()
        ))
    })?;
    fourier_ao::io::write_atomic(path, updated.as_bytes())
        .map_err(|e| input_error(format!("{}: cannot write: {e}", path.display())))?;
    println!("{}: field reference written", path.display());
    Ok(())
}
