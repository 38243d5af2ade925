//! Table 1, `paper_numbers.csv` and `paper_figures/README.md`: the paper's numbers and claims
//! beside ours, each with a verdict computed from the fresh results.

use fourier_ao::bench::BenchRow;
use fourier_ao::experiment::build::{photons_per_lenslet, pitch_m, wfs_wavelength_m};
use fourier_ao::figures::{ExperimentResult, contrast_profile, mean_psf};
use fourier_ao::io::write_atomic;
use fourier_ao::optics::photometry::band_by_name;
use fourier_ao::tables::{PointSummary, Stat, string_frame, write_frame};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub fn table1(plan: &fourier_ao::experiment::Plan, figs: &Path, out: &Path) -> anyhow::Result<()> {
    let c = &plan.points[0].config;
    let system = fourier_ao::experiment::build::build_system(c);
    let noise_var = fourier_ao::experiment::build::slope_noise_var(c, &system);
    let s = &c.system;
    let a = &c.atmosphere;
    let layers = a
        .layers
        .iter()
        .map(|l| {
            format!(
                "{:.2} @ {:.0} m, {:.0} m/s, {:.0}°",
                l.fraction, l.altitude_m, l.wind_speed_m_per_s, l.wind_direction_deg
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let wfs = band_by_name(&s.wfs_band).expect("validated");
    let sci = band_by_name(&s.science_band).expect("validated");
    let rows: Vec<(&str, String, &str)> = vec![
        (
            "r0",
            format!("{:.3} m at {:.0} nm", a.r0_m, a.r0_wavelength_m * 1e9),
            "15 cm",
        ),
        ("L0", format!("{} m", a.outer_scale_m), "30 m"),
        (
            "No. atmosphere layers",
            format!("{} ({layers})", a.layers.len()),
            "3",
        ),
        (
            "Telescope diameter",
            format!("{} m (obstruction {})", s.diameter_m, s.obstruction),
            "8 m",
        ),
        (
            "No. lenslets",
            format!(
                "{} × {} (pitch {:.3} m, {} valid)",
                s.n_lenslets,
                s.n_lenslets,
                pitch_m(c),
                count_valid(c)
            ),
            "40",
        ),
        (
            "No. pixels per lenslet",
            format!(
                "{} (pupil sampling) / {} detector pixels of λ/2d",
                s.pixels_per_lenslet, s.detector_pixels
            ),
            "6",
        ),
        (
            "λ_WFS",
            format!("{} band, {:.3} µm", s.wfs_band, wfs.wavelength_m * 1e6),
            "V band",
        ),
        (
            "λ_sci",
            format!("{} band, {:.3} µm", s.science_band, sci.wavelength_m * 1e6),
            "K band",
        ),
        ("Read-out noise", format!("{} e⁻", s.read_noise_e), "2 e⁻"),
        (
            "Guide star magnitude",
            format!(
                "{} ({:.1} photons per lenslet per frame)",
                s.magnitude,
                photons_per_lenslet(c)
            ),
            "8",
        ),
        (
            "Median wind speed",
            format!("{:.1} m/s (weighted by fraction)", weighted_median_wind(c)),
            "10 m/s",
        ),
        (
            "Sampling frequency",
            format!("{} Hz", s.frame_rate_hz),
            "1 kHz",
        ),
        (
            "Loop (not in Table 1)",
            format!(
                "integrator g = {}, {} frame delay, {} warm-up + {} exposure frames",
                c.loop_.gain, c.loop_.delay_frames, c.loop_.warmup_frames, c.loop_.exposure_frames
            ),
            "200-frame exposure",
        ),
        (
            "Slope noise (derived)",
            format!("{:.3} rad² per slope (analytic CoG, 6×6 pixels)", noise_var),
            "—",
        ),
    ];
    let mut md = String::from(
        "# Table 1 — simulation parameters (resolved from the configuration)\n\n| Parameter | Ours | Paper |\n|---|---|---|\n",
    );
    for (k, v, p) in &rows {
        let _ = writeln!(md, "| {k} | {v} | {p} |");
    }
    write_atomic(&figs.join("table1.md"), md.as_bytes())?;
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|(k, v, p)| vec![k.to_string(), v.clone(), p.to_string()])
        .collect();
    write_frame(
        &mut string_frame(&["parameter", "ours", "paper"], &table)?,
        &out.join("tables").join("table1"),
    )
}

fn count_valid(c: &fourier_ao::experiment::spec::PointConfig) -> usize {
    fourier_ao::experiment::build::pupil_and_valid(c)
        .1
        .iter()
        .filter(|&&v| v)
        .count()
}

fn weighted_median_wind(c: &fourier_ao::experiment::spec::PointConfig) -> f64 {
    let mut l: Vec<(f64, f64)> = c
        .atmosphere
        .layers
        .iter()
        .map(|l| (l.wind_speed_m_per_s, l.fraction))
        .collect();
    l.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = l.iter().map(|x| x.1).sum();
    let mut acc = 0.0;
    for (v, f) in &l {
        acc += f;
        if acc >= total / 2.0 {
            return *v;
        }
    }
    l.last().map_or(0.0, |x| x.0)
}

fn pick<'a>(
    r: &'a ExperimentResult,
    case: &str,
    window: usize,
    periodic: Option<bool>,
    it: Option<usize>,
) -> Option<&'a PointSummary> {
    r.select(case, Some(window), periodic)
        .into_iter()
        .find(|s| it.is_none_or(|i| s.first.config.reconstructor.iterations == i))
}

