//! The deformable mirror (issue 12, first part): the reference's unit-test numbers
//! (`pupils-and-dm.md` §3, §5) — influence function, transfer at DC and waffle, valid-actuator
//! counts by the corner and radius rules — the surface's adjoint, and the least-squares fitting
//! error on von Kármán phase against `a_F (d/r0)^{5/3}`.

use fourier_ao::atmosphere::PhaseScreen;
use fourier_ao::correct::dm::{
    Dm, DmFit, ValidActuators, fitting_residual_variance, influence, sigma_over_pitch, transfer,
};
use fourier_ao::optics::PupilShape;
use fourier_ao::wfs::LensletGeometry;
use ndarray::{Array2, s};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn lenslets(shape: &PupilShape) -> (Array2<f64>, LensletGeometry) {
    let t = shape.transmission(240, 8.0);
    let g = LensletGeometry::new(&t, 40, 0.5).unwrap();
    (t, g)
}

#[test]
fn influence_and_transfer_match_the_reference() {
    assert_eq!(influence(1.0, 0.35), 0.35);
    assert!((influence(2f64.sqrt(), 0.35) - 0.35 * 0.35).abs() < 1e-15);
    assert!((sigma_over_pitch(0.35) - 0.690).abs() < 5e-4);
    // Hd(0) and Hd(waffle) of the reference's table.
    for (c, dc, waffle) in [
        (0.15, 1.693, 0.491),
        (0.20, 1.969, 0.364),
        (0.35, 2.993, 0.1088),
        (0.40, 3.429, 0.0628),
        (0.50, 4.532, 0.0147),
    ] {
        let (h0, hw) = (transfer(0.0, 0.0, c), transfer(0.5, 0.5, c));
        assert!((h0 - dc).abs() < 1e-3, "c = {c}: Hd(0) {h0}");
        assert!((hw / waffle - 1.0).abs() < 5e-3, "c = {c}: Hd(waffle) {hw}");
    }
}

#[test]
fn valid_actuator_counts_match_the_reference() {
    let count = |shape: &PupilShape, rule| {
        let (_, g) = lenslets(shape);
        Dm::fried(&g.valid, 6, 0.2, 0.35, rule).unwrap().n_valid()
    };
    let circle = PupilShape::Circle { obstruction: 0.0 };
    let vlt = PupilShape::Vlt {
        spider_width_m: 0.04,
        rotation_deg: 0.0,
        supersample: 16,
    };
    assert_eq!(count(&circle, ValidActuators::Corners), 1345);
    assert_eq!(count(&vlt, ValidActuators::Corners), 1328);
    assert_eq!(
        count(&circle, ValidActuators::Radius { obstruction: 0.0 }),
        1353
    );
    assert_eq!(
        count(&circle, ValidActuators::Radius { obstruction: 0.14 }),
        1332
    );
    // The radius rule takes the obstruction of the pupil it is given (the VLT's 1.116 m of 8 m).
    let eps = vlt.obstruction_fraction(8.0);
    assert!((eps - 0.1395).abs() < 1e-12, "{eps}");
    assert_eq!(
        count(&vlt, ValidActuators::Radius { obstruction: eps }),
        1332
    );
    // A bad coupling is an error naming it.
    let (_, g) = lenslets(&circle);
    for c in [0.0, 1.0, -0.2, f64::NAN] {
        let e = Dm::fried(&g.valid, 6, 0.2, c, ValidActuators::Corners).unwrap_err();
        assert_eq!(e.field, "coupling");
    }
}

#[test]
fn the_surface_is_linear_with_its_adjoint_and_a_fit_recovers_its_commands() {
    let (t, g) = lenslets(&PupilShape::Circle { obstruction: 0.0 });
    let dm = Dm::fried(&g.valid, 6, 0.2, 0.35, ValidActuators::Corners).unwrap();
    let mut scratch = dm.make_scratch();
    let a = Array2::from_shape_fn((41, 41), |(k, l)| {
        if dm.valid[[k, l]] {
            ((k * 7 + l * 3) % 11) as f64 * 1e-8 - 5e-8
        } else {
            0.0
        }
    });
    let mut opd = Array2::zeros((240, 240));
    dm.opd_m(a.view(), &mut scratch, &mut opd);
    // One actuator alone: the surface peaks at 1 near it and is c one pitch away.
    let mut one = Array2::zeros((41, 41));
    one[[20, 20]] = 1.0;
    let mut s1 = Array2::zeros((240, 240));
    dm.opd_m(one.view(), &mut scratch, &mut s1);
    let at = |x: f64, y: f64| influence(x.hypot(y), 0.35);
    assert!((s1[[120, 120]] - at(1.0 / 12.0, 1.0 / 12.0)).abs() < 1e-12);
    assert!((s1[[120, 126]] - at(13.0 / 12.0, 1.0 / 12.0)).abs() < 1e-12);
    // ⟨A a, v⟩ = ⟨a, Aᵀ v⟩.
    let v = Array2::from_shape_fn((240, 240), |(i, j)| ((i * 13 + j * 5) % 17) as f64 - 8.0);
    let mut atv = Array2::zeros((41, 41));
    dm.adjoint(&v, &mut scratch, &mut atv);
    let lhs = (&opd * &v).sum();
    let rhs = (&a * &atv).sum();
    assert!(
        (lhs - rhs).abs() < 1e-9 * lhs.abs().max(1e-20),
        "{lhs} vs {rhs}"
    );
    // The least-squares fit of the mirror's own surface returns its commands.
    let fit = DmFit::new(&dm, &t, 1e-9).unwrap();
    assert_eq!(fit.n_actuators(), 1345);
    let back = fit.fit(&dm, &opd, &mut scratch);
    let err = (&back - &a).mapv(f64::abs).fold(0.0f64, |m, v| m.max(*v));
    assert!(err < 1e-3 * 5e-8, "max command error {err}");
}

