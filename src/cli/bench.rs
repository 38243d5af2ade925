//! `fourier-ao bench`: reconstructor timings (`tables/bench.csv`) and the end-to-end closed-loop
//! frame rate with its split (`tables/bench_e2e.csv`), single thread.

use super::input_error;
use clap::Args;
use fourier_ao::bench::{OpsSpec, bench_all, bench_e2e};
use fourier_ao::figures::find;
use fourier_ao::pipeline::figure_plan;
use fourier_ao::tables::{frame_of, write_frame};
use std::path::Path;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// only the end-to-end closed loop (skip the reconstructor table)
    #[arg(long)]
    pub e2e_only: bool,
    /// end-to-end loop without photon and read noise (to isolate the WFS noise cost)
    #[arg(long)]
    pub no_noise: bool,
}

pub fn run(a: &BenchArgs, out: &Path, quick: bool) -> anyhow::Result<()> {
    let ops = find("fig-ops").expect("registered");
    let spec =
        OpsSpec::from_toml(ops.text, ops.file, quick).map_err(|e| input_error(e.to_string()))?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let rows = if a.e2e_only {
        Vec::new()
    } else {
        pool.install(|| bench_all(&spec))?
    };
    if !rows.is_empty() {
        write_frame(&mut frame_of(&rows)?, &out.join("tables").join("bench"))?;
    }
    println!(
        "{:>5} {:<18} {:>4} {:<8} {:>4} {:>5} {:>12} {:>12} {:>7} {:>10}",
        "nL",
        "reconstructor",
        "it",
        "iterate",
        "N",
        "prec",
        "µs/frame",
        "transforms",
        "other",
        "MVM/this"
    );
    for r in &rows {
        // Ratio to the MVM of the same size and precision.
        let mvm = rows
            .iter()
            .find(|m| {
                m.n_lenslets == r.n_lenslets
                    && m.reconstructor == "mvm"
                    && m.precision == r.precision
            })
            .map_or(f64::NAN, |m| m.us_per_frame);
        let note = if r.reconstructor == "mvm" && !r.exact_matrix {
            " (matrix of the true shape, random entries)"
        } else {
            ""
        };
        let (transforms, other) = match r.outside_transforms() {
            Some(share) => (
                format!("{:.1}", r.transform_us),
                format!("{:.0} %", 100.0 * share),
            ),
            None => ("-".into(), "-".into()),
        };
        println!(
            "{:>5} {:<18} {:>4} {:<8} {:>4} {:>5} {:>12.1} {:>12} {:>7} {:>10.1}{note}",
            r.n_lenslets,
            r.reconstructor,
            r.iterations,
            r.iterate,
            if r.window > 0 {
                (r.n_lenslets + 2 * r.window).to_string()
            } else {
                "-".into()
            },
            r.precision,
            r.us_per_frame,
            transforms,
            other,
            mvm / r.us_per_frame
        );
    }
    // The SPHERE-like closed loop of fig-cl-psf's Gerchberg case, built like the experiment's.
    let plan = figure_plan(find("fig-cl-psf").expect("registered"), false)?;
    let base = plan
        .points
        .iter()
        .find(|p| p.case.starts_with("gerchberg"))
        .expect("case");
    let mut config = base.config.clone();
    config.outputs.psf = false;
    if a.no_noise {
        config.wfs.noise = false;
    }
    let point = base
        .reconfigured(config)
        .map_err(|e| input_error(format!("{}: {}", e.field, e.message)))?;
    let frames = if quick { 100 } else { 500 };
    let label = "sphere-like closed loop gerchberg 2 (diffractive SH; 3 layers)";
    let e = pool.install(|| bench_e2e(&point, label, frames))?;
    write_frame(
        &mut frame_of(std::slice::from_ref(&e))?,
        &out.join("tables").join("bench_e2e"),
    )?;
    println!(
        "\nend-to-end SPHERE-like closed loop: {:.0} frames/s (atmosphere {:.2} ms, WFS {:.2} ms, reconstruction {:.2} ms, science {:.2} ms per frame)",
        e.frames_per_s, e.atmosphere_ms, e.wfs_ms, e.reconstruction_ms, e.science_ms
    );
    Ok(())
}