/// `(figure, quantity, paper, tolerance, our statistic)` for every number the paper quotes.
fn numbers(
    results: &BTreeMap<&str, ExperimentResult>,
) -> Vec<(&'static str, &'static str, f64, f64, Option<Stat>)> {
    let mut v = Vec::new();
    if let Some(r) = results.get("fig-ol-strehl") {
        v.push((
            "fig-ol-strehl",
            "ol_none",
            0.253,
            0.01,
            pick(r, "none", 0, None, None).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-ol-strehl",
            "ol_none_periodic",
            0.253,
            0.01,
            pick(r, "none + periodic", 0, None, None).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-ol-strehl",
            "ol_zeropad_n3",
            0.30,
            0.03,
            pick(r, "gerchberg", 3, Some(false), Some(0)).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-ol-strehl",
            "ol_zeropad_n6",
            0.35,
            0.03,
            pick(r, "gerchberg", 6, Some(false), Some(0)).map(|s| s.long_strehl),
        ));
    }
    if let Some(r) = results.get("fig-cl-strehl") {
        v.push((
            "fig-cl-strehl",
            "cl_none",
            0.816,
            0.01,
            pick(r, "none", 0, None, None).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-cl-strehl",
            "cl_none_periodic",
            0.816,
            0.01,
            pick(r, "none + periodic", 0, None, None).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-cl-strehl",
            "cl_hudgin",
            0.954,
            0.01,
            pick(r, "hudgin", 3, None, None).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-cl-strehl",
            "cl_gerchberg",
            0.969,
            0.01,
            pick(r, "gerchberg", 3, Some(false), Some(2)).map(|s| s.long_strehl),
        ));
        v.push((
            "fig-cl-strehl",
            "cl_zeropad_large",
            0.965,
            0.01,
            pick(r, "zero padding", 16, None, None).map(|s| s.long_strehl),
        ));
    }
    v
}

fn verdict(paper: f64, tol: f64, s: &Stat) -> String {
    if (s.mean - paper).abs() <= tol + s.ci95 {
        format!("reproduced (within {tol} + CI)")
    } else {
        format!("differs ({:+.3})", s.mean - paper)
    }
}