#[test]
fn the_least_squares_fitting_error_is_the_reference_a_f() {
    // 8 m, 40 × 40 (d = 0.2 m), 6 px per lenslet, von Kármán r0 = 0.15 m, L0 = 30 m; the pupil
    // is the centre of a screen four times larger (low orders included).
    let (t, g) = lenslets(&PupilShape::Circle { obstruction: 0.0 });
    let (d, r0) = (0.2, 0.15);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut per_c = Vec::new();
    for c in [0.35] {
        let dm = Dm::fried(
            &g.valid,
            6,
            d,
            c,
            ValidActuators::Radius { obstruction: 0.0 },
        )
        .unwrap();
        let fit = DmFit::new(&dm, &t, 1e-6).unwrap();
        let mut var = Vec::new();
        for _ in 0..6 {
            let screen = PhaseScreen::von_karman(960, 8.0 / 240.0, r0, 30.0, false, &mut rng);
            let phase = screen.phase_rad.slice(s![360..600, 360..600]).to_owned();
            var.push(fitting_residual_variance(&dm, &fit, &t, &phase));
        }
        let a_f = var.iter().sum::<f64>() / var.len() as f64 / (d / r0).powf(5.0 / 3.0);
        per_c.push((c, a_f));
    }
    let (_, a_f) = per_c[0];
    // Reference: 0.233 on a 480-px pupil; this 240-px grid lacks the content above 15 m⁻¹
    // (≈ 5 % of the fitting error by the f^{-11/3} tail).
    assert!((a_f / 0.233 - 1.0).abs() < 0.10, "a_F = {a_f:.4}");
}

#[test]
fn a_closed_loop_on_the_dm_converges_near_the_ideal_corrector_with_each_projection() {
    // 20 × 20 lenslets of 0.4 m, Gerchberg 2 it, diffractive SH with noise, 2 seeds: the ideal
    // (no-DM) corrector against the DM (c = 0.35, corner rule) on the same draws. The DM adds its
    // fitting error over the band-limited correction (reference §3.5: 0.249 − 0.227 of
    // (d/r0)^{5/3}, ≈ 0.6 K-Strehl point here) but also smooths the reconstruction's errors near
    // the band edge (paper §4.1: "the DM will provide some additional correction at these high
    // frequencies"); measured here, the DM loop is the better by ~1.4 points. The test asks that
    // it converge (a wrong sign or scale diverges) within 3 points of the ideal loop.
    const TOML: &str = r#"
name = "dm-loop"
seeds = 2
[wfs]
n_lenslets = 20
[reconstructor]
window = 3
periodic = true
extension = { method = "gerchberg", iterations = 2 }
[loop]
mode = "closed"
warmup_frames = 30
exposure_frames = 40
[outputs]
rerun = false
[[case]]
label = "ideal"
[[case]]
label = "dm"
set = { "corrector" = { kind = "dm", coupling = 0.35 } }
[[case]]
label = "dm deconvolution"
set = { "corrector" = { kind = "dm", coupling = 0.35, projection = "deconvolution" } }
[[case]]
label = "dm fourier least squares"
set = { "corrector" = { kind = "dm", coupling = 0.35, projection = "fourier-least-squares" } }
[[case]]
label = "dm calibrated mvm"
set = { "corrector" = { kind = "dm", coupling = 0.35, projection = "calibrated-mvm" } }
"#;
    let records = crate::common::run_plan_text("dm-loop.toml", TOML, 2);
    let mean = |case: &str| {
        let v: Vec<f64> = records
            .iter()
            .filter(|r| r.case == case)
            .map(|r| r.output.long_strehl)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let ideal = mean("ideal");
    assert!(ideal > 0.8, "ideal {ideal}");
    // The three projections of the reference's §3.5, (d), (b), (c), and the calibrated MVM
    // (push–pull on the noise-free diffractive SH, σ > σ_max/30).
    for case in [
        "dm",
        "dm deconvolution",
        "dm fourier least squares",
        "dm calibrated mvm",
    ] {
        let dm = mean(case);
        assert!(
            (dm - ideal).abs() < 0.03,
            "{case}: {dm} against ideal {ideal}"
        );
    }
    // A coupling outside (0, 1) is a configuration error naming the field.
    let bad = TOML.replace("coupling = 0.35", "coupling = 1.5");
    let e = fourier_ao::experiment::Plan::from_toml(&bad, "dm-loop.toml", false, None).unwrap_err();
    assert!(e.to_string().contains("corrector.coupling"), "{e}");
}
