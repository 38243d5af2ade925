//! `reproduce … --check` and `reference update`: regression of the paper's numbers against the
//! committed references in `results/reference/` (see `fourier_ao::reference`).

use clap::Args;
use fourier_ao::experiment::{Plan, run_plan};
use fourier_ao::figures::{Figure, Outcome, REGISTRY, Source};
use fourier_ao::io::write_atomic;
use fourier_ao::pipeline::{Context, run_figure};
use fourier_ao::reference::{Comparison, RefRow, compare_rows, from_csv, rows_of, to_csv};
use fourier_ao::results::{PointSummary, summarise};
use std::path::{Path, PathBuf};

/// Reference file of a full or quick run.
pub fn reference_path(quick: bool) -> PathBuf {
    PathBuf::from("results/reference").join(if quick {
        "reference-quick.csv"
    } else {
        "reference.csv"
    })
}

/// The fast regression set used by `cargo test --release`.
pub const FAST_TOML: &str = "tests/data/regression/fast.toml";
pub const FAST_REFERENCE: &str = "tests/data/regression/fast_reference.csv";

pub fn print_comparisons(cmp: &[Comparison]) -> bool {
    println!(
        "{:<18} {:<52} {:<9} {:>10} {:>10} {:>9}  result",
        "experiment", "point", "quantity", "reference", "now", "tolerance"
    );
    let mut ok = true;
    for c in cmp {
        let pass = c.pass();
        ok &= pass;
        println!(
            "{:<18} {:<52} {:<9} {:>10.4} {:>10} {:>9.4}  {}",
            c.row.experiment,
            c.row.label,
            c.row.quantity,
            c.row.reference,
            c.now.map_or("missing".to_string(), |v| format!("{v:.4}")),
            c.row.tolerance,
            if pass { "pass" } else { "FAIL" }
        );
    }
    ok
}

pub fn check(outcomes: &[(&Figure, &Outcome)], quick: bool) -> anyhow::Result<bool> {
    let path = reference_path(quick);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        super::input_error(format!(
            "{}: {e} (run `fourier-ao reference update{}`)",
            path.display(),
            if quick { " --quick" } else { "" }
        ))
    })?;
    let refs =
        from_csv(&text).map_err(|e| super::input_error(format!("{}: {e}", path.display())))?;
    let fresh: Vec<PointSummary> = outcomes
        .iter()
        .filter_map(|(_, o)| o.experiment())
        .flat_map(|r| r.summary.iter().cloned())
        .collect();
    let mut now = rows_of(&fresh);
    now.extend(
        outcomes
            .iter()
            .filter_map(|(_, o)| o.probe())
            .flat_map(|r| r.checked.iter().cloned()),
    );
    let cmp = compare_rows(&refs, &now);
    let ok = print_comparisons(&cmp);
    let failed = cmp.iter().filter(|c| !c.pass()).count();
    eprintln!(
        "--check: {} of {} quantities within tolerance{}",
        cmp.len() - failed,
        cmp.len(),
        if ok { "" } else { " — FAILED" }
    );
    Ok(ok && !cmp.is_empty())
}

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// `update`: rewrite the references from a fresh run
    pub action: String,
    /// figure or table ids whose rows and provenance alone are rewritten, in place (every other
    /// row and section kept byte for byte); none: all of them
    pub ids: Vec<String>,
    /// the fast regression set of the tests (tests/data/regression) instead of the paper's experiments
    #[arg(long)]
    pub fast: bool,
}

