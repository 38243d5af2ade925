//! `fourier-ao bench`: reconstructor timings (`tables/bench.csv`) and the end-to-end closed-loop
//! frame rate with its split (`tables/bench_e2e.csv`), single thread.

use super::input_error;
use clap::Args;
use fourier_ao::bench::{
    BENCH_PASSES, OpsSpec, bench_all, bench_e2e, bench_e2e_estimating, control_timers,
    pyramid_timers, run_timers,
};
use fourier_ao::experiment::Point;
use fourier_ao::experiment::spec::SensorKind;
use fourier_ao::figures::find;
use fourier_ao::pipeline::figure_plan;
use fourier_ao::tables::{frame_of, write_frame};
use fourier_ao::wfs::PyramidPrecision;
use std::path::Path;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// only the end-to-end closed loop (skip the reconstructor table)
    #[arg(long)]
    pub e2e_only: bool,
    /// only the pyramid sensor's frames, printed (the tables are left as they are)
    #[arg(long)]
    pub pyramid_only: bool,
    /// only the Fourier controllers' frames and estimates, printed (the tables are left as they are)
    #[arg(long)]
    pub control_only: bool,
    /// only the DM projections onto lattice mirrors against the dense MVM, printed and written to
    /// tables/bench_dm.csv
    #[arg(long)]
    pub dm_only: bool,
    /// end-to-end loop without photon and read noise (to isolate the WFS noise cost)
    #[arg(long)]
    pub no_noise: bool,
    /// end-to-end loops whose label contains this text only (e.g. `sphere`, `ELT`, `pyramid`);
    /// the table is printed, not written
    #[arg(long, value_name = "TEXT")]
    pub e2e_loop: Option<String>,
}

