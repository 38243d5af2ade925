//! The calibrated MVM (issue 12): the push–pull interaction matrix of the geometric SH against
//! the analytic slopes of the Gaussian influence functions, the truncated SVD, the loop with a DM
//! against the ideal corrector in the low-frequency limit, and the disk cache of the interaction
//! matrix (a corrupt or wrong-shaped file is recomputed, never used).

use fourier_ao::atmosphere::Turbulence;
use fourier_ao::control::{
    Controller, Lane, LoopMode, LoopParams, NoObserver, Products, SciencePath, run,
};
use fourier_ao::correct::calibration::{CommandMatrix, InteractionMatrix, SvdTruncation};
use fourier_ao::correct::dm::{Dm, DmCorrector, DmProjection, ValidActuators, influence};
use fourier_ao::correct::{Corrector, IdealCorrector};
use fourier_ao::metrics::PsdEstimator;
use fourier_ao::optics::circular_pupil;
use fourier_ao::reconstruct::{
    FourierConfig, FourierReconstructor, FourierStage, ReconGrid, ShackHartmannModel,
};
use fourier_ao::wfs::{GeometricSh, LensletGeometry, WaveFrontSensor};
use ndarray::Array2;
use rand::SeedableRng;
use std::f64::consts::PI;
use std::sync::Arc;

const WFS_M: f64 = 0.55e-6;

fn setup(nl: usize, p: usize) -> (Array2<f64>, LensletGeometry, Dm) {
    let pupil = circular_pupil(nl * p, 0.0);
    let g = LensletGeometry::new(&pupil, nl, 0.5).unwrap();
    let dm = Dm::fried(&g.valid, p, 0.4, 0.35, ValidActuators::Corners).unwrap();
    (pupil, g, dm)
}

/// The push–pull interaction matrix (stroke 10 nm) of [`setup`]'s DM on the noise-free
/// geometric SH, with the pupil and the DM.
fn geometric_interaction(nl: usize, p: usize) -> (Array2<f64>, Dm, InteractionMatrix) {
    let (pupil, g, dm) = setup(nl, p);
    let mut sh = GeometricSh::new(&pupil, &g, WFS_M, 0.0);
    let im = InteractionMatrix::push_pull(&mut sh, &dm, 1e-8).unwrap();
    (pupil, dm, im)
}

#[test]
fn push_pull_of_the_geometric_sh_is_the_analytic_interaction_matrix() {
    let (nl, p) = (10, 6);
    let (pupil, dm, im) = geometric_interaction(nl, p);
    let ns = im.lenslets.len();
    assert_eq!(im.matrix.nrows(), 2 * ns);
    assert_eq!(im.matrix.ncols(), dm.n_valid());
    // Analytic: a fully lit lenslet's geometric slope is the mean over its p lines of the phase
    // difference between its last and first pixel, times p/(p − 1); the influence function
    // c^{(r/d)²} at pixel centres ((i + ½)/p pitches), radians per metre at the WFS wavelength.
    let k = 2.0 * PI / WFS_M;
    let ifn = |y: f64, x: f64, a: usize| {
        let (ka, la) = ((a / dm.n_side) as f64, (a % dm.n_side) as f64);
        influence(((y - ka).powi(2) + (x - la).powi(2)).sqrt(), 0.35)
    };
    let at = |i: usize| (i as f64 + 0.5) / p as f64;
    let mut compared = 0;
    for (row, &l) in im.lenslets.iter().enumerate() {
        let (m, q) = (l / nl, l % nl);
        let full = (0..p).all(|i| (0..p).all(|j| pupil[[m * p + i, q * p + j]] >= 0.5));
        if !full {
            continue;
        }
        for (col, &a) in im.actuators.iter().enumerate() {
            let (mut sx, mut sy) = (0.0, 0.0);
            for line in 0..p {
                let (y, x) = (m * p + line, q * p + line);
                sx += ifn(at(y), at(q * p + p - 1), a) - ifn(at(y), at(q * p), a);
                sy += ifn(at(m * p + p - 1), at(x), a) - ifn(at(m * p), at(x), a);
            }
            let scale = k / (p - 1) as f64;
            let (ax, ay) = (sx * scale, sy * scale);
            let (mx, my) = (im.matrix[(row, col)], im.matrix[(ns + row, col)]);
            let tol = 1e-6 * k;
            assert!(
                (mx - ax).abs() < tol,
                "x, lenslet {l}, actuator {a}: {mx} vs {ax}"
            );
            assert!(
                (my - ay).abs() < tol,
                "y, lenslet {l}, actuator {a}: {my} vs {ay}"
            );
            compared += 1;
        }
    }
    assert!(compared > 40 * dm.n_valid(), "{compared}");
}

