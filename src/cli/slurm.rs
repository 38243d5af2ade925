//! `fourier-ao slurm submit|status`: a reproduction as a Slurm job array (one shard per task)
//! and a merge job behind it (`afterok`, cancelled if a shard fails). No scheduler of our own:
//! two plain batch scripts under `OUT/slurm/<run-id>/`, submitted with `sbatch --parsable`.

use super::input_error;
use clap::{Args, Parser, Subcommand};
use fourier_ao::experiment::{Missing, Plan, missing_jobs};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Args, Debug)]
pub struct SlurmArgs {
    #[command(subcommand)]
    pub command: SlurmCommand,
}

#[derive(Subcommand, Debug)]
pub enum SlurmCommand {
    /// Submit `<reproduce|run arguments>` as an array of `--tasks N` shards plus a merge job.
    ///
    /// Options of this command (anywhere among the arguments): --tasks N (required),
    /// --partition P, --time T, --cpus-per-task C (default 1), --mem M, --account A, --dry-run
    /// (write the scripts, submit nothing). Everything else is the reproduction's command line,
    /// e.g. `slurm submit reproduce fig-cl-strehl --quick --tasks 3`.
    #[command(verbatim_doc_comment)]
    Submit {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, required = true)]
        args: Vec<String>,
    },
    /// Jobs done and missing in the cache for a submitted run, and its Slurm job states.
    Status {
        /// the run id `slurm submit` printed (a folder of OUT/slurm)
        run_id: String,
    },
}

/// What `slurm submit` takes for itself; the rest is the reproduction's command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SubmitOptions {
    pub tasks: usize,
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub mem: Option<String>,
    pub account: Option<String>,
    pub dry_run: bool,
    /// `reproduce …` or `run …`, as the user wrote it.
    pub command: Vec<String>,
}

/// Splits `slurm submit`'s arguments into its own options and the reproduction's command.
pub fn split_submit_args(args: &[String]) -> anyhow::Result<SubmitOptions> {
    let mut o = SubmitOptions {
        cpus_per_task: 1,
        ..Default::default()
    };
    let mut tasks = None;
    let mut it = args.iter().peekable();
    while let Some(a) = it.next() {
        let (key, inline) = match a.split_once('=') {
            Some((k, v)) if k.starts_with("--") => (k, Some(v.to_owned())),
            _ => (a.as_str(), None),
        };
        let takes_value = matches!(
            key,
            "--tasks" | "--partition" | "--time" | "--cpus-per-task" | "--mem" | "--account"
        );
        if key == "--dry-run" {
            o.dry_run = true;
            continue;
        }
        if !takes_value {
            o.command.push(a.clone());
            continue;
        }
        let value = match inline {
            Some(v) => v,
            None => it
                .next()
                .cloned()
                .ok_or_else(|| input_error(format!("slurm submit: {key} needs a value")))?,
        };
        let count = |v: &str| {
            v.parse::<usize>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| input_error(format!("slurm submit: {key} '{v}' must be ≥ 1")))
        };
        match key {
            "--tasks" => tasks = Some(count(&value)?),
            "--cpus-per-task" => o.cpus_per_task = count(&value)?,
            "--partition" => o.partition = Some(value),
            "--time" => o.time = Some(value),
            "--mem" => o.mem = Some(value),
            _ => o.account = Some(value),
        }
    }
    o.tasks = tasks.ok_or_else(|| input_error("slurm submit: --tasks N is required"))?;
    match o.command.first().map(|s| s.as_str()) {
        Some("reproduce" | "run") => {}
        other => {
            return Err(input_error(format!(
                "slurm submit: expected `reproduce …` or `run …`, got {}",
                other.map_or("nothing".to_owned(), |s| format!("'{s}'"))
            )));
        }
    }
    if o.command
        .iter()
        .any(|a| a == "--shard" || a.starts_with("--shard="))
    {
        return Err(input_error(
            "slurm submit: --shard is set by the batch script",
        ));
    }
    Ok(o)
}

/// The reproduction's own parse (so `submit` refuses what a task would refuse, before queuing).
fn parse_command(command: &[String]) -> anyhow::Result<super::Cli> {
    super::Cli::try_parse_from(
        std::iter::once("fourier-ao".to_owned()).chain(command.iter().cloned()),
    )
    .map_err(|e| {
        input_error(format!(
            "slurm submit: {}",
            e.to_string().lines().next().unwrap_or("bad arguments")
        ))
    })
}

/// The plans a reproduction command runs.
fn plans_of(cli: &super::Cli) -> anyhow::Result<Vec<Plan>> {
    match &cli.command {
        super::Command::Reproduce(r) => {
            super::reproduce::experiment_plans(&super::reproduce::figures_of(&r.id)?, cli.quick)
        }
        super::Command::Run(r) => Ok(vec![super::run::load_plan(&r.file, cli.quick, r.seeds)?]),
        _ => Err(input_error(
            "slurm: only `reproduce` and `run` can be submitted",
        )),
    }
}

