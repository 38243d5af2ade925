//! Physical AO model (issue: physics): screens, frozen flow, photometry, diffractive SH, science
//! camera, PSD.

use fourier_ao::atmosphere::layers::screen_size;
use fourier_ao::atmosphere::{
    AtmosphereSpec, FrozenFlow, LayerSpec, PhaseScreen, SpatialBand, TurbulenceBand,
    von_karman_structure_function, von_karman_variance,
};
use fourier_ao::metrics::PsdEstimator;
use fourier_ao::metrics::budget::{ls_aliasing_variance, open_loop_budget};
use fourier_ao::optics::circular_pupil;
use fourier_ao::optics::photometry::{band_by_name, photons_per_frame};
use fourier_ao::reconstruct::{ForwardModel, ShackHartmannModel};
use fourier_ao::science::ScienceCamera;
use fourier_ao::wfs::{DiffractiveSh, LensletGeometry, ShSettings};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Mean structure function along x and y at integer pixel lags.
fn structure_function(screens: &[PhaseScreen], lag: usize) -> f64 {
    let (mut s, mut c) = (0.0, 0.0);
    for sc in screens {
        let n = sc.n();
        let p = &sc.phase_rad;
        for i in (0..n).step_by(4) {
            for j in (0..n - lag).step_by(2) {
                s += (p[[i, j + lag]] - p[[i, j]]).powi(2) + (p[[j + lag, i]] - p[[j, i]]).powi(2);
                c += 2.0;
            }
        }
    }
    s / c
}

#[test]
fn phase_screens_follow_von_karman_statistics() {
    let (r0, l0, dx, n) = (0.15, 30.0, 0.2 / 6.0, 1024);
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let with: Vec<PhaseScreen> = (0..6)
        .map(|_| PhaseScreen::von_karman(n, dx, r0, l0, true, &mut rng))
        .collect();
    let without: Vec<PhaseScreen> = (0..6)
        .map(|_| PhaseScreen::von_karman(n, dx, r0, l0, false, &mut rng))
        .collect();
    println!("lag [m]  D_theory  D_sub/theory  D_nosub/theory");
    let mut worst_with = 0.0f64;
    let mut err_large = (0.0, 0.0);
    for lag in [2usize, 3, 6, 15, 30, 60, 120, 240] {
        let rho = lag as f64 * dx;
        let th = von_karman_structure_function(rho, r0, l0);
        let (a, b) = (
            structure_function(&with, lag) / th,
            structure_function(&without, lag) / th,
        );
        println!("{rho:7.3} {th:9.3} {a:13.3} {b:15.3}");
        worst_with = worst_with.max((a - 1.0).abs());
        if lag == 240 {
            err_large = ((a - 1.0).abs(), (b - 1.0).abs());
        }
    }
    assert!(
        worst_with < 0.10,
        "structure function off by {worst_with:.3} with sub-harmonics"
    );
    assert!(
        err_large.0 < err_large.1,
        "sub-harmonics do not reduce the 8 m error: {err_large:?}"
    );
    // Point variance over the ensemble (screen means kept) against σ² = 0.0863 (L0/r0)^{5/3}.
    let var = |s: &[PhaseScreen]| {
        s.iter()
            .map(|sc| sc.phase_rad.iter().map(|v| v * v).sum::<f64>() / (n * n) as f64)
            .sum::<f64>()
            / s.len() as f64
    };
    let th = von_karman_variance(r0, l0);
    println!(
        "variance / theory: with sub-harmonics {:.3}, without {:.3} (theory {th:.1} rad²)",
        var(&with) / th,
        var(&without) / th
    );
    assert!(
        (var(&with) / th - 1.0).abs() < 0.25,
        "variance {} vs theory {th}",
        var(&with)
    );
    // PSD slope in the inertial range (periodic screens, plain periodogram).
    let est = PsdEstimator::new(n, dx);
    let _ = est;
    let mut logs = Vec::new();
    for sc in &without {
        let buf = periodogram(&sc.phase_rad, dx);
        logs.push(buf);
    }
    let df = 1.0 / (n as f64 * dx);
    let radial = radial_mean(&logs, n, df);
    let pts: Vec<(f64, f64)> = radial
        .iter()
        .filter(|(f, _)| *f >= 0.5 && *f <= 5.0)
        .map(|(f, w)| (f.ln(), w.ln()))
        .collect();
    let slope = fit_slope(&pts);
    println!("PSD slope in 0.5–5 m⁻¹: {slope:.3} (−11/3 = −3.667)");
    assert!((slope + 11.0 / 3.0).abs() < 0.1, "PSD slope {slope}");
}

