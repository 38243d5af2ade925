//! Experiment harness (issue: harness): determinism across thread counts, resume after a kill,
//! Rerun recordings, parquet tables, bad experiment files, and the SPHERE-like closed loop.

use fourier_ao::experiment::{Plan, RunOptions, run_plan};
use fourier_ao::tables::{read_parquet, write_experiment_tables};
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
}

fn tmpdir(name: &str) -> PathBuf {
    crate::common::fresh_tmpdir("harness", name)
}

/// A small closed-loop experiment (12×12 lenslets) with a sweep.
const SMALL: &str = r#"
name = "small"
seeds = 3

[telescope]
diameter_m = 2.4

[wfs]
n_lenslets = 12

[loop]
mode = "closed"
warmup_frames = 10
exposure_frames = 30

[outputs]
log_every = 10
psf = true
eta = true

[sweep]
"reconstructor.extension.iterations" = [0, 2]
"reconstructor.periodic" = [true, false]
"#;

fn opts(out: &Path, threads: usize, rerun: bool) -> RunOptions {
    RunOptions::new(out, rerun, Some(threads))
}

/// Per-job table (it holds no wall-clock time: a regenerated table equals its committed copy).
fn table_without_wall(out: &Path, name: &str) -> polars::prelude::DataFrame {
    read_parquet(&out.join("tables").join(format!("{name}.parquet"))).unwrap()
}

#[test]
fn one_and_two_threads_and_the_cache_give_identical_tables() {
    let plan = Plan::from_toml(SMALL, "small.toml", false, None).unwrap();
    let mut frames = Vec::new();
    for threads in [1, 2] {
        let out = tmpdir(&format!("threads{threads}"));
        let records = run_plan(&plan, &opts(&out, threads, false)).unwrap();
        write_experiment_tables(&plan, &records, &out).unwrap();
        frames.push((
            table_without_wall(&out, "small"),
            std::fs::read(out.join("tables/small_summary.csv")).unwrap(),
        ));
    }
    assert!(
        frames[0].0.equals_missing(&frames[1].0),
        "per-job tables differ between 1 and 2 threads"
    );
    assert_eq!(
        frames[0].1, frames[1].1,
        "summary tables differ between 1 and 2 threads"
    );
    // The same plan again: every job now comes from the cache, and the tables must not move by
    // even one ulp (cached records reload bit-identical).
    let out = std::env::temp_dir().join(format!(
        "fourier-ao-harness-threads2-{}",
        std::process::id()
    ));
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    write_experiment_tables(&plan, &records, &out).unwrap();
    assert!(
        table_without_wall(&out, "small").equals_missing(&frames[1].0),
        "per-job tables from the cache differ from the fresh run"
    );
    assert_eq!(
        std::fs::read(out.join("tables/small_summary.csv")).unwrap(),
        frames[1].1,
        "summary tables from the cache differ from the fresh run"
    );
}

#[test]
fn parquet_tables_read_back_with_expected_columns() {
    let out = tmpdir("parquet");
    let plan = Plan::from_toml(SMALL, "small.toml", false, Some(2)).unwrap();
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    write_experiment_tables(&plan, &records, &out).unwrap();
    let runs = read_parquet(&out.join("tables/small.parquet")).unwrap();
    assert_eq!(runs.height(), 4 * 2, "4 sweep points × 2 seeds");
    for c in [
        "experiment",
        "point",
        "extension",
        "iterations",
        "window",
        "periodic",
        "seed",
        "strehl_k",
        "strehl_k_peak",
        "marechal_k",
        "residual_rms_nm",
        "eta",
        "health",
    ] {
        assert!(runs.column(c).is_ok(), "runs table lacks {c}");
    }
    assert!(
        runs.column("wall_s").is_err(),
        "no machine-dependent column"
    );
    let summary = read_parquet(&out.join("tables/small_summary.parquet")).unwrap();
    assert_eq!(summary.height(), 4);
    for c in [
        "n_seeds",
        "strehl_k_mean",
        "strehl_k_std",
        "strehl_k_ci_low",
        "strehl_k_ci_high",
        "residual_rms_nm_mean",
        "eta",
        "unconverged_runs",
    ] {
        assert!(summary.column(c).is_ok(), "summary table lacks {c}");
    }
    let prov = std::fs::read_to_string(out.join("tables/small_provenance.toml")).unwrap();
    assert!(prov.contains("stream = \"small\""), "{prov}");
    assert!(
        !prov.contains("git_commit"),
        "nothing that changes at every commit"
    );
}