/// `results/tables/paper_numbers.csv`; rows of figures not run now are kept from the old file.
pub fn paper_numbers(results: &BTreeMap<&str, ExperimentResult>, out: &Path) -> anyhow::Result<()> {
    let fresh = numbers(results);
    if fresh.is_empty() {
        return Ok(());
    }
    let path = out.join("tables").join("paper_numbers.csv");
    let mut rows: Vec<Vec<String>> = Vec::new();
    if let Ok(old) = std::fs::read_to_string(&path) {
        for line in old.lines().skip(1) {
            let cells: Vec<String> = line.split(',').map(str::to_string).collect();
            if cells.len() == 7 && !results.contains_key(cells[0].as_str()) {
                rows.push(cells);
            }
        }
    }
    for (fig, q, paper, tol, s) in fresh {
        let Some(s) = s else { continue };
        rows.push(vec![
            fig.into(),
            q.into(),
            format!("{paper}"),
            format!("{:.4}", s.mean),
            format!("{:.4}", s.lo()),
            format!("{:.4}", s.hi()),
            verdict(paper, tol, &s).replace(',', ";"),
        ]);
    }
    rows.sort_by(|a, b| (a[0].as_str(), a[1].as_str()).cmp(&(b[0].as_str(), b[1].as_str())));
    let mut df = string_frame(
        &[
            "figure", "quantity", "paper", "ours", "ci_low", "ci_high", "verdict",
        ],
        &rows,
    )?;
    // Plain CSV (no quoting) so the file reads as the issue specifies; parquet beside it.
    let mut csv = String::from("figure,quantity,paper,ours,ci_low,ci_high,verdict\n");
    for r in &rows {
        csv.push_str(&r.join(","));
        csv.push('\n');
    }
    write_atomic(&path, csv.as_bytes())?;
    let mut pq = Vec::new();
    polars::prelude::ParquetWriter::new(&mut pq).finish(&mut df)?;
    write_atomic(&path.with_extension("parquet"), &pq)?;
    Ok(())
}

fn pct(s: &Stat) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}]",
        100.0 * s.mean,
        100.0 * s.lo(),
        100.0 * s.hi()
    )
}

fn yes(b: bool) -> &'static str {
    if b { "**reproduced**" } else { "**differs**" }
}

/// One claim: text, our numbers, verdict.
type Claim = (String, String, String);

