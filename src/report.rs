//! `paper_numbers.csv` and `paper_figures/README.md`: the paper's numbers and claims beside ours,
//! each with a verdict computed from the fresh results, for every figure of the registry. Every
//! number about our results comes from the outcomes of this run; the paper's numbers come from
//! the figures' data.

use crate::figures::common::unconverged_note;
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
            "without the periodic condition the health check finds the unextended closed loop converged in every seed, but to a large residual in most of them; with it the paper's number is reproduced in the mean, so the paper's closed-loop \"no extension\" run kept OOMAO's default — the paper's two \"no extension\" numbers are consistent only with different settings; with it, too, several runs do not converge: their residual grows to hundreds of nm or micrometres rms while their K Strehl stays high, so what grows is confined to a small part of the pupil (the claim under Fig. 7 gives the runs' ranges)"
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
pub fn readme(outcomes: &Outcomes, judge: &Judge, out: &Path, figs: &Path) -> anyhow::Result<()> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reproduction of Bond et al. 2017 — figures, numbers and verdicts\n"
    );
    let _ = writeln!(
        md,
        "Generated by `cargo run --release -- reproduce all{}` (jobs already in the run cache are loaded, not recomputed; the command prints its times, which this page leaves out so that a regenerated page equals its committed copy). Every curve is the mean over the seeds of its experiment with a 95 % confidence band (Student t); the paper shows single runs. Tables: `{tables}/`; recordings: `{recordings}/` (open with the Rerun viewer 0.36).\n",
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
            let (row, v) = number_row(f, o, &n, &s, judge);
            let _ = writeln!(md, "{row}");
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
        md.push_str(&section(f, o, judge));
    }
    if !beyond {
        md.push_str(include_str!("figures/choices.md"));
    }
    if !differing.is_empty() {
        md.push_str("\n## Where we differ from the paper, and why as far as we know\n\n");
        for (n, s) in differing {
            let _ = writeln!(md, "{}", differ_bullet(&n, &s));
        }
    }
    write_atomic(&figs.join("README.md"), md.as_bytes())?;
    Ok(())
}

/// A figure's row of the paper's numbers and its verdict; a mean over runs that did not all
/// converge says how many did not.
fn number_row(
    f: &Figure,
    o: &Outcome,
    n: &PaperNumber,
    s: &Stat,
    judge: &Judge,
) -> (String, String) {
    let v = judge.number(n, s);
    let health = o
        .experiment()
        .and_then(|r| n.point(r))
        .and_then(unconverged_note)
        .map_or(String::new(), |n| format!(" — {n}"));
    let row = format!(
        "| {} | `{}` | {:.1} % | {}{health} | {v} |",
        f.id,
        n.quantity,
        n.paper * 100.0,
        pct(s)
    );
    (row, v)
}

/// The points of a figure's experiment whose closed loops did not all converge
/// ([`crate::health::health`]), one line; empty when every run converged.
pub fn unconverged_line(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let points: Vec<String> = r
        .summary
        .iter()
        .filter(|p| p.unconverged > 0)
        .map(|p| format!("`{}` {} of {}", p.label, p.unconverged, p.long_strehl.n))
        .collect();
    if points.is_empty() {
        return String::new();
    }
    format!(
        "\nRuns that did not converge (the `health` column of `{}.csv`: diverged, or still diverging at the end of the exposure), whose means above include them: {}.\n",
        r.plan.name,
        points.join(", ")
    )
}

/// A bullet of "where we differ".
fn differ_bullet(n: &PaperNumber, s: &Stat) -> String {
    format!(
        "- **`{}`**: paper {:.1} %, ours {} — {}.",
        n.quantity,
        100.0 * n.paper,
        pct(s),
        known_difference(n.quantity)
    )
}