pub fn run(a: &BenchArgs, out: &Path, quick: bool) -> anyhow::Result<()> {
    let ops = find("fig-ops").expect("registered");
    let spec =
        OpsSpec::from_toml(ops.text, ops.file, quick).map_err(|e| input_error(e.to_string()))?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    if a.pyramid_only {
        for r in pool
            .install(|| -> anyhow::Result<_> { Ok(run_timers(pyramid_timers()?, BENCH_PASSES)) })?
        {
            println!(
                "{:>3}×{:<3} {:<16} {:>3} points {:>5} {:>10.0} µs/frame",
                r.n_lenslets,
                r.n_lenslets,
                r.reconstructor,
                r.iterations,
                r.precision,
                r.us_per_frame
            );
        }
        return Ok(());
    }
    if a.dm_only {
        let frames = if quick { 20 } else { 200 };
        let rows = pool.install(|| fourier_ao::bench::dm_rows(frames))?;
        write_frame(&mut frame_of(&rows)?, &out.join("tables").join("bench_dm"))?;
        println!(
            "{:>3}  {:<24} {:<34} {:>10} {:>10} {:>10} {:>10} {:>9}",
            "nL",
            "mirror (commands)",
            "projection",
            "FTR µs",
            "proj. µs",
            "surface µs",
            "MVM µs",
            "MVM/FTR+p"
        );
        for r in rows {
            println!(
                "{:>3}  {:<24} {:<34} {:>10.0} {:>10.0} {:>10.0} {:>10.0} {:>9.1}",
                r.n_lenslets,
                r.mirror,
                r.projection,
                r.ftr_us,
                r.projection_us,
                r.surface_us,
                r.mvm_us,
                r.mvm_us / (r.ftr_us + r.projection_us)
            );
        }
        return Ok(());
    }
    // A figure's point, its sensor and noise switched as asked, ready to time.
    let bench_point = |id: &str,
                       pick: &dyn Fn(&Point) -> bool,
                       kind: Option<SensorKind>|
     -> anyhow::Result<Point> {
        let plan = figure_plan(find(id).expect("registered"), false)?;
        let base = plan.points.iter().find(|p| pick(p)).expect("case");
        let mut config = base.config.clone();
        config.outputs.psf = false;
        if let Some(kind) = kind {
            config.wfs.kind = kind;
        }
        if a.no_noise {
            config.wfs.noise = false;
        }
        base.reconfigured(config)
            .map_err(|e| input_error(format!("{}: {}", e.field, e.message)))
    };
    if a.control_only {
        let rows = pool.install(|| -> anyhow::Result<_> {
            let (timers, estimates) = control_timers(spec.frames)?;
            Ok(run_timers(timers, BENCH_PASSES)
                .into_iter()
                .chain(estimates)
                .collect::<Vec<_>>())
        })?;
        for r in rows {
            println!(
                "{:>3}×{:<3} {:<22} {} layer(s) {:>6} modes {:>10.2} µs/frame",
                r.n_lenslets,
                r.n_lenslets,
                r.reconstructor,
                r.iterations,
                r.n_modes,
                r.us_per_frame
            );
        }
        return pool.install(|| control_loops(&bench_point, quick));
    }
    let rows = if a.e2e_only || a.e2e_loop.is_some() {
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
    let point = bench_point("fig-cl-psf", &|p| p.case.starts_with("gerchberg"), None)?;
    let frames = if quick { 100 } else { 500 };
    let label = "sphere-like closed loop gerchberg 2 (diffractive SH; 3 layers)";
    // Times one loop unless `--e2e-loop` leaves it out.
    let wanted = |label: &str| {
        a.e2e_loop
            .as_ref()
            .is_none_or(|f| label.contains(f.as_str()))
    };
    let mut rows = Vec::new();
    if wanted(label) {
        rows.push(pool.install(|| bench_e2e(&point, label, frames))?);
    }
    // The paper's closed loop with the 40×40 pyramid of ext-pyramid-cl (R 3, Gerchberg 2), its
    // focal path in f32 (the study's) and f64.
    let frames = if quick { 20 } else { 100 };
    let pyramid = bench_point(
        "ext-pyramid-cl",
        &|p| p.case == "pyramid r3" && p.config.reconstructor.extension.iterations() == 2,
        None,
    )?;
    for precision in [PyramidPrecision::F32, PyramidPrecision::F64] {
        let mut config = pyramid.config.clone();
        config.wfs.pyramid.precision = precision;
        let point = pyramid
            .reconfigured(config)
            .map_err(|e| input_error(format!("{}: {}", e.field, e.message)))?;
        let label = format!(
            "paper closed loop 40x40 pyramid R 3 ({}) gerchberg 2",
            if precision == PyramidPrecision::F32 {
                "f32"
            } else {
                "f64"
            }
        );
        if wanted(&label) {
            rows.push(pool.install(|| bench_e2e(&point, &label, frames))?);
        }
    }
    // The true-scale ELT of ext-elt (80×80 lenslets of 0.5 m, λ/d SH pixels, 480-px pupil,
    // 0.4 m spiders), with the diffractive SH and with the geometric SH (the loop without the
    // spots).
    let elt = |p: &Point| {
        p.case == "elt 0.4 | closed | gerchberg"
            && p.config.reconstructor.extension.iterations() == 2
    };
    let frames = if quick { 20 } else { 100 };
    for (kind, sensor) in [
        (SensorKind::Diffractive, "diffractive SH"),
        (SensorKind::Geometric, "geometric SH"),
    ] {
        let point = bench_point("ext-elt", &elt, Some(kind))?;
        let label = format!("ELT 39 m 80x80 closed loop gerchberg 2 ({sensor}; spiders 0.4 m)");
        if wanted(&label) {
            rows.push(pool.install(|| bench_e2e(&point, &label, frames))?);
        }
    }
    // The OOPAO SPHERE-like loop of ext-dm-peer on its DM: the calibrated MVM (its interaction
    // matrix and SVD timed when first built, on this thread) and the Fourier path.
    let frames = if quick { 100 } else { 500 };
    for case in ["calibrated MVM", "fourier gerchberg 2"] {
        let point = bench_point("ext-dm-peer", &|p| p.case == case, None)?;
        let label = format!("oopao sphere-like closed loop, DM c 0.35, {case}");
        if !wanted(&label) {
            continue;
        }
        let mut row = pool.install(|| bench_e2e(&point, &label, frames))?;
        if case == "calibrated MVM"
            && let Some(t) = fourier_ao::experiment::calibrate::last_times()
        {
            row.interaction_matrix_s = Some(t.interaction_s);
            row.svd_s = Some(t.svd_s);
            println!(
                "calibrated MVM: the SVD kept {} of {} modes",
                t.kept, t.modes
            );
        }
        rows.push(row);
    }
    if a.e2e_loop.is_none() {
        write_frame(&mut frame_of(&rows)?, &out.join("tables").join("bench_e2e"))?;
    }
    for e in &rows {
        println!(
            "\nend-to-end {}: {:.0} frames/s (atmosphere {:.2} ms, WFS {:.2} ms, reconstruction {:.2} ms, science {:.2} ms per frame)",
            e.config, e.frames_per_s, e.atmosphere_ms, e.wfs_ms, e.reconstruction_ms, e.science_ms
        );
        if let (Some(r), Some(pp)) = (e.reconstructor_ms, e.pupil_phase_ms) {
            println!(
                "  alone: the reconstructor {r:.3} ms, its phase on the pupil grid {pp:.3} ms (stage ÷ reconstructor {:.1})",
                e.reconstruction_ms / r
            );
        }
        if let (Some(im), Some(svd)) = (e.interaction_matrix_s, e.svd_s) {
            println!("  calibration: interaction matrix {im:.1} s, SVD {svd:.1} s (one core)");
        }
    }
    Ok(())
}

/// A figure's point picked by a predicate, its sensor switched when asked, ready to time.
type BenchPoint<'a> =
    dyn Fn(&str, &dyn Fn(&Point) -> bool, Option<SensorKind>) -> anyhow::Result<Point> + 'a;

/// What each controller adds to the loop's frame: `ext-control-magnitude`'s loop at magnitude 8
/// (40×40, three layers, two frames of delay) with the integrator (the scan's gain 0.35), OFC
/// and PFC (its telemetry in slope space, and on the spectrum), their telemetry shortened to 512
/// frames (estimates every 256, from frame 512 on) so that the timed frames run the estimated
/// laws. The reconstruction stage holds the law, the pseudo-open-loop path and the estimates;
/// the estimates' share is printed apart, and the loop's reconstructor timed alone beside it.
fn control_loops(bench_point: &BenchPoint<'_>, quick: bool) -> anyhow::Result<()> {
    let frames = if quick { 600 } else { 1536 };
    println!(
        "\nthe loop of ext-control-magnitude at magnitude 8, {frames} frames (ms per frame):\n{:<24} {:>14} {:>10} {:>16} {:>14} {:>12}",
        "controller", "reconstruction", "estimate", "stage − estimate", "reconstructor", "frames/s"
    );
    let mut integrator_ms = None;
    for (label, case, gain, spectrum) in [
        ("integrator", "integrator", Some(0.35), false),
        ("ofc", "ofc", None, false),
        ("pfc", "pfc", None, false),
        ("pfc, spectrum telemetry", "pfc", None, true),
    ] {
        let point = bench_point(
            "ext-control-magnitude",
            &|p| {
                p.case == case
                    && p.config.source.magnitude == 8.0
                    && gain.is_none_or(|g| p.config.loop_.gain == g)
            },
            None,
        )?;
        let mut config = point.config.clone();
        config.controller.telemetry_frames = 512;
        config.controller.psd_frames = 256;
        config.controller.update_every_frames = 256;
        config.controller.spectrum_telemetry = spectrum;
        let point = point
            .reconfigured(config)
            .map_err(|e| input_error(format!("{}: {}", e.field, e.message)))?;
        let (row, estimate_ms) = bench_e2e_estimating(&point, label, frames)?;
        let stage = row.reconstruction_ms - estimate_ms;
        let added = integrator_ms.map_or(String::new(), |i: f64| {
            format!(
                "  ({:+.0} % against the integrator's stage)",
                100.0 * (stage / i - 1.0)
            )
        });
        integrator_ms.get_or_insert(stage);
        // the loop's reconstructor alone on one frame's slopes (the kernel the law sits beside)
        println!(
            "{label:<24} {:>14.3} {estimate_ms:>10.3} {stage:>16.3} {:>14.3} {:>12.0}{added}",
            row.reconstruction_ms,
            row.reconstructor_ms.unwrap_or(f64::NAN),
            row.frames_per_s
        );
    }
    Ok(())
}
