//! Paper Fig. 2: operations per frame — the MVM's `N²` against the FFT reconstruction with 0 and
//! 10 Gerchberg iterations (Eq. 8) — beside the measured time per frame on this machine.

use super::plot::{Curve, PALETTE, Panel, line_figure};
use super::{Figure, Outcome, Source, no_claims};
use crate::experiment_file;
use crate::results::BenchRow;
use std::fmt::Write as _;
use std::path::Path;

const FILE: (&str, &str) = experiment_file!("fig-ops");

pub const FIGURE: Figure = Figure {
    id: "fig-ops",
    title: "Fig. 2 — operations and measured time",
    what: "operations vs N (Eq. 8) and measured time per frame",
    file: FILE.0,
    text: FILE.1,
    source: Source::Bench,
    cases: &[],
    images: &["fig-ops.png"],
    numbers: &[],
    draw: |o, dir| {
        let rows = o
            .bench()
            .ok_or_else(|| anyhow::anyhow!("fig-ops needs the benchmark rows"))?;
        draw(rows, dir)
    },
    claims: no_claims,
    notes,
};

/// Eq. 8: operations of the Fourier reconstruction with `n_iter` Gerchberg iterations.
pub fn fourier_ops(n: f64, n_iter: f64) -> f64 {
    n_iter * (2.0 * n * n.log2() + 3.0 * n) + 2.0 * n * n.log2() + n
}

fn draw(rows: &[BenchRow], dir: &Path) -> anyhow::Result<()> {
    let xs: Vec<f64> = (0..=40)
        .map(|k| 10f64.powf(2.0 + 4.0 * k as f64 / 40.0))
        .collect();
    let mut a = Panel {
        title: "Eq. 8 vs MVM".into(),
        x_label: "number of modes N".into(),
        y_label: "operations per frame".into(),
        log_x: true,
        log_y: true,
        ..Panel::default()
    };
    let curve = |label: &str, c, f: &dyn Fn(f64) -> f64| {
        let mut cv = Curve::new(label, c);
        cv.points = xs.iter().map(|&n| (n, f(n))).collect();
        cv.markers = false;
        cv
    };
    a.curves.push(curve("MVM, N²", PALETTE[1], &|n| n * n));
    a.curves.push(curve("FFT, n_iter = 0", PALETTE[0], &|n| {
        fourier_ops(n, 0.0)
    }));
    a.curves.push(curve("FFT, n_iter = 10", PALETTE[2], &|n| {
        fourier_ops(n, 10.0)
    }));
    a.vlines
        .push(("SPHERE-like 40×40 (N = 1600)".into(), 1600.0));
    a.vlines.push(("ELT-like 80×80 (N = 6400)".into(), 6400.0));
    let mut b = Panel {
        title: "measured, one core (median)".into(),
        x_label: "lenslets across the pupil".into(),
        y_label: "time per frame [µs]".into(),
        log_x: true,
        log_y: true,
        legend_upper_left: true,
        ..Panel::default()
    };
    let series = |label: String, name: &str, it: usize, iterate: &str, precision: &str, c| {
        let mut cv = Curve::new(label, c);
        cv.points = rows
            .iter()
            .filter(|r| {
                r.reconstructor == name
                    && r.iterations == it
                    && r.iterate == iterate
                    && r.precision == precision
            })
            .map(|r| (r.n_lenslets as f64, r.us_per_frame))
            .collect();
        cv
    };
    b.curves.push(series(
        "dense MVM (faer), f64".into(),
        "mvm",
        0,
        "",
        "f64",
        PALETTE[1],
    ));
    b.curves.push(series(
        "dense MVM (faer), f32".into(),
        "mvm",
        0,
        "",
        "f32",
        PALETTE[5],
    ));
    b.curves.push(series(
        "Hudgin, f64".into(),
        "fourier-hudgin",
        0,
        "",
        "f64",
        PALETTE[3],
    ));
    for (k, it) in [0usize, 2, 10].iter().enumerate() {
        let iterate = if *it > 1 { "complex" } else { "" };
        b.curves.push(series(
            format!("Gerchberg {it} it, f64"),
            "fourier-gerchberg",
            *it,
            iterate,
            "f64",
            PALETTE[[0, 4, 2][k]],
        ));
    }
    b.curves.push(series(
        "Gerchberg 2 it, real iterate, f32".into(),
        "fourier-gerchberg",
        2,
        "real",
        "f32",
        PALETTE[6],
    ));
    b.vlines.push(("40×40".into(), 40.0));
    b.vlines.push(("80×80".into(), 80.0));
    line_figure(
        &dir.join("fig-ops"),
        "Operations and time per frame: Fourier reconstruction vs MVM",
        &[a, b],
        (760, 560),
    )
}

