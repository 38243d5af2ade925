//! Control in the Fourier domain through an experiment file: the per-mode integrator equals the
//! paper's, OFC's gains, PFC's identified layers, and bad controller settings.

/// A 20 × 20 geometric-SH closed loop on one frozen layer at 15 m/s towards 30°, magnitude 10.
pub const CONTROL_LOOP: &str = r#"
name = "control-loop"
seeds = 1
stream = "control-loop"
[wfs]
kind = "geometric-noisy"
n_lenslets = 20
pixels_per_lenslet = 4
[source]
magnitude = 10.0
[atmosphere]
layers = [{ fraction = 1.0, altitude_m = 0.0, wind_speed_m_per_s = 15.0, wind_direction_deg = 30.0 }]
[reconstructor]
extension = { method = "gerchberg", iterations = 2 }
window = 3
periodic = true
[loop]
mode = "closed"
gain = 0.4
delay_frames = 2
warmup_frames = 2100
exposure_frames = 300
[controller]
kind = "integrator"
telemetry_frames = 2048
update_every_frames = 256
[outputs]
rerun = false
"#;

fn with(kind: &str, extra: &[(&str, &str)]) -> String {
    let mut t = CONTROL_LOOP.replace("kind = \"integrator\"", &format!("kind = \"{kind}\""));
    for (from, to) in extra {
        assert!(t.contains(from), "{from}");
        t = t.replacen(from, to, 1);
    }
    t
}

#[test]
fn the_fourier_integrator_is_the_papers_integrator() {
    for delay in ["1", "2"] {
        let d = [
            ("delay_frames = 2", &*format!("delay_frames = {delay}")),
            ("warmup_frames = 2100", "warmup_frames = 60"),
        ];
        let paper = crate::common::run_plan_text("ctl-int.toml", &with("integrator", &d), 1);
        let fourier = crate::common::run_plan_text("ctl-leaky.toml", &with("leaky", &d), 1);
        let (a, b) = (&paper[0].output, &fourier[0].output);
        assert!(a.control.is_none() && b.control.is_some());
        let worst = a
            .residual_rms_nm
            .iter()
            .zip(&b.residual_rms_nm)
            .map(|(x, y)| (x - y).abs() / x)
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "delay {delay}: residual rms differs by {worst:e} (relative)"
        );
    }
}

#[test]
fn ofc_sets_a_symmetric_gain_per_mode_that_falls_with_the_light() {
    let bright = crate::common::run_plan_text(
        "ctl-ofc8.toml",
        &with("ofc", &[("magnitude = 10.0", "magnitude = 8.0")]),
        1,
    );
    let faint = crate::common::run_plan_text(
        "ctl-ofc14.toml",
        &with("ofc", &[("magnitude = 10.0", "magnitude = 14.0")]),
        1,
    );
    let mean_gain = |r: &fourier_ao::experiment::JobRecord| {
        let c = r.output.control.as_ref().expect("a Fourier controller");
        let n = c.grid_n;
        assert_eq!(c.estimates, 2);
        assert_eq!(c.gain_map[0], 0.0, "piston");
        for ky in 0..n {
            for kx in 0..n {
                let (g, h) = (
                    c.gain_map[ky * n + kx],
                    c.gain_map[((n - ky) % n) * n + (n - kx) % n],
                );
                // the Nyquist lines are their own modes (one-sided in the pupil interpolation)
                if kx != n / 2 && ky != n / 2 {
                    assert_eq!(g, h, "±k at ({kx}, {ky})");
                }
                assert!(
                    (0.0..=0.9 + 1e-12).contains(&g),
                    "gain {g} beyond 0.9 of the limit 1"
                );
            }
        }
        c.gain_map.iter().sum::<f64>() / (n * n) as f64
    };
    let (gb, gf) = (mean_gain(&bright[0]), mean_gain(&faint[0]));
    eprintln!("mean OFC gain: magnitude 8 {gb:.3}, magnitude 14 {gf:.3}");
    assert!(gf < 0.8 * gb, "faint {gf} vs bright {gb}");
}