pub fn reference(a: &ReferenceArgs, ctx: &Context) -> anyhow::Result<()> {
    let (opts, quick) = (&ctx.opts, ctx.quick);
    if a.action != "update" {
        return Err(super::input_error(format!(
            "unknown reference action '{}'; use `reference update`",
            a.action
        )));
    }
    if a.fast {
        let text = std::fs::read_to_string(FAST_TOML)
            .map_err(|e| super::input_error(format!("{FAST_TOML}: {e}")))?;
        let plan = Plan::from_toml(&text, FAST_TOML, false, None)
            .map_err(|e| super::input_error(e.to_string()))?;
        let records = run_plan(&plan, opts)?;
        let rows = rows_of(&summarise(&records));
        write_atomic(Path::new(FAST_REFERENCE), to_csv(&rows).as_bytes())?;
        eprintln!("wrote {FAST_REFERENCE}: {} rows", rows.len());
        return Ok(());
    }
    if !a.ids.is_empty() {
        return update_figures(&a.ids, ctx);
    }
    let mut rows = Vec::new();
    let mut prov = format!(
        "# Provenance of reference{}.csv\ngit_commit = {:?}\nmodel_version = {:?}\n\n",
        if quick { "-quick" } else { "" },
        ctx.provenance.git_commit,
        fourier_ao::experiment::cache::MODEL_VERSION
    );
    // Every figure with simulated points or a probe has references; the others (parameters,
    // timings) none.
    for fig in REGISTRY
        .iter()
        .filter(|f| !matches!(f.source, Source::Bench | Source::Parameters))
    {
        let Some((fresh, section)) = references_of(fig, ctx, None)? else {
            continue;
        };
        rows.extend(fresh);
        prov.push_str(&section);
    }
    write_references(quick, &rows, &prov)
}

/// A figure's fresh reference rows and its provenance section (`commit` written into it when
/// given); `None` for a figure without references.
fn references_of(
    fig: &Figure,
    ctx: &Context,
    commit: Option<&str>,
) -> anyhow::Result<Option<(Vec<RefRow>, String)>> {
    let outcome = run_figure(fig, ctx)?;
    let (rows, seeds) = match &outcome {
        Outcome::Experiment(r) => (rows_of(&r.summary), format!("{:?}", r.plan.seeds)),
        Outcome::Probe(r) => (r.checked.clone(), "\"none (deterministic probe)\"".into()),
        _ => return Ok(None),
    };
    let commit = commit.map_or(String::new(), |c| format!("git_commit = {c:?}\n"));
    let section = format!(
        "[{}]\n{commit}file = {:?}\nseeds = {seeds}\nfile_hash = \"{:016x}\"\n\n",
        fig.id,
        fig.file,
        fourier_ao::random::fnv1a(&[fig.text.as_bytes()])
    );
    Ok(Some((rows, section)))
}

/// `reference update ID …`: these figures' rows replace their experiments' rows where those
/// stood (appended when new), their provenance sections (with the commit they were computed
/// at) replace theirs; the rest of both files is kept as it is.
fn update_figures(ids: &[String], ctx: &Context) -> anyhow::Result<()> {
    let path = reference_path(ctx.quick);
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| {
            super::input_error(format!(
                "{}: {e} (run `reference update` first)",
                p.display()
            ))
        })
    };
    let mut rows = from_csv(&read(&path)?)
        .map_err(|e| super::input_error(format!("{}: {e}", path.display())))?;
    let mut prov = read(&provenance_path(ctx.quick))?;
    for id in ids {
        let fig = REGISTRY
            .iter()
            .find(|f| f.id == id.as_str())
            .ok_or_else(|| {
                super::input_error(format!(
                    "reference update: unknown id '{id}' (see `fourier-ao list`)"
                ))
            })?;
        let Some((fresh, section)) = references_of(fig, ctx, Some(&ctx.provenance.git_commit))?
        else {
            return Err(super::input_error(format!(
                "reference update: '{id}' has no references (a timing or a parameter table)"
            )));
        };
        rows = with_rows(rows, fresh);
        prov = with_section(&prov, id, &section);
    }
    write_references(ctx.quick, &rows, &prov)
}

