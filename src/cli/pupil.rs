//! `fourier-ao pupil FILE.toml OUT.npy [--case LABEL]`: the pupil transmission a point of an
//! experiment runs on, written as a `.npy` map, so that another simulator (OOPAO's
//! `Telescope(pupil=…)`, `tools/versus-oopao`) can be given the very same mask.

use super::input_error;
use super::run::load_plan;
use clap::Args;
use fourier_ao::experiment::resolve::pupil_transmission;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PupilArgs {
    /// experiment file (TOML)
    pub file: PathBuf,
    /// where to write the map: float64, C order, nL·P × nL·P pixels [row = y][col = x], the
    /// transmission in [0, 1] (binary for the circle and for supersample = 1)
    pub output: PathBuf,
    /// the case whose first point's pupil is written (default: the first point of the file)
    #[arg(long)]
    pub case: Option<String>,
}

pub fn run(a: &PupilArgs) -> anyhow::Result<()> {
    let plan = load_plan(&a.file, false, None)?;
    let point = match &a.case {
        None => plan.points.first(),
        Some(c) => plan.points.iter().find(|p| &p.case == c),
    }
    .ok_or_else(|| {
        let cases: Vec<&str> = plan.points.iter().map(|p| p.case.as_str()).collect();
        input_error(format!(
            "{}: case: no case {:?}; the cases are {cases:?}",
            a.file.display(),
            a.case.as_deref().unwrap_or("")
        ))
    })?;
    let map = pupil_transmission(&point.config.telescope, point.resolved.pupil_px);
    fourier_ao::io::write_atomic(&a.output, &fourier_ao::io::npy::to_bytes(&map))
        .map_err(|e| input_error(format!("{}: cannot write: {e}", a.output.display())))?;
    let lit = map.iter().filter(|&&t| t > 0.0).count();
    let t = &point.config.telescope;
    println!(
        "{}: {} × {} px, {lit} lit, pupil {}, obstruction fraction {} (the DM's radius rule)",
        a.output.display(),
        map.nrows(),
        map.ncols(),
        t.pupil,
        t.pupil.obstruction_fraction(t.diameter_m)
    );
    Ok(())
}
