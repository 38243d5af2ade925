//! `paper_numbers.csv` and `paper_figures/README.md`: the paper's numbers and claims beside ours,
//! each with a verdict computed from the fresh results, for every figure of the registry. Every
//! number about our results comes from the outcomes of this run; the paper's numbers come from
//! the figures' data.

use crate::figures::{Figure, Judge, Outcome, PaperNumber, numbers_of, pct};
use crate::io::write_atomic;
use crate::results::Stat;
use crate::tables::string_frame;
use std::fmt::Write as _;
use std::path::Path;

/// The figures run now and their outcomes, in registry order.
pub type Outcomes<'a> = [(&'a Figure, &'a Outcome)];

/// Why a quoted number differs, where we know (no numbers of ours in these texts: those come
/// from the run).
fn known_difference(quantity: &str) -> &'static str {
    match quantity {
        "ol_none_periodic" => {
            "with the periodic condition (OOMAO's default `periodicCond = 1`) the unextended open loop is far better than the paper's number, so the paper's open-loop \"no extension\" run cannot have kept it"
        }
        "cl_none" => {
            "without the periodic condition the unextended closed loop slowly diverges in several seeds; with it the paper's number is reproduced, so the paper's closed-loop \"no extension\" run kept OOMAO's default — the paper's two \"no extension\" numbers are consistent only with different settings"
        }
        "cl_hudgin" | "cl_gerchberg" | "cl_zeropad_large" => {
            "our closed loop sits below the paper, and below the analytic budget of our own system (the note under Fig. 7); the measured budget (`ext-budget`) puts most of the difference from that analytic budget in aliasing and in the diffractive SH's non-linearity, which the theory leaves out, with noise and delay terms above their analytic values; the aliasing line `0.073 (d/r0)^{5/3}` is that of a full-lenslet average gradient, while the least-squares aliasing of this sensor's `d − d/P` slope model (the one OOMAO's geometric SH and the Rigaut filter use) is about twice it, and the closed loop measures more again (the numbers are under `ext-budget`); none of the conventions the paper leaves open, tried one at a time in `ext-conventions` (Strehl estimator, PSF sampling, warm-up, exposure, delay, gain, wind, SH field of view, threshold), reproduces the paper's three numbers, so no `conventions` preset is offered; the ordering of the methods holds"
        }
        _ => "not investigated",
    }
}