#[test]
fn the_truncated_svd_keeps_what_it_is_told_and_inverts_the_kept_space() {
    let (_, _, im) = geometric_interaction(10, 6);
    let n = im.matrix.ncols();
    let all = CommandMatrix::truncated_svd(&im, SvdTruncation::Drop(0)).unwrap();
    assert_eq!(all.kept, n);
    let sigma = &all.singular_values;
    assert!(sigma.windows(2).all(|w| w[0] >= w[1]));
    // Near-null modes of a Fried DM on a SH (reference §3.6): waffle and piston, σ/σ_max < 0.02.
    let tiny = sigma.iter().filter(|&&s| s < 0.02 * sigma[0]).count();
    assert!((2..=6).contains(&tiny), "{tiny} near-null modes: {sigma:?}");
    let cut = CommandMatrix::truncated_svd(&im, SvdTruncation::MinRatio(0.02)).unwrap();
    assert_eq!(cut.kept, n - tiny);
    assert_eq!(
        CommandMatrix::truncated_svd(&im, SvdTruncation::Drop(3))
            .unwrap()
            .kept,
        n - 3
    );
    // M D = I on the full-rank inversion.
    let md = &all.matrix * &im.matrix;
    for i in 0..n {
        for j in 0..n {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!(
                (md[(i, j)] - want).abs() < 1e-6,
                "({i}, {j}): {}",
                md[(i, j)]
            );
        }
    }
    // Bad truncations are errors naming the input.
    let e = CommandMatrix::truncated_svd(&im, SvdTruncation::Drop(n)).unwrap_err();
    assert_eq!(e.field, "svd_drop");
    let e = CommandMatrix::truncated_svd(&im, SvdTruncation::MinRatio(1.5)).unwrap_err();
    assert_eq!(e.field, "svd_threshold");
}

/// A static OPD (the same every frame).
struct StaticOpd(Array2<f64>);
impl Turbulence for StaticOpd {
    fn opd_m(&mut self, _step: usize, out: &mut Array2<f64>) {
        out.assign(&self.0);
    }
}