/// Run id: the command's words as a slug plus a hash of the command and the task count, so the
/// same submission finds its folder again.
pub fn run_id(command: &[String], tasks: usize) -> String {
    let text = format!("{}|{tasks}", command.join("\u{1f}"));
    let hash = fourier_ao::random::fnv1a(&[text.as_bytes()]);
    let words: Vec<&str> = command
        .iter()
        .map(|s| s.trim_start_matches('-'))
        .filter(|s| !s.is_empty() && !s.contains('/'))
        .take(4)
        .collect();
    let slug = fourier_ao::experiment::limits::slug(&words.join("-"));
    format!(
        "{}-{:08x}",
        slug.chars().take(40).collect::<String>(),
        hash as u32
    )
}

/// A shell word, single-quoted where needed.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:+,@%".contains(c))
    {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The two batch scripts: the shard array and the merge.
pub fn batch_scripts(
    o: &SubmitOptions,
    exe: &Path,
    cwd: &Path,
    dir: &Path,
    id: &str,
) -> (String, String) {
    let header = |name: &str, log: &str| {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={}\n#SBATCH --output={}\n",
            o.cpus_per_task,
            dir.join(log).display()
        );
        for (k, v) in [
            ("partition", &o.partition),
            ("time", &o.time),
            ("mem", &o.mem),
            ("account", &o.account),
        ] {
            if let Some(v) = v {
                let _ = writeln!(h, "#SBATCH --{k}={v}");
            }
        }
        h
    };
    let command: Vec<String> = o.command.iter().map(|a| quote(a)).collect();
    let exe = quote(&exe.display().to_string());
    let cwd = quote(&cwd.display().to_string());
    let shards = format!(
        "{}#SBATCH --array=0-{}\n# Shard $SLURM_ARRAY_TASK_ID of {} (the index is the shard: keep the array 0-{}).\n# Each task computes its share of the jobs into the cache and writes nothing else.\nset -euo pipefail\ncd {cwd}\nexec {exe} {} --shard slurm\n",
        header(&format!("fao-{id}-shards"), "shard-%a.out"),
        o.tasks - 1,
        o.tasks,
        o.tasks - 1,
        command.join(" ")
    );
    let merge = format!(
        "{}# Submit with --dependency=afterok:<array job id> --kill-on-invalid-dep=yes: it builds the\n# tables, figures and README from the cache and fails, listing them, if any job is missing.\nset -euo pipefail\ncd {cwd}\nexec {exe} {} --cached-only\n",
        header(&format!("fao-{id}-merge"), "merge.out"),
        command.join(" ")
    );
    (shards, merge)
}

fn sbatch(args: &[&str]) -> anyhow::Result<String> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .map_err(|e| anyhow::anyhow!("sbatch: {e} (is Slurm's client on PATH?)"))?;
    anyhow::ensure!(
        o.status.success(),
        "sbatch {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr).trim()
    );
    let text = String::from_utf8_lossy(&o.stdout);
    Ok(text.trim().split(';').next().unwrap_or("").to_owned())
}

fn run_dir(out: &Path, id: &str) -> PathBuf {
    out.join("slurm").join(id)
}

pub fn submit(args: &[String], top: &super::Cli) -> anyhow::Result<()> {
    let mut o = split_submit_args(args)?;
    // Global options given before `slurm` (e.g. `--out`) belong to the reproduction.
    if top.out != Path::new(super::DEFAULT_OUT)
        && !o
            .command
            .iter()
            .any(|a| a == "--out" || a.starts_with("--out="))
    {
        o.command
            .extend(["--out".to_owned(), top.out.display().to_string()]);
    }
    if top.quick && !o.command.iter().any(|a| a == "--quick") {
        o.command.push("--quick".to_owned());
    }
    let cli = parse_command(&o.command)?;
    plans_of(&cli)?; // a bad file or id fails here, not in the queue
    let id = run_id(&o.command, o.tasks);
    let cwd = std::env::current_dir()?;
    let dir = cwd.join(run_dir(&cli.out, &id));
    std::fs::create_dir_all(&dir)?;
    let exe = std::env::current_exe()?;
    let (shards, merge) = batch_scripts(&o, &exe, &cwd, &dir, &id);
    let (shards_path, merge_path) = (dir.join("shards.sbatch"), dir.join("merge.sbatch"));
    fourier_ao::io::write_atomic(&shards_path, shards.as_bytes())?;
    fourier_ao::io::write_atomic(&merge_path, merge.as_bytes())?;
    fourier_ao::io::write_atomic(
        &dir.join("command.json"),
        serde_json::to_string(&o.command)?.as_bytes(),
    )?;
    let (s, m) = (shards_path.display(), merge_path.display());
    if o.dry_run {
        println!("run {id}: wrote {s} and {m} (not submitted)");
        println!(
            "submit by hand:\n  A=$(sbatch --parsable {s})\n  sbatch --parsable --dependency=afterok:$A --kill-on-invalid-dep=yes {m}"
        );
        return Ok(());
    }
    let array = sbatch(&[&shards_path.display().to_string()])?;
    let merge_id = sbatch(&[
        &format!("--dependency=afterok:{array}"),
        "--kill-on-invalid-dep=yes",
        &merge_path.display().to_string(),
    ])?;
    let mut jobs = std::fs::read_to_string(dir.join("jobs")).unwrap_or_default();
    let _ = writeln!(jobs, "{array} shards\n{merge_id} merge");
    fourier_ao::io::write_atomic(&dir.join("jobs"), jobs.as_bytes())?;
    println!(
        "run {id}: shards {array} (array 0-{}), merge {merge_id} (afterok)",
        o.tasks - 1
    );
    println!("follow: squeue -j {array},{merge_id}");
    println!(
        "        fourier-ao slurm status {id}{}",
        if cli.out == Path::new(super::DEFAULT_OUT) {
            String::new()
        } else {
            format!(" --out {}", quote(&cli.out.display().to_string()))
        }
    );
    println!("logs:   {}", dir.display());
    Ok(())
}