fn periodogram(p: &Array2<f64>, dx: f64) -> Vec<f64> {
    use fourier_ao::fft::Fft2;
    use num_complex::Complex64;
    let n = p.nrows();
    let fft = Fft2::new(n, &mut rustfft::FftPlanner::new());
    let mut s = fft.make_scratch();
    let mut b: Vec<Complex64> = p.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft.forward(&mut b, &mut s);
    b.iter()
        .map(|z| z.norm_sqr() * dx * dx / (n * n) as f64)
        .collect()
}

fn radial_mean(psds: &[Vec<f64>], n: usize, df: f64) -> Vec<(f64, f64)> {
    let mut sum = vec![0.0; n / 2 + 1];
    let mut cnt = vec![0.0; n / 2 + 1];
    for psd in psds {
        for p in 0..n {
            for q in 0..n {
                let (ky, kx) = (
                    fourier_ao::fft::signed_index(p, n) as f64,
                    fourier_ao::fft::signed_index(q, n) as f64,
                );
                let b = (kx * kx + ky * ky).sqrt().round() as usize;
                if b <= n / 2 {
                    sum[b] += psd[p * n + q];
                    cnt[b] += 1.0;
                }
            }
        }
    }
    (1..=n / 2)
        .map(|b| (b as f64 * df, sum[b] / cnt[b]))
        .collect()
}

fn fit_slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / pts.iter().map(|(x, _)| (x - mx).powi(2)).sum::<f64>()
}

