//! `fourier-ao bench`: reconstructor timings (`tables/bench.csv`) and the end-to-end closed-loop
//! frame rate with its split (`tables/bench_e2e.csv`), single thread.

use super::reproduce::ops_spec;
use clap::Args;
use fourier_ao::bench::{bench_all, bench_e2e};
use fourier_ao::experiment::Plan;
use fourier_ao::experiment::registry::find;
use fourier_ao::io::write_atomic;
use fourier_ao::tables::{bench_frame, write_frame};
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
    let item = find("fig-ops").expect("registered");
    let spec = ops_spec(item, quick)?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let rows = if a.e2e_only {
        Vec::new()
    } else {
        pool.install(|| {
            bench_all(
                &spec.n_lenslets,
                &spec.iterations,
                spec.frames,
                spec.mvm_exact_max_lenslets,
            )
        })
    };
    if !rows.is_empty() {
        write_frame(&mut bench_frame(&rows)?, &out.join("tables").join("bench"))?;
    }
    println!(
        "{:>5} {:<18} {:>4} {:<8} {:>4} {:>5} {:>12} {:>10}",
        "nL", "reconstructor", "it", "iterate", "N", "prec", "µs/frame", "MVM/this"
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
        println!(
            "{:>5} {:<18} {:>4} {:<8} {:>4} {:>5} {:>12.1} {:>10.1}{note}",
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
            mvm / r.us_per_frame
        );
    }
    let sphere = find("fig-cl-psf").expect("registered");
    let plan = Plan::from_toml(sphere.text, sphere.file, false, Some(1))
        .map_err(|e| super::input_error(e.to_string()))?;
    let mut config = plan
        .points
        .iter()
        .find(|p| p.case.starts_with("gerchberg"))
        .expect("case")
        .config
        .clone();
    config.outputs.psf = false;
    if a.no_noise {
        config.system.noise = false;
    }
    let frames = if quick { 100 } else { 500 };
    let e = pool.install(|| bench_e2e(&config, frames));
    let csv = format!(
        "config,frames,frames_per_s,atmosphere_ms,wfs_ms,reconstruction_ms,science_ms\nsphere-like closed loop gerchberg 2 (diffractive SH; 3 layers),{},{:.1},{:.3},{:.3},{:.3},{:.3}\n",
        e.frames, e.frames_per_s, e.atmosphere_ms, e.wfs_ms, e.reconstruction_ms, e.science_ms
    );
    write_atomic(&out.join("tables").join("bench_e2e.csv"), csv.as_bytes())?;
    println!(
        "\nend-to-end SPHERE-like closed loop: {:.0} frames/s (atmosphere {:.2} ms, WFS {:.2} ms, reconstruction {:.2} ms, science {:.2} ms per frame)",
        e.frames_per_s, e.atmosphere_ms, e.wfs_ms, e.reconstruction_ms, e.science_ms
    );
    Ok(())
}