/// `rows` with those of `fresh`'s experiments replaced by `fresh`, where the first of them stood
/// (appended when there were none).
fn with_rows(rows: Vec<RefRow>, fresh: Vec<RefRow>) -> Vec<RefRow> {
    let names: std::collections::BTreeSet<String> =
        fresh.iter().map(|r| r.experiment.clone()).collect();
    let at = rows
        .iter()
        .position(|r| names.contains(&r.experiment))
        .unwrap_or(rows.len());
    // the rows before `at` are none of these experiments': all kept, in front
    let mut kept: Vec<RefRow> = rows
        .into_iter()
        .filter(|r| !names.contains(&r.experiment))
        .collect();
    let after = kept.split_off(at.min(kept.len()));
    kept.into_iter().chain(fresh).chain(after).collect()
}

/// The provenance file beside a full or quick reference.
fn provenance_path(quick: bool) -> PathBuf {
    reference_path(quick).with_file_name(if quick {
        "provenance-quick.toml"
    } else {
        "provenance.toml"
    })
}

/// `text` with its `[id]` section (up to the next section) replaced by `section`, or appended.
fn with_section(text: &str, id: &str, section: &str) -> String {
    let head = format!("[{id}]\n");
    let Some(from) = text
        .match_indices(&head)
        .map(|(i, _)| i)
        .find(|&i| i == 0 || text[..i].ends_with('\n'))
    else {
        return format!("{text}{section}");
    };
    let to = text[from + head.len()..]
        .find("\n[")
        .map_or(text.len(), |j| from + head.len() + j + 1);
    format!("{}{section}{}", &text[..from], &text[to..])
}

fn write_references(quick: bool, rows: &[RefRow], prov: &str) -> anyhow::Result<()> {
    let path = reference_path(quick);
    write_atomic(&path, to_csv(rows).as_bytes())?;
    write_atomic(&provenance_path(quick), prov.as_bytes())?;
    eprintln!("wrote {}: {} rows", path.display(), rows.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(experiment: &str, label: &str, reference: f64) -> RefRow {
        RefRow {
            experiment: experiment.into(),
            label: label.into(),
            quantity: "strehl_k".into(),
            reference,
            tolerance: 0.01,
            n_seeds: 3,
        }
    }

    #[test]
    fn one_experiments_rows_are_replaced_where_they_stood() {
        let rows = vec![
            row("a", "x", 1.0),
            row("b", "x", 2.0),
            row("b", "y", 3.0),
            row("c", "x", 4.0),
        ];
        let fresh = vec![row("b", "x", 2.5), row("b", "z", 5.0)];
        let got: Vec<(String, String, f64)> = with_rows(rows.clone(), fresh)
            .into_iter()
            .map(|r| (r.experiment, r.label, r.reference))
            .collect();
        let want = [
            ("a", "x", 1.0),
            ("b", "x", 2.5),
            ("b", "z", 5.0),
            ("c", "x", 4.0),
        ];
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.0.as_str(), g.1.as_str(), g.2), w);
        }
        // a new experiment is appended
        assert_eq!(
            with_rows(rows, vec![row("d", "x", 6.0)])
                .last()
                .map(|r| r.experiment.as_str()),
            Some("d")
        );
    }

    #[test]
    fn one_provenance_section_is_replaced_and_the_rest_kept() {
        let text = "# head\n\n[a]\nfile = \"a\"\n\n[ab]\nfile = \"ab\"\n\n[b]\nfile = \"b\"\n\n";
        assert_eq!(
            with_section(text, "ab", "[ab]\nfile = \"new\"\n\n"),
            "# head\n\n[a]\nfile = \"a\"\n\n[ab]\nfile = \"new\"\n\n[b]\nfile = \"b\"\n\n"
        );
        assert_eq!(
            with_section(text, "b", "[b]\nx = 1\n\n"),
            "# head\n\n[a]\nfile = \"a\"\n\n[ab]\nfile = \"ab\"\n\n[b]\nx = 1\n\n"
        );
        assert!(with_section(text, "c", "[c]\n\n").ends_with("[b]\nfile = \"b\"\n\n[c]\n\n"));
    }
}
