//! The pyramid in an experiment file's closed loop: the loop closes, optical-gain compensation
//! from the modulation camera, bad options.

/// A 20 × 20 pyramid closed loop of the experiment file (magnitude 8, R = 3, Gerchberg 2).
pub const PYRAMID_LOOP: &str = r#"
name = "pyramid-loop"
seeds = 1
stream = "closed-loop"
[wfs]
kind = "pyramid"
n_lenslets = 20
pixels_per_lenslet = 4
[wfs.pyramid]
modulation_lambda_over_d = 3.0
[source]
magnitude = 8.0
[loop]
mode = "closed"
gain = 0.5
delay_frames = 1
warmup_frames = 100
exposure_frames = 50
[reconstructor]
extension = { method = "gerchberg", iterations = 2 }
window = 3
periodic = true
[outputs]
rerun = false
"#;

#[test]
fn optical_gain_compensation_reports_the_residuals_gains_and_changes_the_loop() {
    // pyramid.md §4: around the closed-loop residual the pyramid's response is below the
    // calibration's, least at low ν, where it is above e^(−σ²) (halo light adds to the normaliser
    // but gives no signal; this 20 × 20 loop's residual is large, σ² ≈ 2 rad²), and it rises
    // toward 1 at high ν.
    let plain = crate::common::run_plan_text("pyramid-loop.toml", PYRAMID_LOOP, 1);
    let text = PYRAMID_LOOP.replace(
        "modulation_lambda_over_d = 3.0",
        "modulation_lambda_over_d = 3.0\noptical_gains = \"modulation-camera\"\nog_camera_every_frames = 2\nog_update_every_frames = 20",
    );
    let og = crate::common::run_plan_text("pyramid-og.toml", &text, 1);
    let (p, o) = (&plain[0].output, &og[0].output);
    assert!(p.optical_gains.is_empty());
    let gains: Vec<f64> = o.optical_gains.iter().skip(1).map(|g| g.1).collect();
    eprintln!(
        "OG along ν_x {:?}, e^(−σ²) {:.3}",
        o.optical_gains,
        (-o.residual_var_wfs_rad2).exp()
    );
    let marechal = (-o.residual_var_wfs_rad2).exp();
    assert!(
        gains[0] > marechal,
        "low-ν OG {} against e^(−σ²) {marechal}",
        gains[0]
    );
    assert!(gains.iter().all(|&g| g < 1.0) && gains[gains.len() - 1] > gains[0]);
    assert!(o.long_strehl > 0.8 && o.long_strehl != p.long_strehl);
}

#[test]
fn wfs_kind_pyramid_closes_the_loop_of_an_experiment_file() {
    let records = crate::common::run_plan_text("pyramid-loop.toml", PYRAMID_LOOP, 1);
    let o = &records[0].output;
    // The uncorrected first frame has no K Strehl to speak of; the loop brings it above 0.8.
    assert!(o.strehl[0] < 0.1, "first frame {}", o.strehl[0]);
    assert!(o.long_strehl > 0.8, "K Strehl {}", o.long_strehl);
}

#[test]
fn bad_pyramid_options_are_one_line_errors_naming_the_field() {
    let dir = crate::common::fresh_tmpdir("pyramid", "bad");
    for (from, to, field) in [
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 45.0",
            "wfs.pyramid.modulation_lambda_over_d",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\nseparation_px = 3",
            "wfs.pyramid.separation_px",
        ),
        (
            "pixels_per_lenslet = 4",
            "pixels_per_lenslet = 5",
            "wfs.pixels_per_lenslet",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\nmodulation_points = 0",
            "wfs.pyramid.modulation_points",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\noptical_gains = \"modulation-camera\"\nog_camera_every_frames = 0",
            "wfs.pyramid.og_camera_every_frames",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\noptical_gains = \"modulation-camera\"\nog_update_every_frames = 2",
            "wfs.pyramid.og_update_every_frames",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\noptical_gains = \"modulation-camera\"\n[corrector]\nkind = \"dm\"\nprojection = \"calibrated-mvm\"",
            "wfs.pyramid.optical_gains",
        ),
        (
            "modulation_lambda_over_d = 3.0",
            "modulation_lambda_over_d = 3.0\nprecision = \"f16\"",
            "precision",
        ),
    ] {
        let text = PYRAMID_LOOP.replace(from, to);
        let (code, err) = crate::common::run_experiment_text(&dir, "bad.toml", &text);
        assert_eq!(code, Some(2), "{field}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains(field) && err.contains("bad.toml"),
            "{field}: {err}"
        );
    }
}