#[test]
fn frozen_flow_translation_equals_a_shifted_screen() {
    let dx = 0.2 / 6.0;
    let frame_s = 1e-3;
    // 8.333 m/s → 0.25 px per frame along +x: after 4 frames exactly one pixel.
    let spec = AtmosphereSpec {
        layers: vec![LayerSpec {
            fraction: 1.0,
            altitude_m: 0.0,
            wind_speed_m_per_s: 0.25 * dx / frame_s,
            wind_direction_deg: 0.0,
            wind_change: None,
        }],
        subharmonics: false,
        ..AtmosphereSpec::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let npx = 48;
    let mut atm = FrozenFlow::new(&spec, npx, dx, frame_s, 100, 0.2, &mut rng);
    let (mut a, mut b) = (Array2::zeros((npx, npx)), Array2::zeros((npx, npx)));
    atm.opd_m(0, &mut a);
    for k in [4usize, 40, 100] {
        atm.opd_m(k, &mut b);
        let shift = k / 4;
        let err = (0..npx)
            .flat_map(|i| (shift..npx).map(move |j| (i, j)))
            .map(|(i, j)| (b[[i, j]] - a[[i, j - shift]]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-18, "after {k} frames: {err:e} m");
    }
    assert_eq!(screen_size(1000), 1024);
    assert_eq!(screen_size(700), 729);
}

/// The error budget's band switch: one seed's controllable and uncontrollable screens add up to
/// its full screen, and each holds no power in the other's band (periodic screen: exact FFT).
#[test]
fn band_limited_screens_split_the_full_screen_by_frequency() {
    let (n, dx, d) = (128, 0.2 / 6.0, 0.2);
    let fc = 0.5 / d;
    let draw = |band, sub| {
        PhaseScreen::von_karman_band(
            n,
            dx,
            0.15,
            30.0,
            sub,
            band,
            &mut ChaCha8Rng::seed_from_u64(7),
        )
        .phase_rad
    };
    for sub in [true, false] {
        let full = draw(SpatialBand::Full, sub);
        let sum = draw(SpatialBand::Below(fc), sub) + draw(SpatialBand::Above(fc), sub);
        let err = (&full - &sum).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rms = full.std(0.0);
        assert!(
            err < 1e-12 * rms,
            "subharmonics {sub}: {err:e} of rms {rms}"
        );
    }
    use fourier_ao::fft::{Fft2, signed_index};
    use num_complex::Complex64;
    let fft = Fft2::new(n, &mut rustfft::FftPlanner::new());
    let mut scratch = fft.make_scratch();
    let mut spectrum = |a: &Array2<f64>| {
        let mut c: Vec<Complex64> = a.iter().map(|&v| Complex64::new(v, 0.0)).collect();
        fft.forward(&mut c, &mut scratch);
        c // c[p * n + q]: frequency (fy index p, fx index q)
    };
    let freq = |k: usize| signed_index(k, n) as f64 / (n as f64 * dx);
    for (band, inside) in [
        (SpatialBand::Below(fc), false),
        (SpatialBand::Above(fc), true),
    ] {
        let (s, full) = (
            spectrum(&draw(band, false)),
            spectrum(&draw(SpatialBand::Full, false)),
        );
        let (mut leak, mut total) = (0.0, 0.0);
        for p in 0..n {
            for q in 0..n {
                let is_inside = freq(q).abs() < fc && freq(p).abs() < fc;
                total += full[p * n + q].norm_sqr();
                if is_inside == inside {
                    leak += s[p * n + q].norm_sqr();
                }
            }
        }
        assert!(
            leak < 1e-24 * total,
            "{band:?}: {leak:e} of {total:e} outside its band"
        );
    }
}

/// The error budget's static switch: with `wind_scale = 0` every frame is the moving run's frame 0
/// (the same screens), so the temporal term is the only thing removed.
#[test]
fn wind_scale_zero_freezes_the_first_frame_of_the_same_screens() {
    let (npx, dx, frame_s) = (48, 0.2 / 6.0, 1e-3);
    let moving = AtmosphereSpec::default();
    let frozen = AtmosphereSpec {
        wind_scale: 0.0,
        ..AtmosphereSpec::default()
    };
    let make = |spec: &AtmosphereSpec| {
        FrozenFlow::new(
            spec,
            npx,
            dx,
            frame_s,
            200,
            0.2,
            &mut ChaCha8Rng::seed_from_u64(3),
        )
    };
    let (mut m, mut f) = (make(&moving), make(&frozen));
    let (mut a, mut b, mut c) = (
        Array2::zeros((npx, npx)),
        Array2::zeros((npx, npx)),
        Array2::zeros((npx, npx)),
    );
    m.opd_m(0, &mut a);
    m.opd_m(150, &mut c);
    assert!(
        (&a - &c).std(0.0) > 0.1 * a.std(0.0),
        "the moving run moves"
    );
    for k in [0, 1, 150] {
        f.opd_m(k, &mut b);
        assert_eq!(a, b, "frozen frame {k}");
    }
    assert!(TurbulenceBand::Full.is_full());
    assert_eq!(
        TurbulenceBand::Controllable.at(0.2),
        SpatialBand::Below(2.5)
    );
}

#[test]
fn magnitude_8_gives_226_photons_per_lenslet() {
    let v = band_by_name("V").unwrap();
    let n = photons_per_frame(&v, 8.0, 0.2 * 0.2, 1e-3, 1.0);
    // 3.3e12/368 · 10^(−3.2) · 0.04 m² · 1 ms
    let hand = 3.3e12 / 368.0 * 10f64.powf(-3.2) * 0.04 * 1e-3;
    assert!((n - hand).abs() < 1e-9 && (n - 226.3).abs() < 0.1, "{n}");
}

fn sh_case(noise: bool) -> (Array2<f64>, DiffractiveSh) {
    let (nl, p) = (10, 6);
    let pupil = circular_pupil(nl * p, 0.0);
    let lenslets = LensletGeometry::new(&pupil, nl, 0.5).unwrap();
    let settings = ShSettings {
        detector_pixels: 6,
        photons_per_lenslet: 226.0,
        read_noise_e: 2.0,
        noise,
        threshold_e: 0.0,
        threshold_relative: 0.0,
        binning: 1,
    };
    (
        pupil.clone(),
        DiffractiveSh::new(&pupil, &lenslets, settings).unwrap(),
    )
}

#[test]
fn shack_hartmann_flat_tilt_and_noise() {
    let (_, sh) = sh_case(false);
    let npx = sh.pupil_px();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut s = sh.make_scratch();
    let (mut sx, mut sy) = (Array2::zeros((10, 10)), Array2::zeros((10, 10)));
    sh.measure(
        &Array2::zeros((npx, npx)),
        &mut rng,
        &mut s,
        &mut sx,
        &mut sy,
    );
    assert!(
        sx.iter().chain(sy.iter()).all(|v| v.abs() < 1e-12),
        "flat wave-front gives non-zero slopes"
    );
    println!(
        "optical gain: {:.4} rad per pixel (π = {:.4})",
        sh.rad_per_px(),
        std::f64::consts::PI
    );
    for a in [-1.0, -0.5, -0.25, 0.25, 0.5, 1.0] {
        let tilt = Array2::from_shape_fn((npx, npx), |(i, _)| a * i as f64 / 6.0);
        sh.measure(&tilt, &mut rng, &mut s, &mut sx, &mut sy);
        let (m, q) = (5, 5);
        println!(
            "tilt {a:+.2} rad across d → y slope {:+.4} (x {:+.1e})",
            sy[[m, q]],
            sx[[m, q]]
        );
        assert!(
            (sy[[m, q]] / a - 1.0).abs() < 0.02,
            "tilt {a}: slope {}",
            sy[[m, q]]
        );
        assert!(sx[[m, q]].abs() < 1e-9);
    }
    // Noise: flat wave-front, photon + read noise, interior lenslet statistics.
    let (_, noisy) = sh_case(true);
    let analytic = noisy.analytic_noise_var_rad2();
    let frames = 2000;
    let mut acc = [0.0; 4];
    let lenslets = [(4, 4), (4, 5), (5, 4), (5, 5)];
    let mut s = noisy.make_scratch();
    for _ in 0..frames {
        noisy.measure(
            &Array2::zeros((npx, npx)),
            &mut rng,
            &mut s,
            &mut sx,
            &mut sy,
        );
        for (i, &(m, q)) in lenslets.iter().enumerate() {
            acc[i] += 0.5 * (sx[[m, q]].powi(2) + sy[[m, q]].powi(2));
        }
    }
    let measured = acc.iter().sum::<f64>() / (4 * frames) as f64;
    println!("slope noise: measured {measured:.4} rad², analytic {analytic:.4} rad²");
    assert!(
        (measured / analytic - 1.0).abs() < 0.2,
        "measured {measured} vs analytic {analytic}"
    );
}

/// The SH's buffers carry nothing between frames: a noise-free measurement after a frame of junk
/// equals the one with fresh buffers, bit for bit.
#[test]
fn a_reused_sh_scratch_gives_the_fresh_result() {
    let (_, sh) = sh_case(false);
    let npx = sh.pupil_px();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let junk = Array2::from_shape_fn((npx, npx), |_| rng.random_range(-20.0..20.0));
    let phase = Array2::from_shape_fn((npx, npx), |(i, j)| 0.01 * (i * j) as f64);
    let mut s = sh.make_scratch();
    let (mut ax, mut ay) = (Array2::zeros((10, 10)), Array2::zeros((10, 10)));
    let (mut bx, mut by) = (ax.clone(), ay.clone());
    sh.measure(&junk, &mut rng, &mut s, &mut ax, &mut ay);
    sh.measure(&phase, &mut rng, &mut s, &mut ax, &mut ay);
    sh.measure(&phase, &mut rng, &mut sh.make_scratch(), &mut bx, &mut by);
    assert!(
        ax == bx && ay == by,
        "a reused SH scratch changed the slopes"
    );
}

#[test]
fn strehl_flat_and_small_phase() {
    let pupil = circular_pupil(64, 0.0);
    let cam = ScienceCamera::new(&pupil, 2.179e-6, 2);
    let flat = Array2::zeros((64, 64));
    assert!((cam.strehl_on_axis(&flat) - 1.0).abs() < 1e-12);
    let mut s = cam.make_scratch();
    let psf = cam.psf(&flat, &mut s);
    assert!((cam.strehl_of_psf(&psf) - 1.0).abs() < 1e-12);
    assert!((cam.strehl_peak(&psf) - 1.0).abs() < 1e-12);
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let sigma_rad = 0.3;
    let opd = Array2::from_shape_fn((64, 64), |_| {
        let g: f64 = rng.sample(StandardNormal);
        g * sigma_rad * 2.179e-6 / (2.0 * std::f64::consts::PI)
    });
    let sr = cam.strehl_of_psf(&cam.psf(&opd, &mut s));
    let expect = (-sigma_rad * sigma_rad).exp();
    println!("Strehl of σ = {sigma_rad} rad: {sr:.4}, exp(−σ²) = {expect:.4}");
    assert!((sr / expect - 1.0).abs() < 0.01);
}

/// OOMAO's Strehl estimator (Σ|OTF| of the image over that of the diffraction-limited one, issue
/// 14's conventions): 1 for a flat wave; for white pixel phase of σ² = 0.09 rad² it is the
/// on-axis Strehl (the aberrated OTF is real and positive but for noise, so the absolute values
/// add nothing measurable: 0.9177 both) and sits 0.4 % above Maréchal (near zero frequency the
/// aberrated OTF keeps the diffraction-limited value); a tilt of 1 λ/D leaves it at 1 where the
/// on-axis Strehl falls to ≈ 0.13, the estimator's known blindness to image motion.
#[test]
fn otf_strehl_estimator_flat_white_phase_and_tilt() {
    let (n, lambda) = (64, 2.179e-6);
    let pupil = circular_pupil(n, 0.0);
    let cam = ScienceCamera::new(&pupil, lambda, 2);
    let mut s = cam.make_scratch();
    let flat = Array2::zeros((n, n));
    let dl = cam.psf(&flat, &mut s);
    assert!((cam.strehl_otf_abs(&dl, &mut s) - 1.0).abs() < 1e-12);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let sigma_rad = 0.3;
    let to_opd = lambda / (2.0 * std::f64::consts::PI);
    let opd = Array2::from_shape_fn((n, n), |_| {
        let g: f64 = rng.sample(StandardNormal);
        g * sigma_rad * to_opd
    });
    let psf = cam.psf(&opd, &mut s);
    let (otf, on_axis) = (cam.strehl_otf_abs(&psf, &mut s), cam.strehl_of_psf(&psf));
    let expect = (-sigma_rad * sigma_rad).exp();
    println!(
        "σ = {sigma_rad} rad: OTF estimator {otf:.4}, on-axis {on_axis:.4}, exp(−σ²) {expect:.4}"
    );
    assert!(otf >= on_axis - 1e-12, "Σ|OTF| below the on-axis Strehl");
    assert!(otf - on_axis < 1e-3, "{otf} vs on-axis {on_axis}");
    assert!(
        otf > expect && otf - expect < 0.02,
        "{otf} vs Maréchal {expect}"
    );
    // A tilt of one λ/D across the pupil: on-axis Strehl drops to the Airy value at 1 λ/D (≈ 0.13),
    // the |OTF| ratio stays 1 (a tilt only shifts the image).
    let tilt = Array2::from_shape_fn((n, n), |(_, j)| j as f64 / n as f64 * lambda);
    let psf = cam.psf(&tilt, &mut s);
    let (otf, on_axis) = (cam.strehl_otf_abs(&psf, &mut s), cam.strehl_of_psf(&psf));
    assert!(
        (otf - 1.0).abs() < 1e-9 && on_axis < 0.2,
        "tilt: {otf} {on_axis}"
    );
}

#[test]
fn psd_integrates_to_the_phase_variance() {
    // A field stationary on the window's scale (L0 = 0.5 m): the windowed PSD must integrate to its
    // plain variance; and for any field to the window-weighted variance exactly (Parseval).
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let dx = 0.2 / 6.0;
    let big = PhaseScreen::von_karman(1024, dx, 0.15, 0.5, false, &mut rng);
    let est = PsdEstimator::new(240, dx);
    let w = fourier_ao::metrics::circular_hann(240);
    let (mut lhs, mut rhs) = (0.0, 0.0);
    for (i0, j0) in [(0usize, 0usize), (300, 0), (0, 300), (300, 300), (600, 600)] {
        let win = big
            .phase_rad
            .slice(ndarray::s![i0..i0 + 240, j0..j0 + 240])
            .to_owned();
        let integral = est.psd_2d(&win).iter().sum::<f64>() * est.df() * est.df();
        let wmean = win.iter().zip(&w).map(|(p, w)| p * w).sum::<f64>() / w.sum();
        let weighted = win
            .iter()
            .zip(&w)
            .map(|(p, w)| ((p - wmean) * w).powi(2))
            .sum::<f64>()
            / w.iter().map(|v| v * v).sum::<f64>();
        assert!(
            (integral / weighted - 1.0).abs() < 1e-10,
            "Parseval: {integral} vs {weighted}"
        );
        lhs += integral;
        let mean = win.mean().unwrap();
        rhs += win.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / win.len() as f64;
    }
    println!("Σ PSD Δf² = {lhs:.3}, variance = {rhs:.3} rad²");
    assert!((lhs / rhs - 1.0).abs() < 0.05);
}

/// A full-lenslet average gradient: `2πi d f_x sinc(d f_x) sinc(d f_y)` (the slope model behind
/// the `0.073 (d/r0)^{5/3}` aliasing line).
#[derive(Debug)]
struct AverageGradient;

impl ForwardModel for AverageGradient {
    fn response(
        &self,
        d: f64,
        fx: f64,
        fy: f64,
    ) -> (num_complex::Complex64, num_complex::Complex64) {
        use fourier_ao::reconstruct::model::sinc;
        let i = num_complex::Complex64::i() * 2.0 * std::f64::consts::PI * d;
        let s = sinc(d * fx) * sinc(d * fy);
        (i * fx * s, i * fy * s)
    }
}

/// The aliasing of the least-squares reconstructor: for the average gradient the analytic sum
/// gives the `0.073 (d/r0)^{5/3}` line; for the `d − d/P` difference of our SH it gives the
/// values an independent NumPy sum of the same formula gave (0.2240 on 40×40, 0.2388 on 80×80 for
/// the paper's system) — the level the error budget measures, twice the line.
#[test]
fn least_squares_aliasing_of_the_average_gradient_is_the_0073_line() {
    let atm = AtmosphereSpec::default();
    let (d, wfs) = (0.2, 0.55e-6);
    let line = open_loop_budget(&atm, d, wfs).aliasing;
    let avg = ls_aliasing_variance(&AverageGradient, &atm, d, 40, wfs, 6);
    assert!((avg / line - 1.0).abs() < 0.01, "{avg} vs {line}");
    let sh = ShackHartmannModel {
        samples_per_lenslet: 6,
    };
    let (a40, a80) = (
        ls_aliasing_variance(&sh, &atm, d, 40, wfs, 6),
        ls_aliasing_variance(&sh, &atm, d, 80, wfs, 6),
    );
    println!(
        "LS aliasing: average gradient {avg:.4} (line {line:.4}); d − d/P {a40:.4} (40×40), {a80:.4} (80×80)"
    );
    assert!((a40 / 0.2240 - 1.0).abs() < 0.005 && (a80 / 0.2388 - 1.0).abs() < 0.005);
}

#[test]
fn lambda_over_d_pixels_bin_the_nyquist_spot_and_the_relative_threshold_keeps_the_gain() {
    // OOPAO's default SH (ext-dm-peer): 6 pixels of λ/d are the Nyquist spot on 12 × 12 pixels
    // binned 2 × 2 (each coarse pixel the sum of its four Nyquist samples); the 1 % relative
    // threshold leaves a small tilt
    // measured at its true value once the gain is calibrated with it.
    let (nl, p) = (10, 6);
    let pupil = circular_pupil(nl * p, 0.0);
    let lenslets = LensletGeometry::new(&pupil, nl, 0.5).unwrap();
    let sh = |binning, detector_pixels, threshold_relative| {
        let settings = ShSettings {
            detector_pixels,
            photons_per_lenslet: 226.0,
            read_noise_e: 0.0,
            noise: false,
            threshold_e: 0.0,
            threshold_relative,
            binning,
        };
        DiffractiveSh::new(&pupil, &lenslets, settings).unwrap()
    };
    let flat = Array2::zeros((nl * p, nl * p));
    let spot_of = |s: &DiffractiveSh| {
        let mut scratch = s.make_scratch();
        s.spot(&flat, 5, 5, &mut scratch);
        scratch.field.spot.clone()
    };
    let (coarse, fine) = (spot_of(&sh(2, 6, 0.0)), spot_of(&sh(1, 12, 0.0)));
    assert_eq!(coarse.len(), 36);
    for a in 0..6 {
        for b in 0..6 {
            let sum: f64 = (0..2)
                .flat_map(|i| (0..2).map(move |j| (2 * a + i) * 12 + 2 * b + j))
                .map(|k| fine[k])
                .sum();
            assert!(
                (coarse[a * 6 + b] - sum).abs() < 1e-9 * sum.max(1.0),
                "({a}, {b})"
            );
        }
    }
    // 12 Nyquist samples span the whole period of the lenslet's 2P-point DFT: every photon lands
    // on the detector (the light beyond 6 λ/d wraps, as in OOPAO's FFT spots).
    let total: f64 = coarse.iter().sum();
    assert!((total - 226.0).abs() < 1e-9, "{total} photons in 6 λ/d");
    for threshold in [0.0, 0.01] {
        let s = sh(2, 6, threshold);
        let mut scratch = s.make_scratch();
        let (mut sx, mut sy) = (Array2::zeros((nl, nl)), Array2::zeros((nl, nl)));
        let tilt = Array2::from_shape_fn((nl * p, nl * p), |(_, j)| 0.3 * j as f64 / p as f64);
        s.measure(
            &tilt,
            &mut ChaCha8Rng::seed_from_u64(1),
            &mut scratch,
            &mut sx,
            &mut sy,
        );
        let centre = sx[[5, 5]];
        assert!(
            (centre / 0.3 - 1.0).abs() < 0.05,
            "threshold {threshold}: {centre}"
        );
        assert!(
            sy[[5, 5]].abs() < 1e-9,
            "threshold {threshold}: {}",
            sy[[5, 5]]
        );
    }
    // The scale must be a multiple of λ/2d that fits the spot kernel.
    let mut bad = sh(2, 6, 0.0).settings;
    bad.binning = 6;
    assert_eq!(
        bad.validate().unwrap_err().field,
        "pixel_scale_lambda_over_d"
    );
    bad.binning = 2;
    bad.threshold_relative = 1.0;
    assert_eq!(bad.validate().unwrap_err().field, "threshold_relative");
}