#[test]
fn pfc_recovers_a_frozen_layers_velocity_and_sign() {
    let r = crate::common::run_plan_text(
        "ctl-pfc.toml",
        &with("pfc", &[("magnitude = 10.0", "magnitude = 8.0")]),
        1,
    );
    let c = r[0].output.control.as_ref().expect("a Fourier controller");
    let v = (
        15.0 * 30f64.to_radians().cos(),
        15.0 * 30f64.to_radians().sin(),
    );
    eprintln!(
        "layers {:?}, predicted modes {}",
        c.layers, c.predicted_modes
    );
    let (vx, vy, likelihood) = c.layers[0];
    assert!(
        (vx - v.0).abs() <= 0.5 && (vy - v.1).abs() <= 0.5,
        "({vx:.2}, {vy:.2}) m/s against ({:.2}, {:.2})",
        v.0,
        v.1
    );
    assert!(likelihood > 0.5 && c.predicted_modes > 0);
    // the leftover peaks near f = 0 (the slow part, the noise) score alike at ±v: no second layer
    assert_eq!(c.layers.len(), 1, "layers {:?}", c.layers);
}

#[test]
fn pfc_recovers_bonds_three_layers() {
    // algorithms.md §10.2: 0.7 at 5 m/s towards 0°, 0.25 at 10 m/s towards 45°, 0.05 at 20 m/s
    // towards 180° (the atmosphere's default); the last one's peaks match in about 30 % of the
    // modes, and almost none at its opposite velocity.
    let text = with("pfc", &[("magnitude = 10.0", "magnitude = 8.0")]).replace(
        "layers = [{ fraction = 1.0, altitude_m = 0.0, wind_speed_m_per_s = 15.0, wind_direction_deg = 30.0 }]\n",
        "",
    );
    let r = crate::common::run_plan_text("ctl-bond.toml", &text, 1);
    let c = r[0].output.control.as_ref().expect("a Fourier controller");
    eprintln!("layers {:?}", c.layers);
    let d45 = 10.0 * std::f64::consts::FRAC_1_SQRT_2;
    assert_eq!(c.layers.len(), 3, "layers {:?}", c.layers);
    for (vx, vy) in [(5.0, 0.0), (d45, d45), (-20.0, 0.0)] {
        assert!(
            c.layers
                .iter()
                .any(|l| (l.0 - vx).abs() <= 0.5 && (l.1 - vy).abs() <= 0.5),
            "({vx:.2}, {vy:.2}) m/s not among {:?}",
            c.layers
        );
    }
}