#[test]
fn the_dm_loop_and_the_ideal_loop_agree_in_the_low_frequency_limit() {
    // Reference §3.7: the paper's no-DM loop is the limit of a DM whose influence functions
    // interpolate the band-limited phase exactly. For phase well inside the band (here two
    // cosines of periods 8 and 5 pitches, 100 nm rms) the Gaussian DM fits it almost exactly,
    // so the closed loops on the DM and on the ideal corrector converge to the same residual;
    // near the band edge (period 2.5 pitches) the DM leaves a fitting error the ideal corrector
    // does not. Measured: 1.30 nm (ideal) and 1.39 nm (DM) of 100 nm inside the band; 6.7 and
    // 21.4 nm at the edge.
    let (nl, p) = (20, 6);
    let (pupil, g, dm) = setup(nl, p);
    let npx = nl * p;
    let d = 0.4;
    let grid = ReconGrid::new(nl, 3, d).unwrap();
    let model = ShackHartmannModel {
        samples_per_lenslet: p,
    };
    let config = FourierConfig {
        periodic: true,
        ..FourierConfig::default()
    };
    let plan = Arc::new(FourierReconstructor::new(&grid, &g.valid, &model, &config).unwrap());
    let science = SciencePath {
        camera: None,
        psd: PsdEstimator::new(npx, d / p as f64),
        mask: pupil.clone(),
        petals: None,
        wfs_wavelength_m: WFS_M,
    };
    let params = LoopParams {
        mode: LoopMode::Closed,
        gain: 0.5,
        warmup_frames: 60,
        exposure_frames: 20,
        ..LoopParams::default()
    };
    let cosines = |periods: &[(f64, f64)]| {
        let mut a = Array2::from_shape_fn((npx, npx), |(i, j)| {
            let (y, x) = ((i as f64 + 0.5) / p as f64, (j as f64 + 0.5) / p as f64);
            periods
                .iter()
                .map(|&(px, py)| (2.0 * PI * (x / px + y / py)).cos())
                .sum::<f64>()
        });
        let rms = (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt();
        a.mapv_inplace(|v| v / rms * 100e-9);
        a
    };
    let residual_nm = |opd: &Array2<f64>, corrector: Box<dyn Corrector>| {
        let mut sensor = GeometricSh::new(&pupil, &g, WFS_M, 0.0);
        let lane = Lane::new(
            Box::new(FourierStage::new(plan.clone())),
            corrector,
            Controller::for_loop(&params),
            npx,
        );
        let out = run(
            &mut StaticOpd(opd.clone()),
            &mut sensor as &mut dyn WaveFrontSensor,
            &science,
            vec![lane],
            &params,
            Products::default(),
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            &mut [&mut NoObserver],
        );
        *out[0].residual_rms_nm.last().unwrap()
    };
    let dm_corrector = || -> Box<dyn Corrector> {
        Box::new(
            DmCorrector::new(dm.clone(), &pupil, DmProjection::LeastSquares, grid.n(), 3).unwrap(),
        )
    };
    let low = cosines(&[(8.0, 1e9), (1e9, 5.0)]);
    let (ideal, on_dm) = (
        residual_nm(&low, Box::new(IdealCorrector::new(npx))),
        residual_nm(&low, dm_corrector()),
    );
    assert!(
        ideal < 5.0 && on_dm < 5.0,
        "low: ideal {ideal} nm, DM {on_dm} nm"
    );
    assert!(
        (ideal - on_dm).abs() < 0.5,
        "low: ideal {ideal} nm, DM {on_dm} nm"
    );
    let edge = cosines(&[(2.5, 1e9)]);
    let (ideal_e, on_dm_e) = (
        residual_nm(&edge, Box::new(IdealCorrector::new(npx))),
        residual_nm(&edge, dm_corrector()),
    );
    assert!(
        on_dm_e > 2.0 * ideal_e,
        "edge: ideal {ideal_e} nm, DM {on_dm_e} nm"
    );
}

const CALIBRATED: &str = r#"
name = "calibrated"
seeds = 1
[wfs]
n_lenslets = 10
[corrector]
kind = "dm"
coupling = 0.35
valid = "radius"
projection = "calibrated-mvm"
[loop]
mode = "closed"
gain = 0.4
warmup_frames = 20
exposure_frames = 10
[outputs]
rerun = false
"#;

/// The interaction-matrix files in an output folder's calibration cache.
fn cached_matrices(out: &std::path::Path) -> Vec<std::path::PathBuf> {
    let dir = out.join("cache").join("calibration");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| p.to_string_lossy().ends_with(".im.npy"));
    v
}

/// Long-exposure Strehl of the single job in an output folder's table.
fn strehl_of(out: &std::path::Path) -> String {
    crate::common::first_strehl(out, "calibrated")
}