fn claims(res: &BTreeMap<&str, ExperimentResult>) -> Vec<(&'static str, Claim)> {
    let mut out = Vec::new();
    if let Some(r) = res.get("fig-ol-strehl") {
        let none = pick(r, "none", 0, None, None).map(|s| s.long_strehl);
        let z3 = pick(r, "gerchberg", 3, Some(false), Some(0)).map(|s| s.long_strehl);
        let z6 = pick(r, "gerchberg", 6, Some(false), Some(0)).map(|s| s.long_strehl);
        if let (Some(n), Some(a), Some(b)) = (none, z3, z6) {
            let np = pick(r, "none + periodic", 0, None, None).map(|s| s.long_strehl);
            out.push(("fig-ol-strehl", (
                "Open loop without extension is poor: 25.3 %.".into(),
                format!("window 0, no periodic condition: {}; window 0 with the periodic condition: {}", pct(&n), np.map_or("—".into(), |p| pct(&p))),
                format!("{} without, {} with the periodic condition", yes((n.mean - 0.253).abs() <= 0.01 + n.ci95), np.map_or("—", |p| yes((p.mean - 0.253).abs() <= 0.01 + p.ci95))),
            )));
            out.push((
                "fig-ol-strehl",
                (
                    "Zero padding alone helps: ~30 % (n = 3), ~35 % (n = 6).".into(),
                    format!("n = 3: {}; n = 6: {}", pct(&a), pct(&b)),
                    format!(
                        "{} (helps: {})",
                        yes((a.mean - 0.30).abs() <= 0.03 + a.ci95
                            && (b.mean - 0.35).abs() <= 0.03 + b.ci95),
                        a.mean > n.mean && b.mean > n.mean
                    ),
                ),
            ));
        }
        let mut beats = Vec::new();
        let mut fast = Vec::new();
        let mut peaks = Vec::new();
        for w in [3, 6] {
            let Some(h) = pick(r, "hudgin", w, None, None) else {
                continue;
            };
            for per in [true, false] {
                let g = r.select("gerchberg", Some(w), Some(per));
                if let Some(last) = g.last() {
                    beats.push(format!(
                        "n={w} {}: {:.3} vs Hudgin {:.3}",
                        if per { "periodic" } else { "no periodic" },
                        last.long_strehl.mean,
                        h.long_strehl.mean
                    ));
                    fast.push((
                        per,
                        g.iter()
                            .filter(|s| s.first.config.reconstructor.iterations <= 2)
                            .map(|s| s.long_strehl.mean)
                            .fold(0.0, f64::max),
                    ));
                    if per {
                        let best = g
                            .iter()
                            .max_by(|a, b| a.long_strehl.mean.total_cmp(&b.long_strehl.mean))
                            .expect("non-empty");
                        let two = g
                            .iter()
                            .find(|s| s.first.config.reconstructor.iterations == 2);
                        let near = two.is_some_and(|t| t.long_strehl.hi() >= best.long_strehl.lo());
                        peaks.push(format!(
                            "n={w}: peak at {} iterations ({:.4}), 2 iterations {:.4}{}",
                            best.first.config.reconstructor.iterations,
                            best.long_strehl.mean,
                            two.map_or(f64::NAN, |t| t.long_strehl.mean),
                            if near {
                                " (within the CIs)"
                            } else {
                                " (below the peak's CI)"
                            }
                        ));
                    }
                }
            }
        }
        let all_beat = r.select("gerchberg", None, None).is_empty()
            || [3, 6].iter().all(|&w| {
                let h = pick(r, "hudgin", w, None, None).map_or(1.0, |h| h.long_strehl.mean);
                [true, false].iter().all(|&p| {
                    r.select("gerchberg", Some(w), Some(p))
                        .last()
                        .is_some_and(|s| s.long_strehl.mean > h)
                })
            });
        out.push((
            "fig-ol-strehl",
            (
                "With enough iterations every Gerchberg variant beats the Hudgin extension.".into(),
                format!("at the largest iteration count: {}", beats.join("; ")),
                yes(all_beat).into(),
            ),
        ));
        let fp: f64 = fast.iter().filter(|x| x.0).map(|x| x.1).fold(0.0, f64::max);
        let fnp: f64 = fast
            .iter()
            .filter(|x| !x.0)
            .map(|x| x.1)
            .fold(0.0, f64::max);
        out.push(("fig-ol-strehl", (
            "The periodic condition is needed for a good open-loop Strehl within 1–2 iterations, and peaks near 2 iterations.".into(),
            format!("best Strehl within ≤ 2 iterations: periodic {fp:.3}, no periodic {fnp:.3}; {}", peaks.join("; ")),
            format!("{} (needed); peak near 2 iterations: {}", yes(fp > fnp + 0.05), if peaks.iter().all(|p| p.contains("within")) { "**reproduced**" } else { "**differs** (later peak)" }),
        )));
    }
    if let Some(r) = res.get("fig-ol-psd") {
        let band = |case: &str| -> Option<f64> {
            let s = r.summary.iter().find(|s| s.case == case)?;
            let recs = r.records_of(s.point);
            let v: Vec<f64> = recs
                .iter()
                .map(|x| {
                    x.output
                        .psd_residual
                        .iter()
                        .filter(|(f, _)| (2.2..=2.6).contains(f))
                        .map(|(_, w)| w)
                        .sum::<f64>()
                })
                .collect();
            Some(v.iter().sum::<f64>() / v.len() as f64)
        };
        if let (Some(p), Some(np)) = (band("gerchberg 3 + periodic"), band("gerchberg 3")) {
            out.push(("fig-ol-psd", (
                "The periodic condition adds error near the waffle frequency 1/2d = 2.5 m⁻¹.".into(),
                format!("residual PSD summed over 2.2–2.6 m⁻¹: Gerchberg 3 + periodic / Gerchberg 3 = {:.3}", p / np),
                if p > 1.05 * np { yes(true).to_string() } else if p > np { "**marginal** (< 5 % excess)".to_string() } else { yes(false).to_string() },
            )));
        }
    }
    if let Some(r) = res.get("fig-ol-noise") {
        let mut txt = Vec::new();
        let mut ok_less = true;
        let mut ok_rise = true;
        for w in [3, 6] {
            let h = pick(r, "hudgin", w, None, None).and_then(|s| s.eta);
            let g1 = pick(r, "gerchberg", w, Some(true), Some(1)).and_then(|s| s.eta);
            let g1n = pick(r, "gerchberg", w, Some(false), Some(1)).and_then(|s| s.eta);
            let g10 = r
                .select("gerchberg", Some(w), Some(false))
                .last()
                .and_then(|s| s.eta);
            if let (Some(h), Some(g1), Some(g1n), Some(g10)) = (h, g1, g1n, g10) {
                txt.push(format!("n={w}: Hudgin {h:.3}, Gerchberg 1 it {g1n:.3} (periodic {g1:.3}), last {g10:.3}"));
                ok_less &= g1 < h && g1n < h;
                ok_rise &= g10 > g1n && g1 > g1n;
            }
        }
        out.push((
            "fig-ol-noise",
            (
                "Gerchberg propagates less noise than Hudgin.".into(),
                txt.join("; "),
                yes(ok_less).into(),
            ),
        ));
        out.push((
            "fig-ol-noise",
            (
                "Noise propagation rises with iterations and with the periodic condition.".into(),
                "see the values above and the figure".into(),
                yes(ok_rise).into(),
            ),
        ));
    }
    if let Some(r) = res.get("fig-cl-strehl") {
        let none = pick(r, "none", 0, None, None).map(|s| s.long_strehl);
        let h = pick(r, "hudgin", 3, None, None).map(|s| s.long_strehl);
        let g = pick(r, "gerchberg", 3, Some(false), Some(2)).map(|s| s.long_strehl);
        let gp = pick(r, "gerchberg", 3, Some(true), Some(2)).map(|s| s.long_strehl);
        if let (Some(n), Some(h), Some(g), Some(gp)) = (none, h, g, gp) {
            let np = pick(r, "none + periodic", 0, None, None).map(|s| s.long_strehl);
            out.push(("fig-cl-strehl", (
                "Closed loop without extension: 81.6 %.".into(),
                format!("window 0, no periodic condition: {} (the loop slowly diverges in some seeds); window 0 with the periodic condition (OOMAO's default `periodicCond = 1`): {}", pct(&n), np.map_or("—".into(), |p| pct(&p))),
                format!("{} without, {} with the periodic condition", yes((n.mean - 0.816).abs() <= 0.01 + n.ci95), np.map_or("—", |p| yes((p.mean - 0.816).abs() <= 0.01 + p.ci95))),
            )));
            out.push(("fig-cl-strehl", (
                "Closed loop: Hudgin 95.4 %, Gerchberg 96.9 % after 1–2 iterations (n = 3 here).".into(),
                format!("Hudgin {}; Gerchberg 2 it {}", pct(&h), pct(&g)),
                format!("{} (Gerchberg ≥ Hudgin: {})", yes((h.mean - 0.954).abs() <= 0.01 + h.ci95 && (g.mean - 0.969).abs() <= 0.01 + g.ci95), g.mean >= h.mean),
            )));
            out.push((
                "fig-cl-strehl",
                (
                    "In closed loop the periodic condition is not needed and slightly hurts."
                        .into(),
                    format!(
                        "Gerchberg 2 it, n = 3: no periodic {:.4}, periodic {:.4}",
                        g.mean, gp.mean
                    ),
                    yes(g.mean >= gp.mean).into(),
                ),
            ));
        }
        let zs: Vec<String> = r
            .select("zero padding", None, None)
            .iter()
            .map(|s| {
                format!(
                    "n = {}: {}",
                    s.first.config.reconstructor.window,
                    pct(&s.long_strehl)
                )
            })
            .collect();
        if let Some(z) = pick(r, "zero padding", 16, None, None) {
            out.push((
                "fig-cl-strehl",
                (
                    "Larger zero-padding windows tend to ~96.5 %.".into(),
                    zs.join("; "),
                    yes((z.long_strehl.mean - 0.965).abs() <= 0.01 + z.long_strehl.ci95).into(),
                ),
            ));
        }
    }
    if let Some(r) = res.get("fig-cl-stability") {
        let mut txt = Vec::new();
        let mut drift = BTreeMap::new();
        for s in &r.summary {
            let recs = r.records_of(s.point);
            let mean = |a: usize, b: usize| {
                Stat::of(
                    &recs
                        .iter()
                        .map(|x| {
                            x.output.strehl
                                [a.min(x.output.strehl.len())..b.min(x.output.strehl.len())]
                                .iter()
                                .sum::<f64>()
                                / (b - a) as f64
                        })
                        .collect::<Vec<_>>(),
                )
            };
            let n = recs[0].output.strehl.len();
            let early = mean(100, 100 + n / 4);
            let late = mean(n - n / 4, n);
            txt.push(format!("{}: {:.4} → {:.4}", s.case, early.mean, late.mean));
            drift.insert(
                s.case.clone(),
                early.mean - late.mean > early.ci95 + late.ci95,
            );
        }
        let g_stable = drift
            .iter()
            .filter(|(k, _)| k.starts_with("gerchberg"))
            .all(|(_, d)| !d);
        let others_drift = drift
            .iter()
            .filter(|(k, _)| !k.starts_with("gerchberg"))
            .all(|(_, d)| *d);
        out.push(("fig-cl-stability", (
            "Hudgin and edge correction drift towards instability over long runs; Gerchberg stays stable.".into(),
            format!("mean Strehl, first vs last quarter (after 100 steps): {}", txt.join("; ")),
            format!("Gerchberg stable: {}; Hudgin/edge drift: {} → {}", g_stable, others_drift, yes(g_stable && others_drift)),
        )));
    }
    if let Some(r) = res.get("fig-cl-psf") {
        let pad = r.records[0].config.system.psf_pad;
        let band = |case: &str| -> Option<f64> {
            let s = r.summary.iter().find(|s| s.case == case)?;
            let p = contrast_profile(&mean_psf(r, s.point)?, pad, 20.0);
            let v: Vec<f64> = p
                .iter()
                .filter(|(x, _)| (10.0..=20.0).contains(x))
                .map(|x| x.1)
                .collect();
            Some(v.iter().sum::<f64>() / v.len() as f64)
        };
        if let (Some(h), Some(g)) = (band("hudgin"), band("gerchberg 2")) {
            out.push(("fig-cl-psf", (
                "Gerchberg gives better contrast at 10–20 λ/D.".into(),
                format!("mean intensity over 10–20 λ/D (DL peak = 1): Hudgin {h:.2e}, Gerchberg {g:.2e} (ratio {:.2})", g / h),
                yes(g < h).into(),
            )));
        }
    }
    out
}