#[test]
fn bad_controller_settings_are_one_line_errors_naming_the_field() {
    let dir = crate::common::fresh_tmpdir("control", "bad");
    for (kind, from, to, field) in [
        ("ofc", "gain = 0.4", "gain = 1.2", "loop.gain"),
        (
            "pfc",
            "delay_frames = 2",
            "delay_frames = 4",
            "loop.delay_frames",
        ),
        (
            "ofc",
            "delay_frames = 2",
            "delay_frames = 0",
            "loop.delay_frames",
        ),
        (
            "pfc",
            "update_every_frames = 256",
            "update_every_frames = 256\nlayers = 0",
            "controller.layers",
        ),
        (
            "ofc",
            "update_every_frames = 256",
            "update_every_frames = 256\nmax_gain = 1.5",
            "controller.max_gain",
        ),
        (
            "leaky",
            "update_every_frames = 256",
            "update_every_frames = 256\nleak = 1.5",
            "controller.leak",
        ),
        (
            "ofc",
            "[source]",
            "[corrector]\nkind = \"dm\"\nprojection = \"calibrated-mvm\"\n[source]",
            "controller.kind",
        ),
        (
            "ofc",
            "mode = \"closed\"",
            "mode = \"open\"",
            "controller.kind",
        ),
        (
            "pfc",
            "update_every_frames = 256",
            "update_every_frames = 256\ngiven_layers = [[nan, 1.0]]",
            "controller.given_layers",
        ),
        (
            "pfc",
            "[reconstructor]",
            "boiling_fraction = 1.5\n[reconstructor]",
            "atmosphere.boiling_fraction",
        ),
        (
            "pfc",
            "[reconstructor]",
            "boiling_fraction = 0.5\nboiling_time_s = 0.0\n[reconstructor]",
            "atmosphere.boiling_time_s",
        ),
        (
            "pfc",
            "wind_direction_deg = 30.0 }",
            "wind_direction_deg = 30.0, wind_change = { at_s = -1.0, wind_speed_m_per_s = 5.0, wind_direction_deg = 0.0 } }",
            "atmosphere.layers.wind_change",
        ),
        (
            "ofc",
            "[loop]",
            "[science]\ncoronagraph = \"perfect\"\n[loop]",
            "science.coronagraph",
        ),
    ] {
        let (code, err) =
            crate::common::run_experiment_text(&dir, "bad.toml", &with(kind, &[(from, to)]));
        assert_eq!(code, Some(2), "{field}: {err}");
        let line = err.trim();
        assert!(
            !line.contains('\n') && line.contains(field),
            "{field}: {line}"
        );
    }
}

#[test]
fn pfc_beats_the_integrator_and_its_open_loop_form_on_an_oblique_layer() {
    // An oblique wind (45°) puts the servo lag on the diagonal frequencies, where the
    // reconstruct-and-apply path errs most: the predictors' closed-loop form must hold there (on
    // either telemetry), and a reversed layer must cost more than the true one.
    let oblique = |kind: &str, extra: &[(&str, &str)]| {
        let mut e = vec![
            ("magnitude = 10.0", "magnitude = 8.0"),
            ("wind_direction_deg = 30.0", "wind_direction_deg = 45.0"),
        ];
        e.extend_from_slice(extra);
        let r =
            crate::common::run_plan_text(&format!("ctl-oblique-{kind}.toml"), &with(kind, &e), 1);
        r[0].output.residual_var_wfs_rad2
    };
    let v = 15.0 * std::f64::consts::FRAC_1_SQRT_2;
    let given = |sign: f64| {
        format!(
            "update_every_frames = 256\ngiven_layers = [[{}, {}]]\nreplay_guard = false",
            sign * v,
            sign * v
        )
    };
    let at = "update_every_frames = 256";
    let integrator = oblique("integrator", &[]);
    let pfc = oblique("pfc", &[]);
    let open = oblique(
        "pfc",
        &[(at, "update_every_frames = 256\nopen_loop_prediction = true")],
    );
    // the telemetry as a real-time computer records it: e + u(t − d) on the spectrum
    let spectrum = oblique(
        "pfc",
        &[(at, "update_every_frames = 256\nspectrum_telemetry = true")],
    );
    let (right, reversed) = (given(1.0), given(-1.0));
    let truth = oblique("pfc", &[(at, right.as_str())]);
    let wrong = oblique("pfc", &[(at, reversed.as_str())]);
    eprintln!(
        "residual variance [rad²]: integrator {integrator:.4}, pfc {pfc:.4}, open-loop form {open:.4}, spectrum telemetry {spectrum:.4}, given {truth:.4}, reversed {wrong:.4}"
    );
    assert!(
        spectrum < integrator,
        "pfc on spectrum telemetry {spectrum} against the integrator's {integrator}"
    );
    assert!(
        pfc < integrator,
        "pfc {pfc} against the integrator's {integrator}"
    );
    assert!(
        pfc < open,
        "the closed-loop form {pfc} against the open-loop form {open}"
    );
    assert!(
        truth < wrong,
        "the true layer {truth} against the reversed one {wrong}"
    );
}
