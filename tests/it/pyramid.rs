//! The modulated pyramid WFS against the numbers of `pyramid.md` §5 (OOPAO 1.0.0 `Pyramid`,
//! default options, light ratio 0.5, on OOPAO's own circular pupil, OOPAO's signs): valid pixels,
//! η, the reference's rms, a 0.1 λ/D tilt and a cosine.

use crate::pyramid_loop::PYRAMID_LOOP;
use fourier_ao::random::SimRng;
use fourier_ao::wfs::pyramid::modulation_points;
use fourier_ao::wfs::{Pyramid, PyramidPrecision, PyramidSettings};
use ndarray::Array2;
use rand::SeedableRng;
use std::f64::consts::PI;

/// OOPAO's circle of `n` pixels: `x = linspace(−n/2, n/2, n)`, `x² + y² < ((n + 1)/2)²`.
fn oopao_circle(n: usize) -> Array2<f64> {
    let x = |k: usize| -(n as f64) / 2.0 + n as f64 * k as f64 / (n - 1) as f64;
    let r2 = ((n as f64 + 1.0) / 2.0).powi(2);
    Array2::from_shape_fn((n, n), |(i, j)| {
        if x(i).powi(2) + x(j).powi(2) < r2 {
            1.0
        } else {
            0.0
        }
    })
}

fn pyramid(n_sub: usize, p: usize, r: f64) -> Pyramid {
    pyramid_in(n_sub, p, r, PyramidPrecision::F64)
}

fn pyramid_in(n_sub: usize, p: usize, r: f64, precision: PyramidPrecision) -> Pyramid {
    let settings = PyramidSettings {
        modulation_lambda_over_d: r,
        precision,
        ..PyramidSettings::default()
    };
    Pyramid::new(&oopao_circle(n_sub * p), n_sub, settings).unwrap()
}

/// Phase `2π·a·x/D` with `x` the pixel centre's column from the pupil's centre, `D = N` pixels.
fn along_x(n: usize, f: impl Fn(f64) -> f64) -> Array2<f64> {
    Array2::from_shape_fn((n, n), |(_, j)| {
        f((j as f64 - (n as f64 - 1.0) / 2.0) / n as f64)
    })
}