/// `paper_figures/README.md`: each figure, the paper's claims, ours, verdicts, modelling choices.
pub fn readme(
    res: &BTreeMap<&str, ExperimentResult>,
    bench: &[BenchRow],
    figs: &Path,
    quick: bool,
    wall_s: f64,
) -> anyhow::Result<()> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reproduction of Bond et al. 2017 — figures, numbers and verdicts\n"
    );
    let _ = writeln!(
        md,
        "Generated by `cargo run --release -- reproduce all{}` (this invocation: {:.0} s; jobs already in `results/cache/` are loaded, not recomputed — their recorded compute time is {:.0} CPU-s on this 2-core machine). Every curve is the mean over the seeds of its experiment with a 95 % confidence band (Student t); the paper shows single runs. Tables: `results/tables/`; recordings: `results/recordings/` (open with the Rerun viewer 0.36).\n",
        if quick { " --quick" } else { "" },
        wall_s,
        res.values()
            .flat_map(|r| r.records.iter())
            .map(|r| r.wall_s)
            .sum::<f64>()
    );
    if quick {
        let _ = writeln!(
            md,
            "> **Quick run**: few seeds and frames; the numbers below are indicative only.\n"
        );
    }
    let _ = writeln!(
        md,
        "## The paper's numbers\n\n| figure | quantity | paper | ours (mean [95 % CI]) | verdict |\n|---|---|---|---|---|"
    );
    for (fig, q, paper, tol, s) in numbers(res) {
        if let Some(s) = s {
            let _ = writeln!(
                md,
                "| {fig} | `{q}` | {:.1} % | {} | {} |",
                paper * 100.0,
                pct(&s),
                verdict(paper, tol, &s)
            );
        }
    }
    let cl = claims(res);
    let figures: [(&str, &str, &str); 10] = [
        ("table1", "Table 1", "table1.md"),
        (
            "fig-extended-slopes",
            "Fig. 1 — extended slopes",
            "fig-extended-slopes.png",
        ),
        (
            "fig-ops",
            "Fig. 2 — operations and measured time",
            "fig-ops.png",
        ),
        (
            "fig-ol-strehl",
            "Fig. 4 — open-loop Strehl vs iteration",
            "fig-ol-strehl.png",
        ),
        ("fig-ol-psd", "Fig. 5 — open-loop PSDs", "fig-ol-psd.png"),
        (
            "fig-ol-noise",
            "Fig. 6 — open-loop noise propagation",
            "fig-ol-noise.png",
        ),
        (
            "fig-cl-strehl",
            "Fig. 7 — closed-loop Strehl vs iteration",
            "fig-cl-strehl.png",
        ),
        (
            "fig-cl-noise",
            "Fig. 8 — closed-loop noise propagation",
            "fig-cl-noise.png",
        ),
        (
            "fig-cl-stability",
            "Fig. 9 — closed-loop stability",
            "fig-cl-stability.png",
        ),
        (
            "fig-cl-psf",
            "Fig. 10 — closed-loop PSFs and contrast",
            "fig-cl-psf.png",
        ),
    ];
    for (id, title, file) in figures {
        let _ = writeln!(md, "\n## {title} (`reproduce {id}`)\n");
        if file.ends_with(".png") {
            let _ = writeln!(md, "![{id}]({file})\n");
            if id == "fig-cl-psf" {
                let _ = writeln!(md, "![{id} profile](fig-cl-psf-profile.png)\n");
            }
        } else {
            let _ = writeln!(md, "See [{file}]({file}).\n");
        }
        let mine: Vec<&Claim> = cl
            .iter()
            .filter(|(f, _)| *f == id)
            .map(|(_, c)| c)
            .collect();
        if !mine.is_empty() {
            let _ = writeln!(md, "| paper's claim | ours | verdict |\n|---|---|---|");
            for (c, o, v) in mine {
                let _ = writeln!(md, "| {c} | {o} | {v} |");
            }
        }
        if id == "fig-ops" && !bench.is_empty() {
            md.push_str(&speed_table(bench));
        }
        if let Some(r) = res.get(id)
            && (id == "fig-ol-strehl" || id == "fig-cl-strehl")
        {
            let c = &r.records[0].config;
            let wfs = wfs_wavelength_m(c);
            let sci = band_by_name(&c.system.science_band)
                .expect("validated")
                .wavelength_m;
            let b = fourier_ao::figures::reference_budget(r, 3, id == "fig-cl-strehl");
            let _ = writeln!(
                md,
                "\nAnalytic reference (Maréchal): fitting {:.3}, aliasing {:.3}, servo {:.3}, noise {:.3} rad² at 0.55 µm → K-band Strehl {:.3}.",
                b.fitting,
                b.aliasing,
                b.servo,
                b.noise,
                b.strehl(wfs, sci)
            );
        }
    }
    md.push_str(include_str!("choices.md"));
    write_atomic(&figs.join("README.md"), md.as_bytes())?;
    Ok(())
}