/// A figure's section: its heading, images, claims with verdicts and notes.
fn section(f: &Figure, o: &Outcome, judge: &Judge) -> String {
    let mut md = String::new();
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
        let head = if f.id.starts_with("ext-") {
            "claim"
        } else {
            "paper's claim"
        };
        let _ = writeln!(md, "| {head} | ours | verdict |\n|---|---|---|");
        // A `|` inside a cell (|ν|, |TF|) would end it.
        let cell = |t: &str| t.replace('|', "\\|");
        for (c, ours, v) in claims {
            let _ = writeln!(md, "| {} | {} | {} |", cell(&c), cell(&ours), cell(&v));
        }
    }
    md.push_str(&(f.notes)(o));
    md.push_str(&unconverged_line(o));
    md
}

/// After `reproduce <id>`: the figures' sections of an existing `README.md` and their rows of
/// the paper's numbers rewritten in place, as `reproduce all` writes them; every other part kept.
/// Returns the figures whose verdicts on the paper's numbers entered or left "differs" (their
/// bullets under "where we differ" are `reproduce all`'s to rewrite).
pub fn refresh_readme(
    outcomes: &Outcomes,
    judge: &Judge,
    figs: &Path,
) -> anyhow::Result<Vec<&'static str>> {
    let path = figs.join("README.md");
    let Ok(mut md) = std::fs::read_to_string(&path) else {
        return Ok(Vec::new());
    };
    let mut stale = Vec::new();
    for (f, o) in outcomes {
        let head = format!("\n## {} (`reproduce {}`)\n", f.title, f.id);
        splice_section(&mut md, &head, &section(f, o, judge));
        for (n, s) in numbers_of(f, o) {
            let (row, v) = number_row(f, o, &n, &s, judge);
            let lead = format!("| {} | `{}` |", f.id, n.quantity);
            replace_line(&mut md, &lead, &row);
            let bullet = format!("- **`{}`**:", n.quantity);
            let listed = md.lines().any(|l| l.starts_with(&bullet));
            if listed != v.starts_with("differs") {
                stale.push(f.id);
            } else if listed {
                replace_line(&mut md, &bullet, &differ_bullet(&n, &s));
            }
        }
    }
    write_atomic(&path, md.as_bytes())?;
    stale.dedup();
    Ok(stale)
}

/// The text from `head` to the next heading (a line starting with `#`) or the end, replaced by
/// `text`; false where `md` has no `head`.
fn splice_section(md: &mut String, head: &str, text: &str) -> bool {
    let Some(start) = md.find(head) else {
        return false;
    };
    let end = md[start + 1..]
        .find("\n#")
        .map_or(md.len(), |k| start + 1 + k);
    md.replace_range(start..end, text);
    true
}

/// The first line of `md` starting with `lead`, replaced by `line`.
fn replace_line(md: &mut String, lead: &str, line: &str) {
    let at = if md.starts_with(lead) {
        Some(0)
    } else {
        md.find(&format!("\n{lead}")).map(|k| k + 1)
    };
    if let Some(a) = at {
        let e = md[a..].find('\n').map_or(md.len(), |k| a + k);
        md.replace_range(a..e, line);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_and_a_row_are_replaced_in_place() {
        let mut md = String::from(
            "# T\n\n| a | `q` | 1 |\n| b | `r` | 2 |\n\n## A (`reproduce a`)\n\nold a\n\n## B (`reproduce b`)\n\nold b\n\n# Beyond\n\n## C (`reproduce c`)\n\nold c\n",
        );
        assert!(splice_section(
            &mut md,
            "\n## B (`reproduce b`)\n",
            "\n## B (`reproduce b`)\n\nnew b\n"
        ));
        assert!(splice_section(
            &mut md,
            "\n## C (`reproduce c`)\n",
            "\n## C (`reproduce c`)\n\nnew c\n"
        ));
        assert!(!splice_section(&mut md, "\n## D (`reproduce d`)\n", "x"));
        replace_line(&mut md, "| b | `r` |", "| b | `r` | 3 |");
        assert_eq!(
            md,
            "# T\n\n| a | `q` | 1 |\n| b | `r` | 3 |\n\n## A (`reproduce a`)\n\nold a\n\n## B (`reproduce b`)\n\nnew b\n\n# Beyond\n\n## C (`reproduce c`)\n\nnew c\n"
        );
    }
}