/// The measured speed against the performance targets (one core, medians; `bench.csv`).
fn notes(o: &Outcome) -> String {
    let Some(rows) = o.bench() else {
        return String::new();
    };
    if rows.is_empty() {
        return String::new();
    }
    let row = |nl: usize, name: &str, it: usize, iterate: &str, prec: &str| {
        rows.iter().find(|r| {
            r.n_lenslets == nl
                && r.reconstructor == name
                && r.iterations == it
                && r.iterate == iterate
                && r.precision == prec
        })
    };
    let find = |nl: usize, name: &str, it: usize, iterate: &str, prec: &str| {
        row(nl, name, it, iterate, prec).map(|r| r.us_per_frame)
    };
    let mut md = format!(
        "Measured on this machine, one core: medians over repeated frames, the fastest of {} passes \
         over the whole table (`results/tables/bench.csv`; the window of each precision is the \
         fastest FFT size for N = nL + 2n, n ∈ [3, 10]). \
         \"complex\" is the reference Gerchberg iterate (4 FFTs per iteration), \"real\" the packed \
         one of Algorithm 1 (2 FFTs). A Fourier frame is slopes in, phase at the valid corners out \
         (`reconstruct_valid_points`); \"outside the transforms\" is the frame minus its row FFTs \
         and transposes timed alone (`transform_us`). libFTR timed beside fourier-ao on the same \
         machine: README, Speed (`tools/versus-libftr`).\n\n\
         | quantity | target | measured |\n|---|---|---|\n",
        crate::bench::BENCH_PASSES
    );
    let fmt = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.1} µs"));
    use crate::bench::{ANCHOR, ANCHOR_N};
    let anchor = |prec: &str| {
        rows.iter()
            .find(|r| r.reconstructor == ANCHOR && r.precision == prec)
            .map(|r| r.us_per_frame)
    };
    if let (Some(a64), Some(a32)) = (anchor("f64"), anchor("f32")) {
        let _ = writeln!(
            md,
            "| machine speed during the run: six {ANCHOR_N}² complex 2-D transforms (`{ANCHOR}`), f64 / f32 | – | {a64:.1} / {a32:.1} µs |"
        );
    }
    // Issue 15's targets: libFTR's edge-corrected frame (C, FFTW) measured on the reference machine
    // at 23.9 µs (40×40) and 92.5 µs (80×80), f64; the target is 0.8× of it.
    for (nl, target) in [
        (40, "≤ 19 µs (0.8× libFTR's 23.9)"),
        (80, "≤ 74 µs (0.8× libFTR's 92.5)"),
    ] {
        if let Some(r) = row(nl, "fourier-edge", 0, "", "f64") {
            let _ = writeln!(
                md,
                "| {nl}×{nl} edge-corrected frame, f64 | {target} | {:.1} µs ({:.0} % outside the transforms) |",
                r.us_per_frame,
                100.0 * r.outside_transforms().unwrap_or(f64::NAN)
            );
        }
    }
    if let Some(r) = row(40, "fourier-gerchberg", 2, "real", "f32") {
        let _ = writeln!(
            md,
            "| 40×40 Gerchberg 2 it, real iterate, f32: share outside the transforms | ≤ 25 % | {:.0} % (transforms {:.1} of {:.1} µs) |",
            100.0 * r.outside_transforms().unwrap_or(f64::NAN),
            r.transform_us,
            r.us_per_frame
        );
    }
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
    sizes.sort_unstable();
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