/// The measured speed against the performance issue's targets (one core, medians; `bench.csv`).
fn speed_table(rows: &[BenchRow]) -> String {
    let find = |nl: usize, name: &str, it: usize, iterate: &str, prec: &str| {
        rows.iter()
            .find(|r| {
                r.n_lenslets == nl
                    && r.reconstructor == name
                    && r.iterations == it
                    && r.iterate == iterate
                    && r.precision == prec
            })
            .map(|r| r.us_per_frame)
    };
    let mut md = String::from(
        "Measured on this machine, one core: medians over repeated frames, the fastest of 3 passes \
         over the whole table (`results/tables/bench.csv`; the window of each precision is the \
         fastest FFT size for N = nL + 2n, n ∈ [3, 10]). \
         \"complex\" is the reference Gerchberg iterate (4 FFTs per iteration), \"real\" the packed \
         one of Algorithm 1 (2 FFTs; residual within 0.1 % of the complex one, test).\n\n\
         | quantity | target | measured |\n|---|---|---|\n",
    );
    let fmt = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.1} µs"));
    for (iterate, prec) in [
        ("complex", "f64"),
        ("real", "f64"),
        ("complex", "f32"),
        ("real", "f32"),
    ] {
        let _ = writeln!(
            md,
            "| 40×40 Gerchberg 2 it, {iterate} iterate, {prec} | ≤ 20 µs | {} |",
            fmt(find(40, "fourier-gerchberg", 2, iterate, prec))
        );
    }
    let mut sizes: Vec<usize> = rows.iter().map(|r| r.n_lenslets).collect();
    sizes.dedup();
    for nl in sizes {
        for prec in ["f64", "f32"] {
            let mvm = find(nl, "mvm", 0, "", prec);
            let best = ["complex", "real"]
                .iter()
                .filter_map(|i| find(nl, "fourier-gerchberg", 2, i, prec))
                .fold(f64::INFINITY, f64::min);
            if let Some(m) = mvm
                && best.is_finite()
            {
                let target = match nl {
                    40 => "≥ 50×",
                    n if n >= 80 => "≥ 300×",
                    _ => "–",
                };
                let _ = writeln!(
                    md,
                    "| {nl}×{nl}: MVM ({m:.0} µs) / Gerchberg 2 it (best iterate, {best:.1} µs), {prec} | {target} | {:.0}× |",
                    m / best
                );
            }
        }
    }
    md
}