fn mean_rms(a: &Array2<f64>, valid: &Array2<bool>) -> (f64, f64) {
    let v: Vec<f64> = a
        .iter()
        .zip(valid)
        .filter(|(_, ok)| **ok)
        .map(|(x, _)| *x)
        .collect();
    let n = v.len() as f64;
    (
        v.iter().sum::<f64>() / n,
        (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
    )
}

fn reference_rms(p: &Pyramid) -> f64 {
    let (rx, ry) = p.reference();
    let valid = &p.geometry().valid;
    let (_, a) = mean_rms(rx, valid);
    let (_, b) = mean_rms(ry, valid);
    ((a * a + b * b) / 2.0).sqrt()
}

#[test]
fn modulation_points_follow_oopaos_rule() {
    assert_eq!(modulation_points(0.0), 1);
    assert_eq!(modulation_points(2.0), 16);
    assert_eq!(modulation_points(3.0), 20);
    assert_eq!(modulation_points(5.0), 32);
}

/// pyramid.md §5's OOPAO numbers of one pyramid: FFT and detector sides, modulation points,
/// valid pixels, η, the reference's rms, the mean Sx of a 0.1 λ/D tilt and the rms Sx of
/// `0.05 cos(2π·2x/D)`; where given, the mean Sy of the tilt and the rms Sy of the cosine.
struct OopaoNumbers {
    sizes: (usize, usize),
    points: usize,
    valid: usize,
    eta: f64,
    reference_rms: f64,
    tilt_sx: f64,
    cosine_sx: f64,
    tilt_sy_zero: bool,
    cosine_sy: Option<f64>,
}

fn check_against_oopao(n_sub: usize, p: usize, r: f64, want: OopaoNumbers) {
    let n = n_sub * p;
    let mut pyr = pyramid(n_sub, p, r);
    assert_eq!(pyr.sizes(), want.sizes);
    assert_eq!(pyr.n_points(), want.points);
    assert_eq!(pyr.n_valid(), want.valid);
    assert!((pyr.eta() - want.eta).abs() < 5e-4, "η {}", pyr.eta());
    let rms = reference_rms(&pyr);
    assert!(
        (rms - want.reference_rms).abs() < 5e-5,
        "reference rms {rms}"
    );
    let mut rng = SimRng::seed_from_u64(0);
    let valid = pyr.geometry().valid.clone();
    let tilt = pyr.measure_oopao(&along_x(n, |x| 2.0 * PI * 0.1 * x), &mut rng);
    let (sx, _) = mean_rms(&tilt.x, &valid);
    assert!((sx - want.tilt_sx).abs() < 5e-5, "mean Sx {sx}");
    if want.tilt_sy_zero {
        let (sy, _) = mean_rms(&tilt.y, &valid);
        assert!(sy.abs() < 1e-12, "mean Sy {sy}");
    }
    let cosine = pyr.measure_oopao(&along_x(n, |x| 0.05 * (2.0 * PI * 2.0 * x).cos()), &mut rng);
    let (_, rx) = mean_rms(&cosine.x, &valid);
    assert!((rx - want.cosine_sx).abs() < 5e-5, "rms Sx {rx}");
    if let Some(want_ry) = want.cosine_sy {
        let (_, ry) = mean_rms(&cosine.y, &valid);
        assert!((ry - want_ry).abs() < 5e-5, "rms Sy {ry}");
    }
}

#[test]
fn an_8x8_pyramid_has_oopaos_valid_pixels_eta_reference_and_tilt_response() {
    check_against_oopao(
        8,
        4,
        2.0,
        OopaoNumbers {
            sizes: (80, 20),
            points: 16,
            valid: 52,
            eta: 0.8515,
            reference_rms: 0.05453,
            tilt_sx: -0.03410,
            cosine_sx: 0.02734,
            tilt_sy_zero: true,
            cosine_sy: Some(6.8e-4),
        },
    );
}

#[test]
fn a_20x20_pyramid_has_oopaos_valid_pixels_eta_reference_and_tilt_response() {
    check_against_oopao(
        20,
        4,
        3.0,
        OopaoNumbers {
            sizes: (176, 44),
            points: 20,
            valid: 316,
            eta: 0.9051,
            reference_rms: 0.04208,
            tilt_sx: -0.02280,
            cosine_sx: 0.01770,
            tilt_sy_zero: false,
            cosine_sy: None,
        },
    );
}

#[test]
fn a_40x40_pyramid_has_the_shack_hartmanns_valid_count_and_oopaos_tilt_gain() {
    let mut pyr = pyramid(40, 6, 3.0);
    assert_eq!(pyr.sizes(), (504, 84));
    assert_eq!(pyr.n_valid(), 1264);
    let mut rng = SimRng::seed_from_u64(0);
    let valid = pyr.geometry().valid.clone();
    let theta = 0.01;
    let mut mean_sx = |t: f64| {
        let s = pyr.measure_oopao(&along_x(240, |x| 2.0 * PI * t * x), &mut rng);
        mean_rms(&s.x, &valid).0
    };
    let gain = (mean_sx(theta) - mean_sx(-theta)) / (2.0 * theta);
    assert!((gain + 0.2287).abs() < 5e-4, "dSx/dθ {gain} per λ/D");
}

#[test]
fn photon_and_read_noise_follow_the_variance_law() {
    // pyramid.md §2.4: per valid pixel, global normalisation,
    // Var(Sx) = Var(Sy) = 1/(η n) + 4 σ_e²/(η n)², σ_e² = σ_RON² + 1/12 (OOPAO rounds the read
    // noise to whole electrons), n the photons incident per subaperture and frame.
    for ron in [0.0, 3.0] {
        let n = 100.0;
        let settings = PyramidSettings {
            modulation_lambda_over_d: 3.0,
            photons_per_subaperture: n,
            noise: true,
            read_noise_e: ron,
            ..PyramidSettings::default()
        };
        let mut pyr = Pyramid::new(&oopao_circle(80), 20, settings).unwrap();
        let valid = pyr.geometry().valid.clone();
        let flat = Array2::zeros((80, 80));
        let mut rng = SimRng::seed_from_u64(7);
        let frames: Vec<_> = (0..300)
            .map(|_| pyr.measure_oopao(&flat, &mut rng))
            .collect();
        let var_of = |pick: &dyn Fn(&fourier_ao::wfs::Slopes) -> f64| {
            let v: Vec<f64> = frames.iter().map(pick).collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
        };
        let (mut vx, mut vy, mut count) = (0.0, 0.0, 0.0);
        for ((i, j), &ok) in valid.indexed_iter() {
            if ok {
                vx += var_of(&|s| s.x[[i, j]]);
                vy += var_of(&|s| s.y[[i, j]]);
                count += 1.0;
            }
        }
        let (vx, vy) = (vx / count, vy / count);
        let eta_n = pyr.eta() * n;
        let sigma_e2 = if ron > 0.0 {
            ron * ron + 1.0 / 12.0
        } else {
            0.0
        };
        let law = 1.0 / eta_n + 4.0 * sigma_e2 / eta_n.powi(2);
        for (axis, v) in [("x", vx), ("y", vy)] {
            assert!(
                (v / law - 1.0).abs() < 0.03,
                "RON {ron}: Var(S{axis}) {v:.5}, law {law:.5}"
            );
        }
    }
}

#[test]
fn the_loop_sensor_measures_opd_in_the_harness_sign_with_its_models_gain() {
    use fourier_ao::wfs::{PyramidWfs, Slopes, WaveFrontSensor};
    let lambda = 0.55e-6;
    let mut wfs = PyramidWfs::new(pyramid(20, 4, 3.0), lambda);
    let valid = wfs.geometry().valid.clone();
    let mut rng = SimRng::seed_from_u64(0);
    let mut s = Slopes::zeros(20);
    // A tilt of θ λ/D as an OPD: λ θ x/D.
    let theta = 0.02;
    let opd = along_x(80, |x| lambda * theta * x);
    wfs.measure(&opd, &mut rng, &mut s);
    let gain = mean_rms(&s.x, &valid).0 / theta;
    // The closed form's low-frequency gain (2/π)/(R_eff η): the harness's sign is +∂φ/∂x.
    let p = wfs.pyramid();
    let want = 2.0 / PI / (p.realised_modulation() * p.eta());
    assert!(
        gain > 0.0 && (gain / want - 1.0).abs() < 0.03,
        "gain {gain}, closed form {want}"
    );
    // No noise: no noise term.
    assert_eq!(wfs.slope_noise_var_rad2(), 0.0);
}

/// The phases of `tests/data/pyramid/phases.csv` for `n_sub` subapertures on `n` pixels:
/// `Σ a cos(2π(u·col + v·row)/n + c)` (`tools/versus-oopao/pyramid_slopes.py`).
fn parity_phases(n_sub: usize, n: usize) -> Vec<Array2<f64>> {
    let text =
        std::fs::read_to_string(crate::common::data_dir().join("pyramid/phases.csv")).unwrap();
    let mut phases: Vec<Array2<f64>> = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        if f[0] as usize != n_sub {
            continue;
        }
        let k = f[1] as usize;
        while phases.len() <= k {
            phases.push(Array2::zeros((n, n)));
        }
        let (a, u, v, c) = (f[2], f[3], f[4], f[5]);
        phases[k].indexed_iter_mut().for_each(|((row, col), phi)| {
            *phi += a * (2.0 * PI * (u * col as f64 + v * row as f64) / n as f64 + c).cos();
        });
    }
    phases
}

