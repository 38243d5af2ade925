//! Sharding and Slurm (issue: scale out). The shard tests need no scheduler; the Slurm tests run
//! on a real cluster (`.ci/slurm-up.sh`, started by `.ci/run`) and are skipped with a printed
//! reason when `sbatch` is absent — unless `FOURIER_AO_REQUIRE_SLURM=1` (CI), where that fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant, SystemTime};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
}

fn tmpdir(name: &str) -> PathBuf {
    crate::common::fresh_tmpdir("slurm", name)
}

fn run_ok(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "{cmd:?}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// A small closed-loop experiment: 3 points × 3 seeds = 9 jobs of a 12×12 system.
const SMALL: &str = r#"
name = "shard-small"
seeds = 3

[telescope]
diameter_m = 2.4

[wfs]
n_lenslets = 12

[loop]
mode = "closed"
warmup_frames = 10
exposure_frames = 20

[outputs]
rerun = false
eta = true

[sweep]
"reconstructor.extension.iterations" = [0, 1, 2]
"#;

/// The summary tables (CSV text) under `tables`, by file name.
fn summaries(tables: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(tables).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if name.ends_with("_summary.csv") {
            out.insert(name, std::fs::read_to_string(e.path()).unwrap());
        }
    }
    assert!(!out.is_empty(), "no summary tables in {}", tables.display());
    out
}

/// Cache files (job records) with their modification times.
fn cache(out: &Path) -> BTreeMap<PathBuf, SystemTime> {
    fn walk(d: &Path, acc: &mut BTreeMap<PathBuf, SystemTime>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                if !p.ends_with("eta") {
                    walk(&p, acc);
                }
            } else if p.extension().is_some_and(|x| x == "json") {
                acc.insert(p.clone(), e.metadata().unwrap().modified().unwrap());
            }
        }
    }
    let mut acc = BTreeMap::new();
    walk(&out.join("cache"), &mut acc);
    acc
}

fn small_file(dir: &Path) -> PathBuf {
    let f = dir.join("shard-small.toml");
    std::fs::write(&f, SMALL).unwrap();
    f
}

/// The local reference of the small experiment (computed once per test binary).
fn small_local() -> &'static BTreeMap<String, String> {
    static LOCAL: OnceLock<BTreeMap<String, String>> = OnceLock::new();
    LOCAL.get_or_init(|| {
        let dir = tmpdir("local-small");
        let f = small_file(&dir);
        run_ok(bin().args(["run", f.to_str().unwrap(), "--out", dir.to_str().unwrap()]));
        summaries(&dir.join("tables"))
    })
}