#[test]
fn a_corrupt_or_wrong_cached_interaction_matrix_is_recomputed_never_used() {
    let first = crate::common::fresh_tmpdir("calibration", "first");
    let (code, err) = crate::common::run_experiment_text(&first, "calibrated.toml", CALIBRATED);
    assert_eq!(code, Some(0), "{err}");
    let files = cached_matrices(&first);
    assert_eq!(files.len(), 1, "{files:?}");
    let good = std::fs::read(&files[0]).unwrap();
    let name = files[0].file_name().unwrap().to_owned();
    let want = strehl_of(&first);
    let wrong_shape = fourier_ao::io::npy::to_bytes(&Array2::<f64>::ones((4, 3)));
    let mut not_finite = fourier_ao::io::npy::parse(&good).unwrap().data;
    not_finite[[0, 0]] = f64::NAN;
    for (case, bytes) in [
        ("garbage", b"not a matrix".to_vec()),
        ("truncated", good[..good.len() / 2].to_vec()),
        ("shape", wrong_shape),
        ("nan", fourier_ao::io::npy::to_bytes(&not_finite)),
    ] {
        let out = crate::common::fresh_tmpdir("calibration", case);
        let dir = out.join("cache").join("calibration");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(&name), &bytes).unwrap();
        let (code, err) = crate::common::run_experiment_text(&out, "calibrated.toml", CALIBRATED);
        assert_eq!(code, Some(0), "{case}: {err}");
        assert!(err.contains("recomputing"), "{case}: no warning in {err}");
        assert_eq!(strehl_of(&out), want, "{case}");
        assert_eq!(
            std::fs::read(dir.join(&name)).unwrap(),
            good,
            "{case}: not rewritten"
        );
    }
    // A sound cached matrix is loaded (no warning) and gives the same loop.
    let out = crate::common::fresh_tmpdir("calibration", "loaded");
    let dir = out.join("cache").join("calibration");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(&name), &good).unwrap();
    let (code, err) = crate::common::run_experiment_text(&out, "calibrated.toml", CALIBRATED);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("recomputing"), "{err}");
    assert_eq!(strehl_of(&out), want);
    // Calibration inputs are checked: only with the calibrated projection, one truncation rule.
    for (bad, field) in [
        (
            CALIBRATED.replace("projection = \"calibrated-mvm\"", "stroke_m = 1e-8"),
            "corrector.stroke_m",
        ),
        (
            CALIBRATED.replace(
                "valid = \"radius\"",
                "valid = \"radius\"\nsvd_threshold = 0.1\nsvd_drop = 2",
            ),
            "corrector.svd_drop",
        ),
        (
            CALIBRATED.replace("valid = \"radius\"", "valid = \"radius\"\nstroke_m = -1.0"),
            "corrector.stroke_m",
        ),
    ] {
        let out = crate::common::fresh_tmpdir("calibration", "bad");
        let (code, err) = crate::common::run_experiment_text(&out, "calibrated.toml", &bad);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(field), "{field}: {err}");
    }
}

#[test]
fn a_dm_loop_on_a_pupil_with_spiders_reports_the_petal_metric() {
    // Issue 12 item 4: the petal metric of the pupils issue wherever a DM runs on a pupil that
    // spiders split (ELT-mini, 20 × 20 lenslets of 0.4 m, the radius rule taking its hole).
    const TOML: &str = r#"
name = "dm-petals"
seeds = 1
[telescope]
pupil = { shape = "elt-mini", supersample = 4 }
[wfs]
n_lenslets = 20
kind = "geometric"
[corrector]
kind = "dm"
valid = "radius"
[loop]
mode = "closed"
warmup_frames = 10
exposure_frames = 10
[outputs]
rerun = false
"#;
    let records = crate::common::run_plan_text("dm-petals.toml", TOML, 1);
    let o = &records[0].output;
    assert_eq!(o.petal_rms_nm.len(), 20);
    assert_eq!(o.petal_piston_nm.len(), 6);
    assert!(o.petal_rms_nm.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(o.long_strehl > 0.5, "{}", o.long_strehl);
}