#[test]
fn slopes_equal_oopaos_pyramid_on_twenty_random_phases() {
    // Issue 35, P1: the same valid map and slopes-maps within 1e-6 of the signal rms (the largest
    // difference of any pixel), 20×20 and 40×40, modulation 0, 3 and 5 λ/D (OOPAO 1.0.0 works in
    // float32: the differences seen are 4–6e-8, 2–3e-7 of the rms). The f32 focal path is held
    // to 3e-6 of the rms (seen: 2–11e-7).
    for (precision, tolerance) in [(PyramidPrecision::F64, 1e-6), (PyramidPrecision::F32, 3e-6)] {
        for (n_sub, p) in [(20, 4), (40, 6)] {
            let n = n_sub * p;
            let phases = parity_phases(n_sub, n);
            assert_eq!(phases.len(), 20);
            for r in [0.0, 3.0, 5.0] {
                let tag = format!("{n_sub}_{r}");
                let name = format!("{tag} {precision:?}");
                let want = crate::common::load_npy(&format!("pyramid/slopes_{tag}.npy"));
                let valid = crate::common::load_npy(&format!("pyramid/valid_{tag}.npy"));
                let mut pyr = pyramid_in(n_sub, p, r, precision);
                let ours = pyr.geometry().valid.mapv(|v| if v { 1.0 } else { 0.0 });
                assert_eq!(ours, valid, "{name}: valid map");
                let mut rng = SimRng::seed_from_u64(0);
                let (mut worst, mut sum2, mut count) = (0.0f64, 0.0, 0.0);
                for (k, phi) in phases.iter().enumerate() {
                    let s = pyr.measure_oopao(phi, &mut rng);
                    for ((i, j), &ok) in pyr.geometry().valid.indexed_iter() {
                        if !ok {
                            continue;
                        }
                        let row = k * 2 * n_sub;
                        let (wx, wy) = (want[[row + i, j]], want[[row + n_sub + i, j]]);
                        worst = worst
                            .max((s.x[[i, j]] - wx).abs())
                            .max((s.y[[i, j]] - wy).abs());
                        sum2 += wx * wx + wy * wy;
                        count += 2.0;
                    }
                }
                let rms = (sum2 / count).sqrt();
                eprintln!("{name}: max |ours − OOPAO| {worst:.2e}, signal rms {rms:.4}");
                assert!(
                    worst / rms < tolerance,
                    "{name}: {worst:e} of a signal rms {rms}"
                );
            }
        }
    }
}

