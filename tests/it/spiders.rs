//! The calibrated MVM on thin binary spiders (ext-dm-pupils): a 10 nm push–pull linearises the
//! thresholded centre of gravity of the lenslets a 1-pixel spider cuts where no loop runs, and the
//! VLT UT3 loop loses K Strehl that a 50 nm stroke keeps; the configuration is advised against
//! before it runs; `fourier-ao pupil` writes the mask a case runs on, for a peer simulator.

use fourier_ao::experiment::Plan;
use fourier_ao::experiment::resolve::pupil_transmission;
use fourier_ao::health::advice;

const PUPILS: &str = include_str!("../../experiments/ext-dm-pupils.toml");

/// ext-dm-pupils' VLT UT3 loop (binary mask, 1.2-pixel spiders, 1 % threshold), one seed, short.
fn vlt_loop(stroke_m: f64) -> String {
    format!(
        r#"
name = "thin-spiders"
seeds = 1
stream = "dm-peer"
[telescope]
diameter_m = 8.0
pupil = {{ shape = "vlt", supersample = 1 }}
[wfs]
kind = "diffractive"
n_lenslets = 40
pixels_per_lenslet = 6
band = "V"
detector_pixels = 6
pixel_scale_lambda_over_d = 1.0
threshold_relative = 0.01
noise = false
[atmosphere]
r0_m = 0.15
r0_wavelength_m = 0.5e-6
outer_scale_m = 30.0
layers = [{{ fraction = 1.0, altitude_m = 0.0, wind_speed_m_per_s = 10.0, wind_direction_deg = 0.0 }}]
[corrector]
kind = "dm"
coupling = 0.35
valid = "radius"
projection = "calibrated-mvm"
stroke_m = {stroke_m:e}
[loop]
mode = "closed"
gain = 0.4
delay_frames = 1
warmup_frames = 150
exposure_frames = 100
[outputs]
rerun = false
"#
    )
}

#[test]
fn a_50_nm_stroke_keeps_the_k_strehl_a_10_nm_one_loses_on_thin_binary_spiders() {
    let strehl = |stroke: f64| {
        let name = format!("thin-spiders-{stroke:e}.toml");
        let r = crate::common::run_plan_text(&name, &vlt_loop(stroke), 2);
        (r[0].output.long_strehl, r[0].output.petal_rms_nm.clone())
    };
    let (small, petal_small) = strehl(1e-8);
    let (large, petal_large) = strehl(5e-8);
    let last = |v: &Vec<f64>| v.last().copied().unwrap_or(f64::NAN);
    eprintln!(
        "K Strehl 10 nm {small:.4}, 50 nm {large:.4}; last petal rms {:.0} / {:.0} nm",
        last(&petal_small),
        last(&petal_large)
    );
    // ext-dm-pupils, 10 seeds and 500 frames: 93.9 % against 96.1 %; seed 0 here, shorter.
    assert!(
        large - small > 0.005,
        "10 nm {small:.4}, 50 nm {large:.4}: the stroke should decide"
    );
}

#[test]
fn a_small_stroke_on_thin_binary_spiders_is_advised_against_before_the_run() {
    let plan = Plan::from_toml(PUPILS, "experiments/ext-dm-pupils.toml", false, None).unwrap();
    let a = advice(&plan);
    let thin: Vec<&String> = a.iter().filter(|m| m.contains("stroke_m")).collect();
    assert_eq!(thin.len(), 1, "{a:?}");
    // Only the 10 nm VLT UT3 MVM on the binary 40 mm spiders, thresholded: not the 50 nm one,
    // not without the threshold, not with 80 mm spiders, the grey pupil, the geometric SH,
    // ELT-mini's 2.4-pixel spiders or the Fourier reconstructor.
    let named = thin[0].split(": ").nth(1).unwrap();
    assert!(named.starts_with("vlt | calibrated MVM "), "{named}");
    assert!(!named.contains(", "), "one point only: {named}");
    assert!(thin[0].contains("1.2 pixels"), "{}", thin[0]);
}

#[test]
fn pupil_writes_the_mask_a_case_runs_on_and_names_an_unknown_case() {
    let dir = crate::common::fresh_tmpdir("pupil", "vlt");
    let out = dir.join("vlt.npy");
    let run = |case: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
            .args(["pupil", "experiments/ext-dm-pupils.toml"])
            .arg(&out)
            .args(["--case", case])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let o = run("vlt | calibrated MVM");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("obstruction fraction 0.1395"));
    let plan = Plan::from_toml(PUPILS, "ext-dm-pupils.toml", false, None).unwrap();
    let p = plan
        .points
        .iter()
        .find(|p| p.case == "vlt | calibrated MVM")
        .unwrap();
    let want = pupil_transmission(&p.config.telescope, p.resolved.pupil_px);
    assert_eq!(crate::common::read_npy(&out), want);
    assert!(want.iter().all(|&t| t == 0.0 || t == 1.0), "binary");

    let o = run("no such case");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("ext-dm-pupils.toml") && err.contains("no such case"),
        "{err}"
    );
    // The mask written before is intact.
    assert_eq!(crate::common::read_npy(&out), want);
}