#[test]
fn shards_computed_separately_then_merged_equal_one_local_run() {
    let dir = tmpdir("shards");
    let f = small_file(&dir);
    let out = dir.join("out");
    let run = |extra: &[&str]| {
        let mut c = bin();
        c.args([
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ]);
        c.args(extra);
        c.output().unwrap()
    };
    // A merge before any shard computes nothing and names what is missing.
    let o = run(&["--cached-only"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("9 of 9 jobs and 3 η values"), "{err}");
    assert!(
        err.contains("shard-small: shard-small iterations=0 seed 0"),
        "{err}"
    );
    assert!(cache(&out).is_empty(), "a merge computed something");
    let mut counts = Vec::new();
    for k in 0..3 {
        let before = cache(&out).len();
        let o = run(&["--shard", &format!("{k}/3")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        counts.push(cache(&out).len() - before);
        assert!(!out.join("tables").exists(), "a shard wrote tables");
    }
    assert_eq!(
        counts.iter().sum::<usize>(),
        9,
        "every job in exactly one shard: {counts:?}"
    );
    assert!(counts.iter().all(|&c| c >= 2), "balanced: {counts:?}");
    let stamps = cache(&out);
    let o = run(&["--cached-only"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(cache(&out), stamps, "the merge recomputed a job");
    assert_eq!(&summaries(&out.join("tables")), small_local());
}

#[test]
fn bad_shard_arguments_and_slurm_variables_exit_2() {
    let dir = tmpdir("bad-shard");
    let f = small_file(&dir);
    // (arguments, environment, what the error says)
    type Case<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (vec!["--shard", "3/3"], vec![], "outside [0, 3)"),
        (vec!["--shard", "0/0"], vec![], "outside [0, 0)"),
        (vec!["--shard", "x"], vec![], "expected K/N"),
        (
            vec!["--shard", "slurm"],
            vec![],
            "SLURM_ARRAY_TASK_ID is not set",
        ),
        (
            vec!["--shard", "slurm"],
            vec![("SLURM_ARRAY_TASK_ID", "0")],
            "SLURM_ARRAY_TASK_COUNT is not set",
        ),
        (
            vec!["--shard", "slurm"],
            vec![
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            "outside [0, 4)",
        ),
    ];
    for (args, env, needle) in cases {
        let mut c = bin();
        c.args(["run", f.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
        c.args(&args);
        c.env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("SLURM_ARRAY_TASK_COUNT");
        for (k, v) in &env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?} {env:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    }
    for args in [
        vec!["slurm", "submit", "reproduce", "all"],
        vec![
            "slurm",
            "submit",
            "reproduce",
            "nosuch",
            "--tasks",
            "2",
            "--dry-run",
        ],
        vec!["slurm", "status", "no-such-run"],
    ] {
        let o = bin()
            .args(&args)
            .args(["--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

// ---- on a real Slurm ----

/// Whether a Slurm client is here; `FOURIER_AO_REQUIRE_SLURM=1` turns "no" into a failure.
fn slurm() -> bool {
    let here = Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    if !here {
        assert!(
            std::env::var("FOURIER_AO_REQUIRE_SLURM").as_deref() != Ok("1"),
            "FOURIER_AO_REQUIRE_SLURM=1 but no Slurm cluster answers (sinfo)"
        );
        eprintln!("SKIPPED: no Slurm here (sinfo failed); .ci/run starts a one-node cluster");
    }
    here
}

/// Waits until `squeue` no longer lists `id`, then its final state from `scontrol`.
fn wait_job(id: &str) -> String {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(900) {
        let o = Command::new("squeue")
            .args(["-h", "-j", id])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&o.stdout).trim().is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(300));
    }
    let o = Command::new("scontrol")
        .args(["show", "job", "-o", id])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let states: Vec<&str> = text
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("JobState="))
        .collect();
    if states.iter().all(|s| *s == "COMPLETED") && !states.is_empty() {
        "COMPLETED".into()
    } else {
        states.join(",")
    }
}

/// `run ID: shards A (…), merge M (afterok)` → (run id, array id, merge id).
fn submitted(stdout: &[u8]) -> (String, String, String) {
    let text = String::from_utf8_lossy(stdout);
    let line = text.lines().find(|l| l.starts_with("run ")).expect(&text);
    let w: Vec<&str> = line.split_whitespace().collect();
    (w[1].trim_end_matches(':').into(), w[3].into(), w[7].into())
}

#[test]
fn slurm_array_of_three_reproduces_fig_cl_strehl_quick_like_a_local_run() {
    if !slurm() {
        return;
    }
    let dir = tmpdir("fig");
    let (local, remote) = (dir.join("local"), dir.join("remote"));
    run_ok(bin().args([
        "reproduce",
        "fig-cl-strehl",
        "--quick",
        "--no-rerun",
        "--out",
        local.to_str().unwrap(),
        "--figures",
        dir.join("figs-local").to_str().unwrap(),
    ]));
    let o = run_ok(bin().current_dir(&dir).args([
        "slurm",
        "submit",
        "reproduce",
        "fig-cl-strehl",
        "--quick",
        "--no-rerun",
        "--out",
        remote.to_str().unwrap(),
        "--figures",
        dir.join("figs-remote").to_str().unwrap(),
        "--tasks",
        "3",
    ]));
    let (run, array, merge) = submitted(&o.stdout);
    assert_eq!(wait_job(&array), "COMPLETED", "shards");
    assert_eq!(wait_job(&merge), "COMPLETED", "merge");
    for k in 0..3 {
        let log =
            std::fs::read_to_string(remote.join(format!("slurm/{run}/shard-{k}.out"))).unwrap();
        assert!(log.contains(&format!("shard {k}/3")), "{log}");
    }
    assert_eq!(
        summaries(&remote.join("quick/tables")),
        summaries(&local.join("quick/tables"))
    );
    let o = run_ok(bin().args(["slurm", "status", &run, "--out", remote.to_str().unwrap()]));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("complete: all"), "{text}");
}

#[test]
fn a_failed_shard_cancels_the_merge_and_a_second_submit_computes_only_the_missing_jobs() {
    if !slurm() {
        return;
    }
    let dir = tmpdir("fail");
    let f = small_file(&dir);
    let out = dir.join("out");
    let submit = |extra: &[&str]| {
        let mut c = bin();
        c.current_dir(&dir).args([
            "slurm",
            "submit",
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--tasks",
            "3",
        ]);
        c.args(extra);
        run_ok(&mut c)
    };
    // Write the scripts, make task 1 fail, submit them by hand as the README says.
    let o = submit(&["--dry-run"]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let run = text
        .split_whitespace()
        .nth(1)
        .unwrap()
        .trim_end_matches(':')
        .to_owned();
    let folder = out.join("slurm").join(&run);
    let shards = folder.join("shards.sbatch");
    let script = std::fs::read_to_string(&shards).unwrap();
    let broken = script.replace(
        "exec ",
        "[ \"$SLURM_ARRAY_TASK_ID\" != 1 ] || exit 3\nexec ",
    );
    std::fs::write(&shards, broken).unwrap();
    let sbatch = |args: &[&str]| {
        let o = run_ok(Command::new("sbatch").arg("--parsable").args(args));
        String::from_utf8_lossy(&o.stdout).trim().to_owned()
    };
    let array = sbatch(&[shards.to_str().unwrap()]);
    let merge = sbatch(&[
        &format!("--dependency=afterok:{array}"),
        "--kill-on-invalid-dep=yes",
        folder.join("merge.sbatch").to_str().unwrap(),
    ]);
    let states = wait_job(&array);
    assert!(states.contains("FAILED"), "array: {states}");
    let merge_state = wait_job(&merge);
    assert!(merge_state.contains("CANCELLED"), "merge: {merge_state}");
    assert!(!out.join("tables").exists(), "the merge ran");
    let done = cache(&out);
    assert!(
        !done.is_empty() && done.len() < 9,
        "the other shards' jobs are kept: {}",
        done.len()
    );
    let o = run_ok(bin().args(["slurm", "status", &run, "--out", out.to_str().unwrap()]));
    let status = String::from_utf8_lossy(&o.stdout);
    let missing = 9 - done.len();
    assert!(
        status.contains(&format!("missing {missing} jobs")),
        "{status}"
    );
    assert!(
        status.contains("shard-small: shard-small iterations="),
        "{status}"
    );
    // Submit again with the same arguments: only the missing jobs are computed.
    let o = submit(&[]);
    let (run2, array, merge) = submitted(&o.stdout);
    assert_eq!(run2, run, "same arguments, same run");
    assert_eq!(wait_job(&array), "COMPLETED");
    assert_eq!(wait_job(&merge), "COMPLETED");
    let after = cache(&out);
    assert_eq!(after.len(), 9);
    for (p, t) in &done {
        assert_eq!(after.get(p), Some(t), "{} was recomputed", p.display());
    }
    assert_eq!(&summaries(&out.join("tables")), small_local());
}