/// `scontrol show job -o ID` → `(task, JobState)` per line (one per array task).
fn job_states(id: &str) -> Option<Vec<(String, String)>> {
    let o = Command::new("scontrol")
        .args(["show", "job", "-o", id])
        .output()
        .ok()?;
    if !o.status.success() {
        return None;
    }
    let field = |line: &str, k: &str| {
        line.split_whitespace()
            .find_map(|w| w.strip_prefix(k))
            .map(|v| v.to_owned())
    };
    Some(
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let task = field(l, "ArrayTaskId=").unwrap_or_default();
                (task, field(l, "JobState=").unwrap_or_else(|| "?".into()))
            })
            .collect(),
    )
}

pub fn status(run: &str, top: &super::Cli) -> anyhow::Result<()> {
    let dir = run_dir(&top.out, run);
    let command: Vec<String> = std::fs::read_to_string(dir.join("command.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            input_error(format!(
                "slurm status: no run '{run}' under {} (the id `slurm submit` printed; --out as given to it)",
                top.out.join("slurm").display()
            ))
        })?;
    let cli = parse_command(&command)?;
    let out = cli.out_dir();
    let (mut total, mut missing) = (0, Missing::default());
    for plan in plans_of(&cli)? {
        let m = missing_jobs(&plan, &out)?;
        let n = plan.points.len() * plan.seeds.len();
        println!(
            "{:<22} {:>5} / {:<5} jobs in the cache",
            plan.name,
            n - m.jobs.len(),
            n
        );
        total += n;
        missing.extend(m);
    }
    println!("command: fourier-ao {}", command.join(" "));
    if missing.is_empty() {
        println!("complete: all {total} jobs are in the cache");
    } else {
        println!(
            "missing {} jobs{}:",
            missing.jobs.len(),
            missing.eta_suffix()
        );
        let n = missing.jobs.len() + missing.etas.len();
        for m in missing.labels().take(20) {
            println!("  {m}");
        }
        if n > 20 {
            println!("  … and {} more", n - 20);
        }
    }
    let jobs = std::fs::read_to_string(dir.join("jobs")).unwrap_or_default();
    for line in jobs.lines() {
        let Some((id, role)) = line.split_once(' ') else {
            continue;
        };
        match job_states(id) {
            Some(states) => {
                let text: Vec<String> = states
                    .iter()
                    .map(|(t, s)| {
                        if t.is_empty() {
                            s.clone()
                        } else {
                            format!("{t}:{s}")
                        }
                    })
                    .collect();
                println!("slurm {role} {id}: {}", text.join(" "));
            }
            None => println!(
                "slurm {role} {id}: not known to scontrol (finished long ago, or no Slurm here)"
            ),
        }
    }
    Ok(())
}

pub fn run(a: &SlurmArgs, top: &super::Cli) -> anyhow::Result<()> {
    match &a.command {
        SlurmCommand::Submit { args } => submit(args, top),
        SlurmCommand::Status { run_id } => status(run_id, top),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(|w| w.to_owned()).collect()
    }

    #[test]
    fn submit_arguments_split_into_ours_and_the_reproduction() {
        let o = split_submit_args(&words(
            "reproduce fig-cl-strehl --quick --tasks 3 --time=00:10:00 --dry-run --cpus-per-task 2",
        ))
        .unwrap();
        assert_eq!(o.command, words("reproduce fig-cl-strehl --quick"));
        assert_eq!((o.tasks, o.cpus_per_task, o.dry_run), (3, 2, true));
        assert_eq!(o.time.as_deref(), Some("00:10:00"));
        for bad in [
            "reproduce all",
            "reproduce all --tasks 0",
            "reproduce all --tasks",
            "bench --tasks 2",
            "reproduce all --tasks 2 --shard 0/2",
        ] {
            assert!(split_submit_args(&words(bad)).is_err(), "{bad}");
        }
        assert_eq!(
            run_id(&words("reproduce all --quick"), 4),
            run_id(&words("reproduce all --quick"), 4)
        );
        assert_ne!(
            run_id(&words("reproduce all --quick"), 4),
            run_id(&words("reproduce all --quick"), 2)
        );
    }
}