#[test]
fn a_shack_hartmann_filter_on_pyramid_signals_is_refused_and_the_model_is_selectable() {
    let dir = crate::common::fresh_tmpdir("pyramid", "filter");
    let text = PYRAMID_LOOP.replace("window = 3\n", "window = 3\nfilter = \"hudgin\"\n");
    let (code, err) = crate::common::run_experiment_text(&dir, "bad.toml", &text);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("reconstructor.filter") && err.contains("hudgin"),
        "{err}"
    );
    // The comparison models are a field of the sensor, each a valid configuration.
    for model in ["closed-form", "oomao-1d", "gradient"] {
        let text = PYRAMID_LOOP.replace(
            "modulation_lambda_over_d = 3.0",
            &format!("modulation_lambda_over_d = 3.0\nmodel = \"{model}\""),
        );
        fourier_ao::experiment::Plan::from_toml(&text, "models.toml", false, None)
            .unwrap_or_else(|e| panic!("{model}: {e}"));
    }
}

#[test]
fn reconstruct_takes_pyramid_signals_and_the_closed_form_beats_the_gradient() {
    // Issue 35 item 3: `fourier-ao reconstruct --pyramid-modulation` on the signals of a 20×20,
    // R 3 pyramid (noise-free, linear: 0.3 of a parity phase); Gerchberg with the 2-D closed form
    // recovers the phase better than with the gradient approximation (pyramid.md §3).
    let mut pyr = pyramid(20, 4, 3.0);
    let phi = parity_phases(20, 80).swap_remove(0).mapv(|v| 0.3 * v);
    let mut s = fourier_ao::wfs::Slopes::zeros(20);
    pyr.measure(&phi, &mut SimRng::seed_from_u64(0), &mut s);
    let dir = crate::common::fresh_tmpdir("pyramid", "reconstruct");
    let write = |name: &str, a: &Array2<f64>| {
        std::fs::write(dir.join(name), fourier_ao::io::npy::to_bytes(a)).unwrap();
    };
    write("sx.npy", &s.x);
    write("sy.npy", &s.y);
    write(
        "valid.npy",
        &pyr.geometry().valid.mapv(|v| if v { 1.0 } else { 0.0 }),
    );
    // `reconstruct` on these files with the options `extra`.
    let reconstruct = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
            .current_dir(&dir)
            .args([
                "reconstruct",
                "--slopes-x",
                "sx.npy",
                "--slopes-y",
                "sy.npy",
            ])
            .args(["--valid", "valid.npy", "--pixels-per-lenslet", "4"])
            .args(extra)
            .output()
            .unwrap()
    };
    let (r_eff, eta) = (pyr.realised_modulation().to_string(), pyr.eta().to_string());
    let error = |model: &str| {
        let o = reconstruct(&[
            "--out",
            "phase.npy",
            "--pyramid-modulation",
            &r_eff,
            "--pyramid-eta",
            &eta,
            "--pyramid-model",
            model,
        ]);
        assert!(
            o.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let est = crate::common::read_npy(&dir.join("phase.npy"));
        // Over the valid pixels' pupil pixels, piston removed from both.
        let lit: Vec<(usize, usize)> = (0..80)
            .flat_map(|i| (0..80).map(move |j| (i, j)))
            .filter(|&(i, j)| pyr.geometry().valid[[i / 4, j / 4]])
            .collect();
        let mean = |a: &Array2<f64>| lit.iter().map(|&ij| a[ij]).sum::<f64>() / lit.len() as f64;
        let (mt, me) = (mean(&phi), mean(&est));
        let rms = |f: &dyn Fn((usize, usize)) -> f64| {
            (lit.iter().map(|&ij| f(ij).powi(2)).sum::<f64>() / lit.len() as f64).sqrt()
        };
        rms(&|ij| est[ij] - me - (phi[ij] - mt)) / rms(&|ij| phi[ij] - mt)
    };
    let (closed, gradient) = (error("closed-form"), error("gradient"));
    eprintln!("relative error: closed form {closed:.3}, gradient {gradient:.3}");
    assert!(
        closed < 0.3 && closed < 0.8 * gradient,
        "closed form {closed}, gradient {gradient}"
    );
    // A Shack–Hartmann filter with pyramid signals is refused.
    let o = reconstruct(&[
        "--out",
        "bad.npy",
        "--pyramid-modulation",
        "3",
        "--filter",
        "hudgin",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn fft2s_row_skipping_transform_equals_the_full_one_bit_for_bit() {
    use fourier_ao::fft::Fft2;
    use num_complex::Complex64;
    use rand::Rng;
    let (m, lo, hi) = (84, 22, 62);
    let fft = Fft2::<f64>::new(m, &mut rustfft::FftPlanner::new());
    let mut s = fft.make_scratch();
    let mut rng = SimRng::seed_from_u64(3);
    let data: Vec<Complex64> = (0..m * m)
        .map(|k| {
            if (lo..hi).contains(&(k / m)) && (lo..hi).contains(&(k % m)) {
                Complex64::new(rng.random(), rng.random())
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .collect();
    let (mut full, mut rows) = (data.clone(), data);
    fft.forward(&mut full, &mut s);
    fft.forward_rows(&mut rows, &mut s, lo..hi);
    assert!(
        full.iter()
            .zip(&rows)
            .all(|(a, b)| a.norm_sqr() == b.norm_sqr())
    );
}
