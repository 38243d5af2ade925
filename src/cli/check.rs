//! `reproduce … --check` and `reference update`: regression of the paper's numbers against the
//! committed references in `results/reference/` (see `fourier_ao::reference`).

use clap::Args;
use fourier_ao::experiment::{Plan, run_plan};
use fourier_ao::figures::{Figure, Outcome, REGISTRY, Source};
use fourier_ao::io::write_atomic;
use fourier_ao::pipeline::{Context, run_figure};
use fourier_ao::reference::{Comparison, compare_rows, from_csv, rows_of, to_csv};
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
        let outcome = run_figure(fig, ctx)?;
        let seeds = match &outcome {
            Outcome::Experiment(r) => {
                rows.extend(rows_of(&r.summary));
                format!("{:?}", r.plan.seeds)
            }
            Outcome::Probe(r) => {
                rows.extend(r.checked.iter().cloned());
                "\"none (deterministic probe)\"".into()
            }
            _ => continue,
        };
        prov.push_str(&format!(
            "[{}]\nfile = {:?}\nseeds = {seeds}\nfile_hash = \"{:016x}\"\n\n",
            fig.id,
            fig.file,
            fourier_ao::random::fnv1a(&[fig.text.as_bytes()])
        ));
    }
    let path = reference_path(quick);
    write_atomic(&path, to_csv(&rows).as_bytes())?;
    write_atomic(
        &path.with_file_name(if quick {
            "provenance-quick.toml"
        } else {
            "provenance.toml"
        }),
        prov.as_bytes(),
    )?;
    eprintln!("wrote {}: {} rows", path.display(), rows.len());
    Ok(())
}