/// `results/tables/paper_numbers.csv` (+ parquet); rows of figures not run now are kept from the
/// old file.
pub fn paper_numbers(outcomes: &Outcomes, judge: &Judge, out: &Path) -> anyhow::Result<()> {
    let fresh: Vec<(&str, PaperNumber, Stat)> = outcomes
        .iter()
        .flat_map(|(f, o)| numbers_of(f, o).into_iter().map(|(n, s)| (f.id, n, s)))
        .collect();
    if fresh.is_empty() {
        return Ok(());
    }
    let path = out.join("tables").join("paper_numbers.csv");
    let mut rows: Vec<Vec<String>> = Vec::new();
    if let Ok(old) = std::fs::read_to_string(&path) {
        for line in old.lines().skip(1) {
            let cells: Vec<String> = line.split(',').map(str::to_string).collect();
            if cells.len() == 7 && !outcomes.iter().any(|(f, _)| f.id == cells[0]) {
                rows.push(cells);
            }
        }
    }
    for (fig, n, s) in fresh {
        rows.push(vec![
            fig.into(),
            n.quantity.into(),
            format!("{}", n.paper),
            format!("{:.4}", s.mean),
            format!("{:.4}", s.lo()),
            format!("{:.4}", s.hi()),
            judge.number(&n, &s).replace(',', ";"),
        ]);
    }
    rows.sort_by(|a, b| (a[0].as_str(), a[1].as_str()).cmp(&(b[0].as_str(), b[1].as_str())));
    let headers = [
        "figure", "quantity", "paper", "ours", "ci_low", "ci_high", "verdict",
    ];
    let mut df = string_frame(&headers, &rows)?;
    // Plain CSV (no quoting) so the file reads as the issue specifies; parquet beside it.
    let mut csv = headers.join(",") + "\n";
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

/// `README.md` of the figures folder: each figure, the paper's claims, ours, verdicts, notes, the
/// modelling choices and where we differ.
pub fn readme(
    outcomes: &Outcomes,
    judge: &Judge,
    out: &Path,
    figs: &Path,
    wall_s: f64,
) -> anyhow::Result<()> {
    let mut md = String::new();
    let cpu_s: f64 = outcomes
        .iter()
        .filter_map(|(_, o)| o.experiment())
        .flat_map(|r| r.records.iter())
        .map(|r| r.wall_s)
        .sum();
    let _ = writeln!(
        md,
        "# Reproduction of Bond et al. 2017 — figures, numbers and verdicts\n"
    );
    let _ = writeln!(
        md,
        "Generated by `cargo run --release -- reproduce all{}` (this invocation: {wall_s:.0} s; jobs already in the run cache are loaded, not recomputed — their recorded compute time is {cpu_s:.0} CPU-s). Every curve is the mean over the seeds of its experiment with a 95 % confidence band (Student t); the paper shows single runs. Tables: `{tables}/`; recordings: `{recordings}/` (open with the Rerun viewer 0.36).\n",
        if judge.quick { " --quick" } else { "" },
        tables = out.join("tables").display(),
        recordings = out.join("recordings").display(),
    );
    if judge.quick {
        let _ = writeln!(
            md,
            "> **Quick run**: few seeds and frames; the numbers below are indicative only, and no verdict is given. The full-scale results are in `paper_figures/README.md`.\n"
        );
    }
    let _ = writeln!(
        md,
        "## The paper's numbers\n\n| figure | quantity | paper | ours (mean [95 % CI]) | verdict |\n|---|---|---|---|---|"
    );
    let mut differing = Vec::new();
    for (f, o) in outcomes {
        for (n, s) in numbers_of(f, o) {
            let v = judge.number(&n, &s);
            let _ = writeln!(
                md,
                "| {} | `{}` | {:.1} % | {} | {v} |",
                f.id,
                n.quantity,
                n.paper * 100.0,
                pct(&s)
            );
            if v.starts_with("differs") {
                differing.push((n, s));
            }
        }
    }
    let mut beyond = false;
    for (f, o) in outcomes {
        let ext = f.id.starts_with("ext-");
        if ext && !beyond {
            beyond = true;
            md.push_str(include_str!("figures/choices.md"));
            let _ = writeln!(
                md,
                "\n# Beyond the paper\n\nStudies the paper does not make, on the same simulation (ids `ext-*`); their claims are ours, checked against theory.\n"
            );
        }
        let _ = writeln!(md, "\n## {} (`reproduce {}`)\n", f.title, f.id);
        for img in f.images {
            if img.ends_with(".png") {
                let _ = writeln!(md, "![{}]({img})\n", img.trim_end_matches(".png"));
            } else {
                let _ = writeln!(md, "See [{img}]({img}).\n");
            }
        }
        let claims = (f.claims)(o, judge);
        if !claims.is_empty() {
            let head = if ext { "claim" } else { "paper's claim" };
            let _ = writeln!(md, "| {head} | ours | verdict |\n|---|---|---|");
            for (c, ours, v) in claims {
                let _ = writeln!(md, "| {c} | {ours} | {v} |");
            }
        }
        md.push_str(&(f.notes)(o));
    }
    if !beyond {
        md.push_str(include_str!("figures/choices.md"));
    }
    if !differing.is_empty() {
        md.push_str("\n## Where we differ from the paper, and why as far as we know\n\n");
        for (n, s) in differing {
            let _ = writeln!(
                md,
                "- **`{}`**: paper {:.1} %, ours {} — {}.",
                n.quantity,
                100.0 * n.paper,
                pct(&s),
                known_difference(n.quantity)
            );
        }
    }
    write_atomic(&figs.join("README.md"), md.as_bytes())?;
    Ok(())
}