/// The Rerun CLI from the environment (`.ci/run` installs rerun-sdk 0.36.3 in a venv).
fn rerun_cli() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("FOURIER_AO_RERUN_CLI").map(PathBuf::from),
        Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/rerun")),
        std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/fourier-ao/venv/bin/rerun")),
    ];
    candidates.into_iter().flatten().find(|p| p.exists())
}

fn rrd_files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(rrd_files(&p));
            } else if p.extension().is_some_and(|x| x == "rrd") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// An open-loop experiment with PSDs and no PSF (the other layout).
const SMALL_OPEN: &str = r#"
name = "small-open"
seeds = 2

[telescope]
diameter_m = 2.4

[wfs]
n_lenslets = 12

[loop]
mode = "open"
warmup_frames = 0
exposure_frames = 12
frame_stride = 5

[outputs]
log_every = 5
psd = true

[[case]]
label = "hudgin"
set = { "reconstructor.extension" = "hudgin", "reconstructor.periodic" = true }

[[case]]
label = "gerchberg 2"
set = { "reconstructor.extension" = "gerchberg", "reconstructor.extension.iterations" = 2 }
"#;

/// Every recording (per job and the experiment's comparison) decoded from the `.rrd` itself:
/// each blueprint view shows at least one logged entity and every entity is in a view, the maps
/// are at the snapshot steps (first corrected frame, first exposure frame, last frame, every
/// `log_every`), the layout opens paused, names are unique; then `rerun rrd verify`.
#[test]
fn recordings_match_their_layout_and_hold_the_snapshot_steps() {
    use fourier_ao::record::inspect::read_rrd;
    let out = tmpdir("rrd");
    for (name, text) in [("small", SMALL), ("small-open", SMALL_OPEN)] {
        let file = out.join(format!("{name}.toml"));
        std::fs::write(&file, text.replace("seeds = 3", "seeds = 2")).unwrap();
        let o = bin()
            .args([
                "run",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let files = rrd_files(&out.join("recordings"));
    // 4 points × 2 seeds + summary; 2 points × 2 seeds + summary.
    assert_eq!(files.len(), 8 + 1 + 4 + 1, "{files:?}");
    let mut names = std::collections::BTreeSet::new();
    for f in &files {
        let c = read_rrd(f).unwrap();
        let shown = |e: &str| c.entities.contains_key(e);
        assert!(!c.views.is_empty(), "{}: no blueprint", f.display());
        assert!(
            c.empty_views().is_empty(),
            "{}: views without data {:?}",
            f.display(),
            c.empty_views()
        );
        assert!(
            c.unshown_entities().is_empty(),
            "{}: entities in no view {:?}",
            f.display(),
            c.unshown_entities()
        );
        // Following: the cursor opens on the last frame and stays there (nothing plays).
        assert_eq!(
            c.play_state.as_deref(),
            Some("Following"),
            "{}",
            f.display()
        );
        let name = c.name.clone().expect("recording name");
        let folder = f.parent().unwrap().to_path_buf();
        assert!(
            names.insert((folder, name.clone())),
            "duplicate name {name}"
        );
        let summary = f.file_name().unwrap() == "summary.rrd";
        let open = f.parent().unwrap().ends_with("small-open");
        if summary {
            assert!(c.app_id.ends_with("summary"), "{}", c.app_id);
            let n_points = if open { 2 } else { 4 };
            let series = c
                .entities
                .keys()
                .filter(|e| e.starts_with("/strehl/"))
                .count();
            assert_eq!(series, n_points, "{}: {:?}", f.display(), c.entities.keys());
            let psfs = c.entities.keys().filter(|e| e.starts_with("/psf/")).count();
            assert_eq!(psfs, if open { 0 } else { n_points });
            assert_eq!(shown("/psd/turbulence"), open);
            continue;
        }
        assert!(name.starts_with('s') && name.contains(" · "), "{name}");
        let expected: Vec<i64> = if open {
            vec![0, 5, 10, 11] // every 5th, the last frame (open loop: frame 0 is corrected)
        } else {
            vec![0, 1, 10, 20, 30, 39] // + first corrected (delay 1), first exposure, last
        };
        for e in [
            "/phase/turbulence_nm",
            "/phase/reconstruction_nm",
            "/phase/residual_nm",
            "/slopes/x_rad",
            "/slopes/y_extended_rad",
        ] {
            let steps: Vec<i64> = c.steps(e).into_iter().collect();
            assert_eq!(steps, expected, "{}: {e}", f.display());
        }
        let strehl = c.steps("/strehl");
        let rms = c.steps("/residual_rms_nm");
        let total = if open { 12 } else { 40 };
        assert_eq!(strehl.len(), total);
        assert_eq!(
            rms.first().copied(),
            Some(if open { 0 } else { 10 }),
            "rms from the first exposure frame"
        );
        assert_eq!(shown("/psf/log10_of_dl_peak"), !open);
        assert!(c.steps("/psf/log10_of_dl_peak").is_empty(), "PSF is static");
        assert_eq!(shown("/psd/residual"), open);
    }
    let Some(cli) = rerun_cli() else {
        eprintln!("SKIPPED rrd verify: no Rerun CLI (set FOURIER_AO_RERUN_CLI or run .ci/run)");
        return;
    };
    for f in &files {
        let o = Command::new(&cli)
            .args(["rrd", "verify"])
            .arg(f)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "rrd verify {}: {}",
            f.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

fn cache_files(out: &Path) -> Vec<(PathBuf, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(out.join("cache/small"))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect::<Vec<PathBuf>>()
        })
        .unwrap_or_default()
        .into_iter()
        .map(|p: PathBuf| {
            let t = std::fs::metadata(&p).unwrap().modified().unwrap();
            (p, t)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_killed_run_resumes_without_recomputing_and_leaves_nothing_truncated() {
    let out = tmpdir("resume");
    let file = out.join("small.toml");
    std::fs::write(&file, SMALL.replace("seeds = 3", "seeds = 6")).unwrap();
    let run = || {
        bin()
            .args([
                "run",
                file.to_str().unwrap(),
                "--jobs",
                "1",
                "--out",
                out.to_str().unwrap(),
            ])
            .spawn()
            .unwrap()
    };
    let mut child = run();
    // Kill it once a few jobs are cached.
    let t0 = std::time::Instant::now();
    while cache_files(&out).len() < 3 && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = cache_files(&out);
    assert!(
        before.len() >= 3 && before.len() < 24,
        "kill came too late or too early: {} jobs cached",
        before.len()
    );
    // Whatever was left: every named recording is complete, no table exists half-written.
    if let Some(cli) = rerun_cli() {
        for f in rrd_files(&out.join("recordings")) {
            let o = Command::new(&cli)
                .args(["rrd", "verify"])
                .arg(&f)
                .output()
                .unwrap();
            assert!(o.status.success(), "truncated recording {}", f.display());
        }
    }
    for t in ["small.csv", "small.parquet", "small_summary.csv"] {
        assert!(
            !out.join("tables").join(t).exists(),
            "{t} written before the run finished"
        );
    }
    let o = bin()
        .args([
            "run",
            file.to_str().unwrap(),
            "--jobs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = cache_files(&out);
    assert_eq!(after.len(), 24, "4 points × 6 seeds cached");
    for (p, t) in &before {
        let now = after
            .iter()
            .find(|(q, _)| q == p)
            .expect("cached job kept")
            .1;
        assert_eq!(*t, now, "{} was recomputed", p.display());
    }
    // 24 job recordings and the experiment's comparison recording.
    assert_eq!(rrd_files(&out.join("recordings")).len(), 25);
    let runs = read_parquet(&out.join("tables/small.parquet")).unwrap();
    assert_eq!(runs.height(), 24);
}

fn run_file(text: &str, name: &str) -> (Option<i32>, String) {
    crate::common::run_experiment_text(&tmpdir("bad"), name, text)
}

#[test]
fn bad_experiment_files_exit_2_naming_file_line_and_field() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "name = \"x\"\n[system\nn_lenslets = 12\n",
            "malformed.toml",
            &["malformed.toml", "line 2"],
        ),
        (
            "name = \"x\"\n[reconstructor]\nwindw = 3\n",
            "unknown.toml",
            &["unknown.toml", "line 3", "windw"],
        ),
        (
            "name = \"x\"\n\n[atmosphere]\nr0_m = -0.1\n",
            "r0.toml",
            &["r0.toml:4", "atmosphere.r0_m"],
        ),
        (
            "name = \"x\"\n[wfs]\nn_lenslets = 13\n[reconstructor]\nwindow = 3\n",
            "nope.toml",
            &["nope.toml", "reconstructor.window"],
        ),
        (
            "name = \"x\"\n[wfs]\nn_lenslets = 13\n[sweep]\n\"reconstructor.window\" = [2, 3]\n",
            "sweepodd.toml",
            &["sweepodd.toml:5", "reconstructor.window", "odd"],
        ),
        (
            "name = \"x\"\n[reconstructor]\nextension = { method = \"gerchberg\", iterations = -1 }\n",
            "neg.toml",
            &["neg.toml", "line 3", "iterations"],
        ),
        (
            "name = \"x\"\n[sweep]\n\"reconstructor.extension.itrations\" = [1]\n",
            "sweepkey.toml",
            &["sweepkey.toml:3", "itrations"],
        ),
        (
            "name = \"x\"\n[[case]]\nlabel = \"a\"\nset = { \"loop.gain\" = -1.0 }\n",
            "caseset.toml",
            &["caseset.toml:4", "loop.gain"],
        ),
        (
            "name = \"x\"\n[loop]\nframe_rate_hz = 0.0\n",
            "rate.toml",
            &["rate.toml:3", "loop.frame_rate_hz"],
        ),
        (
            "name = \"x\"\n[telescope]\npupil = \"vlt\"\n",
            "pupil.toml",
            &["pupil.toml", "line 3", "pupil = { shape = \"vlt\" }"],
        ),
        (
            "name = \"x\"\n[source]\nmagnitude = -10.0\n",
            "bright.toml",
            &["bright.toml:3", "source.magnitude", "-10"],
        ),
    ];
    for (text, name, needles) in cases {
        let (code, err) = run_file(text, name);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
        for rust_word in ["PupilShape", "internally tagged", "enum "] {
            assert!(!err.contains(rust_word), "{name}: {err}");
        }
        for n in *needles {
            assert!(
                err.contains(n),
                "{name}: error does not mention {n:?}: {err}"
            );
        }
    }
    let dir = tmpdir("badcli");
    let file = dir.join("ok.toml");
    std::fs::write(&file, "name = \"ok\"\n\n\n\nseeds = 2\n").unwrap();
    for (flag, value) in [("--seeds", "0"), ("--jobs", "0")] {
        let o = bin()
            .args(["run", file.to_str().unwrap(), flag, value])
            .args(["--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(
            err.contains(flag) && !err.contains("ok.toml:"),
            "{flag}: {err}"
        );
    }
    let o = bin()
        .args([
            "reproduce",
            "fig-nope",
            "--out",
            tmpdir("badid").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fig-nope") && err.contains("fig-cl-strehl"),
        "{err}"
    );
}

/// The SPHERE-like closed loop of Fig. 10 (40×40, diffractive SH with noise, Gerchberg 2
/// iterations), all its seeds, against the committed full-scale reference and its tolerance
/// (3 standard errors of the seed spread).
#[test]
fn sphere_like_closed_loop_matches_its_reference() {
    let fig = fourier_ao::figures::find("fig-cl-psf").unwrap();
    let mut plan = Plan::from_toml(fig.text, fig.file, false, None).unwrap();
    plan.points.retain(|p| p.case == "gerchberg 2");
    plan.points[0].index = 0;
    let out = tmpdir("sphere");
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    let summary = fourier_ao::results::summarise(&records);
    let refs = fourier_ao::reference::from_csv(
        &std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("results/reference/reference.csv"),
        )
        .unwrap(),
    )
    .unwrap();
    let cmp: Vec<_> = fourier_ao::reference::compare(&refs, &summary)
        .into_iter()
        .filter(|c| c.row.label == summary[0].label)
        .collect();
    assert_eq!(cmp.len(), 1, "one reference row: {cmp:?}");
    println!(
        "SPHERE-like closed loop, Gerchberg 2 it: K Strehl {:?} (reference {:.4} ± {:.4})",
        cmp[0].now, cmp[0].row.reference, cmp[0].row.tolerance
    );
    assert!(cmp[0].pass(), "{cmp:?}");
}

/// Every experiment file of the repository parses and validates.
#[test]
fn every_experiment_file_is_valid() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let path = e.path();
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.display().to_string();
        let probe = fourier_ao::figures::REGISTRY
            .iter()
            .find_map(|f| match f.source {
                fourier_ao::figures::Source::Probe(run) if name.ends_with(f.file) => Some(run),
                _ => None,
            });
        if name.ends_with("fig-ops.toml") {
            fourier_ao::bench::OpsSpec::from_toml(&text, &name, false).unwrap();
        } else if let Some(run) = probe {
            // A probe's file has its own fields: its quick run parses and checks them.
            run(&text, &name, true).unwrap_or_else(|e| panic!("{e}"));
        } else {
            Plan::from_toml(&text, &name, false, None).unwrap_or_else(|e| panic!("{e}"));
        }
        n += 1;
    }
    assert!(n >= 11, "{n} experiment files");
}

/// The MVM behind the loop's reconstructor interface (its level is guarded by the fast
/// regression set, case "cl mvm"): it beats the unextended Fourier reconstructor.
#[test]
fn a_dense_mvm_can_replace_the_fourier_reconstructor_in_the_loop() {
    let text = r#"
name = "mvm-loop"
seeds = 2
[telescope]
diameter_m = 4.0

[wfs]
n_lenslets = 20
[loop]
mode = "closed"
warmup_frames = 20
exposure_frames = 40
[outputs]
rerun = false
[[case]]
label = "mvm"
set = { "reconstructor.kind" = "mvm", "reconstructor.window" = 1 }
[[case]]
label = "fourier none"
set = { "reconstructor.extension" = "none", "reconstructor.window" = 0 }
"#;
    let plan = Plan::from_toml(text, "mvm-loop.toml", false, None).unwrap();
    let out = tmpdir("mvm");
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    let s = fourier_ao::results::summarise(&records);
    println!(
        "closed loop 20×20: MVM {:.4}, Fourier without extension {:.4}",
        s[0].long_strehl.mean, s[1].long_strehl.mean
    );
    assert!(
        s[0].long_strehl.mean > s[1].long_strehl.mean,
        "MVM below the unextended Fourier reconstructor"
    );
}

#[test]
fn concurrent_atomic_writes_of_one_file_never_fail() {
    use rayon::prelude::*;
    let dir = tmpdir("atomic");
    let path = dir.join("same.txt");
    let results: Vec<std::io::Result<()>> = (0..64)
        .into_par_iter()
        .map(|k| fourier_ao::io::write_atomic(&path, format!("{k:08}").as_bytes()))
        .collect();
    assert!(results.iter().all(|r| r.is_ok()), "{results:?}");
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.len(), 8, "a write was interleaved: {text:?}");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

/// Names that become file names are identifiers: traversal, empty, absolute, too long and
/// non-ASCII names exit 2 naming the field, and nothing is written anywhere.
#[test]
fn untrusted_names_exit_2_and_write_nothing() {
    let long = "n".repeat(65);
    let names = [
        "../../escape",
        "",
        "/tmp/abs",
        long.as_str(),
        "naïve",
        "a/b",
        "..",
    ];
    for (k, name) in names.iter().enumerate() {
        let dir = tmpdir(&format!("names{k}"));
        let out = dir.join("a").join("b").join("out");
        let file = dir.join("e.toml");
        std::fs::write(&file, format!("name = {name:?}\n[wfs]\nn_lenslets = 8\n")).unwrap();
        let o = bin()
            .args(["run", file.to_str().unwrap(), "--no-rerun", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name:?}: {err}");
        assert!(
            err.contains("`name`") && err.trim().lines().count() == 1,
            "{err}"
        );
        let written: Vec<_> = walk(&dir).into_iter().filter(|p| p != &file).collect();
        assert!(written.is_empty(), "{name:?} wrote {written:?}");
    }
    // A label is free text, but not a path.
    let dir = tmpdir("label");
    let file = dir.join("e.toml");
    std::fs::write(&file, "name = \"x\"\n[[case]]\nlabel = \"../up\"\n").unwrap();
    let o = bin()
        .args(["run", file.to_str().unwrap(), "--no-rerun", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("label"));
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(walk(&p));
            } else {
                v.push(p);
            }
        }
    }
    v
}

/// Sizes are bounded before allocating: a huge lenslet count is refused by its hard limit, a
/// plan whose job would not fit this machine by its memory estimate — exit 2 naming the field,
/// at once (no abort, nothing allocated at that size).
#[test]
fn an_oversized_plan_exits_2_before_allocating() {
    for (text, field, needle) in [
        ("[wfs]\nn_lenslets = 100000\n", "wfs.n_lenslets", "≤ 2048"),
        ("[wfs]\nn_lenslets = 2000\n", "wfs.n_lenslets", "GB"),
        (
            "[loop]\nexposure_frames = 900000\n",
            "loop.exposure_frames",
            "GB",
        ),
        ("[science]\npsf_pad = 1000\n", "science.psf_pad", "1..=8"),
    ] {
        let dir = tmpdir("huge");
        let file = dir.join("e.toml");
        std::fs::write(&file, format!("name = \"huge\"\n{text}")).unwrap();
        let t = std::time::Instant::now();
        let o = bin()
            .args(["run", file.to_str().unwrap(), "--no-rerun", "--out"])
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(field) && err.contains(needle), "{text}: {err}");
        assert!(t.elapsed().as_secs() < 10, "{text}: took {:?}", t.elapsed());
    }
}

/// A temporary file left by a killed writer is removed at the next start and never read as a
/// record; the tables are the same.
#[test]
fn a_stale_temporary_file_is_removed_and_the_tables_are_unchanged() {
    let plan = Plan::from_toml(SMALL, "small.toml", false, Some(1)).unwrap();
    let out = tmpdir("stale");
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    write_experiment_tables(&plan, &records, &out).unwrap();
    let before = std::fs::read(out.join("tables/small_summary.csv")).unwrap();
    let cache = out.join("cache/small");
    // pid 4194304 is above Linux's pid_max limit: no live process writes it.
    let stale = cache.join(".0123456789abcdef.json.4194304.0.tmp");
    std::fs::write(&stale, b"{ half a record").unwrap();
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    write_experiment_tables(&plan, &records, &out).unwrap();
    assert!(!stale.exists(), "stale temporary file kept");
    assert_eq!(
        std::fs::read(out.join("tables/small_summary.csv")).unwrap(),
        before,
        "tables moved"
    );
}

/// `experiments/ext-budget.toml` on a small telescope (12×12 lenslets, the quick schedule) with
/// `extra` tables appended, run; its budgets.
fn small_budget(extra: &str, name: &str) -> Vec<fourier_ao::figures::budget::CaseBudget> {
    let fig = fourier_ao::figures::find("ext-budget").unwrap();
    let text = format!(
        "{}\n[telescope]\ndiameter_m = 2.4\n[wfs]\nn_lenslets = 12\n{extra}",
        fig.text
    );
    let plan = Plan::from_toml(&text, fig.file, true, None).unwrap();
    let out = tmpdir(name);
    let records = run_plan(&plan, &opts(&out, 2, false)).unwrap();
    let summary = fourier_ao::results::summarise(&records);
    let r = fourier_ao::results::ExperimentResult {
        plan,
        records,
        summary,
    };
    fourier_ao::figures::budget::budgets(&r)
}

/// The error budget's switches: on a loop without noise (and so without a noise difference
/// between the sensors) and without wind, the noise, non-linearity and frozen terms are exactly
/// zero (the runs are the same, on common random numbers) and the budget closes up to its delay
/// term exactly; with noise and wind on, the noise and delay terms are positive (for the loops
/// that converge).
#[test]
fn each_budget_switch_off_makes_its_term_zero() {
    let off = small_budget(
        "noise = false\nkind = \"geometric\"\n[atmosphere]\nwind_scale = 0.0\n",
        "budget-off",
    );
    assert_eq!(off.len(), 6);
    for c in &off {
        for k in [3, 5] {
            assert_eq!(c.terms[k].mean, 0.0, "{}: term {k}", c.reconstructor);
        }
        assert_eq!(c.frozen.mean, 0.0, "{}: frozen", c.reconstructor);
        // The floor run is then the controllable-band run, so Σ − full is the delay term alone.
        let d = c.closure.mean - c.terms[4].mean;
        assert!(d.abs() < 1e-12 * c.full.mean, "{}: {d:e}", c.reconstructor);
        assert!(c.terms[0].mean > 0.0 && c.terms[2].mean >= 0.0);
    }
    let on = small_budget("", "budget-on");
    // Without extension the loop does not converge in some seeds (its health), so its differences are noise.
    for c in on.iter().filter(|c| c.reconstructor != "none + periodic") {
        println!(
            "{}: full {:.4}, terms {:?}, closure {:+.4}",
            c.reconstructor,
            c.full.mean,
            c.terms.map(|t| (t.mean * 1e4).round() / 1e4),
            c.closure.mean
        );
        assert!(c.terms[5].mean > 0.0, "{}: noise", c.reconstructor);
        assert!(c.terms[4].mean > 0.0, "{}: temporal", c.reconstructor);
    }
}

#[test]
fn the_readme_s_experiment_examples_are_valid_plans() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let blocks: Vec<&str> = readme
        .split("```toml\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect();
    assert!(!blocks.is_empty());
    for (k, text) in blocks.iter().enumerate() {
        if !text.contains("name = ") {
            continue; // a fragment, not a whole file
        }
        if let Err(e) = fourier_ao::experiment::Plan::from_toml(text, "README.md", false, None) {
            panic!("README example {k}: {e}\n{text}");
        }
    }
}

/// `reproduce <id>` rewrites that figure's section of an existing figures README in place, as
/// `reproduce all` writes it, and keeps every other part.
#[test]
fn reproduce_one_figure_refreshes_its_readme_section() {
    let committed = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("paper_figures/README.md"),
    )
    .unwrap();
    let body = "See [table1.md](table1.md).";
    assert_eq!(committed.matches(body).count(), 1, "table1's section");
    let dir = tmpdir("refresh");
    let figs = dir.join("figs");
    std::fs::create_dir_all(&figs).unwrap();
    std::fs::write(
        figs.join("README.md"),
        committed.replace(body, "a stale section"),
    )
    .unwrap();
    let o = bin()
        .args(["reproduce", "table1", "--no-rerun", "--out"])
        .arg(dir.join("out"))
        .arg("--figures")
        .arg(&figs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refreshed = std::fs::read_to_string(figs.join("README.md")).unwrap();
    assert!(
        refreshed == committed,
        "the README differs from its committed copy"
    );
}
