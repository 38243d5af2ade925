//! Reconstructor core (issue: Fourier reconstructor): forward models, least squares, extensions,
//! Gerchberg, noise propagation, MVM, and the 20×20 test vectors of an independent implementation.

use crate::common::{load_npy, masked_residual_var};
use fourier_ao::atmosphere::PhaseScreen;
use fourier_ao::fft::{Fft2, signed_index};
use fourier_ao::optics::circular_pupil;
use fourier_ao::reconstruct::extension::periodic_condition;
use fourier_ao::reconstruct::gerchberg::{self, GerchbergIterate};
use fourier_ao::reconstruct::model::{SampledModel, sinc};
use fourier_ao::reconstruct::mvm::{MvmReconstructor, PhasePoints};
use fourier_ao::reconstruct::noise::{noise_propagation_exact, noise_propagation_monte_carlo};
use fourier_ao::reconstruct::*;
use fourier_ao::wfs::geometric_slopes;
use fourier_ao::wfs::valid_from_pupil;
use ndarray::Array2;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::FftPlanner;
use std::f64::consts::PI;
use std::sync::Arc;

/// Pupil samples per lenslet of these tests (the SH model's `d − d/P`).
const P: usize = 6;

/// The forward model a filter assumes for a Shack–Hartmann of `P` samples per lenslet.
fn model(kind: FilterKind) -> Arc<dyn ForwardModel> {
    kind.model(Arc::new(ShackHartmannModel {
        samples_per_lenslet: P,
    }))
}

fn config(extension: Extension, periodic: bool) -> FourierConfig {
    FourierConfig {
        extension,
        periodic,
        ..FourierConfig::default()
    }
}

/// A reconstructor of `kind`'s model on `grid` and `valid`.
fn recon(
    grid: &ReconGrid,
    valid: &Array2<bool>,
    kind: FilterKind,
    config: &FourierConfig,
) -> FourierReconstructor {
    FourierReconstructor::new(grid, valid, model(kind).as_ref(), config).unwrap()
}

/// Gerchberg with the reference (complex) iterate.
fn gerch(iterations: usize) -> Extension {
    Extension::Gerchberg {
        iterations,
        iterate: GerchbergIterate::Complex,
    }
}

/// A random band-limited periodic phase on the `n × n` corner grid as a list of Fourier modes
/// `(kx, ky, amplitude, phase)`, optionally without the Nyquist row/column.
fn random_modes(
    n: usize,
    count: usize,
    with_nyquist: bool,
    rng: &mut impl Rng,
) -> Vec<(i64, i64, f64, f64)> {
    let h = n as i64 / 2;
    let lo = if with_nyquist { -h } else { -h + 1 };
    (0..count)
        .map(|_| {
            (
                rng.random_range(lo..h),
                rng.random_range(lo..h),
                rng.random_range(0.1..1.0),
                rng.random_range(0.0..2.0 * PI),
            )
        })
        .collect()
}

/// Evaluates the mode sum at `(x, y)` in units of the pitch, on a period of `n` pitches.
fn eval_modes(modes: &[(i64, i64, f64, f64)], n: usize, x: f64, y: f64) -> f64 {
    modes
        .iter()
        .map(|&(kx, ky, a, t)| {
            a * (2.0 * PI * (kx as f64 * x + ky as f64 * y) / n as f64 + t).cos()
        })
        .sum()
}

/// Slopes of a grid phase through a forward model: `Re(IDFT(G·DFT(φ)))`.
fn model_slopes(kind: FilterKind, grid: &ReconGrid, phase: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = grid.n();
    let g = SampledModel::new(model(kind).as_ref(), grid);
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut s = fft.make_scratch();
    let mut f: Vec<Complex64> = phase.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft.forward(&mut f, &mut s);
    let mut bx: Vec<Complex64> = f
        .iter()
        .zip(&g.gx)
        .map(|(a, b)| a * b / (n * n) as f64)
        .collect();
    let mut by: Vec<Complex64> = f
        .iter()
        .zip(&g.gy)
        .map(|(a, b)| a * b / (n * n) as f64)
        .collect();
    fft.inverse(&mut bx, &mut s);
    fft.inverse(&mut by, &mut s);
    (
        bx.iter().map(|z| z.re).collect(),
        by.iter().map(|z| z.re).collect(),
    )
}

#[test]
fn hudgin_modified_hudgin_and_fried_match_their_operators() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 16;
    let grid = ReconGrid::new(n, 0, 0.2).unwrap();
    let modes = random_modes(n, 12, false, &mut rng);
    let phi = |x: f64, y: f64| eval_modes(&modes, n, x, y);
    let phase: Vec<f64> = (0..n * n)
        .map(|k| phi((k % n) as f64, (k / n) as f64))
        .collect();
    type Op = fn(&dyn Fn(f64, f64) -> f64, f64, f64) -> (f64, f64);
    let cases: [(FilterKind, Op); 3] = [
        (FilterKind::Hudgin, |p, x, y| {
            (p(x + 1.0, y) - p(x, y), p(x, y + 1.0) - p(x, y))
        }),
        (FilterKind::ModifiedHudgin, |p, x, y| {
            (
                p(x + 1.0, y + 0.5) - p(x, y + 0.5),
                p(x + 0.5, y + 1.0) - p(x + 0.5, y),
            )
        }),
        (FilterKind::Fried, |p, x, y| {
            (
                0.5 * (p(x + 1.0, y) - p(x, y) + p(x + 1.0, y + 1.0) - p(x, y + 1.0)),
                0.5 * (p(x, y + 1.0) - p(x, y) + p(x + 1.0, y + 1.0) - p(x + 1.0, y)),
            )
        }),
    ];
    for (kind, op) in cases {
        let (sx, sy) = model_slopes(kind, &grid, &phase);
        let mut worst = 0.0f64;
        for k in 0..n * n {
            let (ex, ey) = op(&phi, (k % n) as f64, (k / n) as f64);
            worst = worst.max((sx[k] - ex).abs()).max((sy[k] - ey).abs());
        }
        assert!(worst < 1e-10, "{kind:?}: largest error {worst:e}");
    }
}

#[test]
fn rigaut_model_matches_geometric_sh_within_the_sinc_gap() {
    // Single Fourier modes on a periodic square, sampled P pixels per lenslet. The geometric SH
    // averages P pixel rows where the model has the continuous average sinc(d f): their ratio
    // P-average/sinc is the only difference, largest at the band edge.
    let (nl, p, d) = (16usize, 6usize, 0.2);
    let grid = ReconGrid::new(nl, 0, d).unwrap();
    let pupil = Array2::from_elem((nl * p, nl * p), 1.0);
    let p_avg = |f: f64| {
        if f == 0.0 {
            1.0
        } else {
            (PI * f * d).sin() / (p as f64 * (PI * f * d / p as f64).sin())
        }
    };
    let mut largest_gap = 0.0f64;
    let mut largest_err = 0.0f64;
    for (kx, ky) in [
        (1i64, 0i64),
        (3, 2),
        (-5, 7),
        (7, -7),
        (2, -4),
        (0, 7),
        (7, 1),
    ] {
        let (fx, fy) = (kx as f64 / (nl as f64 * d), ky as f64 / (nl as f64 * d));
        let phi = |x: f64, y: f64| (2.0 * PI * (fx * x + fy * y) + 0.3).cos();
        let pix = Array2::from_shape_fn((nl * p, nl * p), |(i, j)| {
            phi(
                (j as f64 + 0.5) * d / p as f64,
                (i as f64 + 0.5) * d / p as f64,
            )
        });
        let (gx, gy) = geometric_slopes(&pix, &pupil, nl);
        let corner: Vec<f64> = (0..nl * nl)
            .map(|k| phi((k % nl) as f64 * d, (k / nl) as f64 * d))
            .collect();
        let (mx, my) = model_slopes(FilterKind::Rigaut, &grid, &corner);
        let gap_x = (p_avg(fy) / sinc(d * fy) - 1.0).abs();
        let gap_y = (p_avg(fx) / sinc(d * fx) - 1.0).abs();
        largest_gap = largest_gap.max(gap_x).max(gap_y);
        let amp_x = mx.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let amp_y = my.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for k in 0..nl * nl {
            let (ex, ey) = (gx[[k / nl, k % nl]] - mx[k], gy[[k / nl, k % nl]] - my[k]);
            assert!(
                ex.abs() <= gap_x * amp_x + 1e-10,
                "x slope ({kx},{ky}): {ex:e} > gap {gap_x:e}"
            );
            assert!(
                ey.abs() <= gap_y * amp_y + 1e-10,
                "y slope ({kx},{ky}): {ey:e} > gap {gap_y:e}"
            );
            largest_err = largest_err
                .max(ex.abs() / amp_x.max(1e-300))
                .max(ey.abs() / amp_y.max(1e-300));
        }
    }
    println!(
        "Rigaut vs geometric SH: largest relative error {largest_err:.4e}, sinc/P-average gap {largest_gap:.4e}"
    );
    assert!(largest_gap < 0.013, "band-edge gap for P = 6 is 1.2 %");
}

#[test]
fn least_squares_inverts_its_own_model_on_a_periodic_square() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = 20;
    let grid = ReconGrid::new(n, 0, 0.2).unwrap();
    let all = Array2::from_elem((n, n), true);
    for kind in [
        FilterKind::Hudgin,
        FilterKind::Fried,
        FilterKind::ModifiedHudgin,
        FilterKind::Rigaut,
    ] {
        // Real stencils (Hudgin, Fried) see the Nyquist row/column; the half-pitch shifted models
        // do not map it to real slopes, so their phases stay inside it.
        let nyq = matches!(kind, FilterKind::Hudgin | FilterKind::Fried);
        let modes = random_modes(n, 30, nyq, &mut rng);
        let mut phase: Vec<f64> = (0..n * n)
            .map(|k| eval_modes(&modes, n, (k % n) as f64, (k / n) as f64))
            .collect();
        remove_unseen(&mut phase, n, kind);
        let (sx, sy) = model_slopes(kind, &grid, &phase);
        let r = recon(&grid, &all, kind, &config(Extension::None, false));
        let mut s = r.make_scratch();
        r.reconstruct(&sx, &sy, &mut s);
        let mut out = vec![0.0; n * n];
        r.phase_grid(&mut s, &mut out);
        remove_unseen(&mut out, n, kind);
        let err = out
            .iter()
            .zip(&phase)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "{kind:?}: largest error {err:e}");
    }
}

/// Removes piston (and waffle for Fried) by projection.
fn remove_unseen(v: &mut [f64], n: usize, kind: FilterKind) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= m);
    if kind == FilterKind::Fried {
        let w = |k: usize| {
            if (k / n + k % n).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            }
        };
        let a = (0..v.len()).map(|k| v[k] * w(k)).sum::<f64>() / v.len() as f64;
        (0..v.len()).for_each(|k| v[k] -= a * w(k));
    }
}

fn pupil_case(nl: usize) -> (Array2<f64>, Array2<bool>) {
    let pupil = circular_pupil(nl * 6, 0.0);
    let valid = valid_from_pupil(&pupil, nl, 0.5);
    (pupil, valid)
}

#[test]
fn extensions_keep_measured_slopes_and_close_rows_and_columns() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (nl, w) = (20, 3);
    let (_, valid) = pupil_case(nl);
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let n = grid.n();
    let sx: Vec<f64> = (0..nl * nl).map(|_| rng.random_range(-1.0..1.0)).collect();
    let sy: Vec<f64> = (0..nl * nl).map(|_| rng.random_range(-1.0..1.0)).collect();
    let exts = [
        Extension::None,
        Extension::Hudgin,
        Extension::Edge,
        gerch(4),
    ];
    for ext in exts {
        for periodic in [false, true] {
            let r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
            let mut s = r.make_scratch();
            r.extend(&sx, &sy, &mut s);
            for m in 0..nl {
                for q in 0..nl {
                    if valid[[m, q]] {
                        let k = (m + w) * n + q + w;
                        assert_eq!(
                            s.sx[k],
                            sx[m * nl + q],
                            "{ext:?} changed an in-pupil x slope"
                        );
                        assert_eq!(
                            s.sy[k],
                            sy[m * nl + q],
                            "{ext:?} changed an in-pupil y slope"
                        );
                    }
                }
            }
            if periodic || ext == Extension::Edge {
                for i in 0..n {
                    let row: f64 = (0..n).map(|q| s.sx[i * n + q]).sum();
                    let col: f64 = (0..n).map(|m| s.sy[m * n + i]).sum();
                    assert!(
                        row.abs() < 1e-12 && col.abs() < 1e-12,
                        "{ext:?}: row/column sum {row:e} {col:e}"
                    );
                }
            }
        }
    }
}

#[test]
fn gerchberg_in_pupil_mismatch_falls_with_iterations() {
    // Curl-free input: slopes of a periodic band-limited phase through the same model.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (nl, w) = (20, 3);
    let (_, valid) = pupil_case(nl);
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let n = grid.n();
    let modes = random_modes(n, 25, false, &mut rng);
    let phase: Vec<f64> = (0..n * n)
        .map(|k| eval_modes(&modes, n, (k % n) as f64, (k / n) as f64))
        .collect();
    let (fx, fy) = model_slopes(FilterKind::Rigaut, &grid, &phase);
    let crop = |v: &[f64]| -> Vec<f64> {
        (0..nl * nl)
            .map(|k| v[(k / nl + w) * n + k % nl + w])
            .collect()
    };
    let (sx, sy) = (crop(&fx), crop(&fy));
    let mut last = f64::INFINITY;
    let mut history = Vec::new();
    for it in 0..=8 {
        let r = recon(&grid, &valid, FilterKind::Rigaut, &config(gerch(it), false));
        let mut s = r.make_scratch();
        r.extend(&sx, &sy, &mut s);
        // Project the extended slopes on the model's range and measure the in-pupil misfit.
        let ext_phase = least_squares_grid_phase(&grid, &s.sx, &s.sy);
        let (px, py) = model_slopes(FilterKind::Rigaut, &grid, &ext_phase);
        let mismatch: f64 = (0..n * n)
            .filter(|&k| r.mask()[k])
            .map(|k| (px[k] - s.sx[k]).powi(2) + (py[k] - s.sy[k]).powi(2))
            .sum();
        history.push(mismatch);
        assert!(
            mismatch <= last * (1.0 + 1e-9),
            "mismatch rose at iteration {it}: {history:?}"
        );
        last = mismatch;
    }
    assert!(
        history[8] < 0.2 * history[0],
        "mismatch barely fell: {history:?}"
    );
}

/// Least-squares phase on the grid from extended `N × N` slopes (Rigaut, no extension).
fn least_squares_grid_phase(grid: &ReconGrid, sx: &[f64], sy: &[f64]) -> Vec<f64> {
    let n = grid.n();
    let g = SampledModel::new(model(FilterKind::Rigaut).as_ref(), grid);
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut s = fft.make_scratch();
    let mut a: Vec<Complex64> = sx.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    let mut b: Vec<Complex64> = sy.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft.forward(&mut a, &mut s);
    fft.forward(&mut b, &mut s);
    let mut p: Vec<Complex64> = (0..n * n)
        .map(|k| {
            let g2 = g.gx[k].norm_sqr() + g.gy[k].norm_sqr();
            if g2 < 1e-12 {
                Complex64::new(0.0, 0.0)
            } else {
                (g.gx[k].conj() * a[k] + g.gy[k].conj() * b[k]) / (g2 * (n * n) as f64)
            }
        })
        .collect();
    fft.inverse(&mut p, &mut s);
    p.iter().map(|z| z.re).collect()
}

/// The 20×20 test case: slopes x, y, valid mask, pupil, true phase.
type TestVectorInputs = (
    Array2<f64>,
    Array2<f64>,
    Array2<bool>,
    Array2<f64>,
    Array2<f64>,
);

fn test_vector_inputs() -> TestVectorInputs {
    let dir = "reconstructor-20x20";
    (
        load_npy(&format!("{dir}/slopes_x.npy")),
        load_npy(&format!("{dir}/slopes_y.npy")),
        load_npy(&format!("{dir}/valid.npy")).mapv(|v| v != 0.0),
        load_npy(&format!("{dir}/pupil.npy")),
        load_npy(&format!("{dir}/phase_true.npy")),
    )
}

#[test]
fn matches_the_independent_20x20_test_vectors() {
    let dir = "reconstructor-20x20";
    let (sx, sy, valid, pupil, truth) = test_vector_inputs();
    // Our geometric SH and valid mask reproduce theirs.
    let (gx, gy) = geometric_slopes(&truth, &pupil, 20);
    let (_, our_valid) = pupil_case(20);
    assert_eq!(our_valid, valid, "valid-lenslet masks differ");
    let slope_err = (0..400)
        .filter(|&k| valid[[k / 20, k % 20]])
        .map(|k| {
            let (m, q) = (k / 20, k % 20);
            (gx[[m, q]] - sx[[m, q]])
                .abs()
                .max((gy[[m, q]] - sy[[m, q]]).abs())
        })
        .fold(0.0, f64::max);
    assert!(
        slope_err < 1e-10,
        "geometric slopes differ by {slope_err:e}"
    );
    let cases: Vec<(&str, Extension, usize, bool, f64)> = vec![
        (
            "phase_none_w3_noperiodic_it0",
            Extension::None,
            3,
            false,
            32.760898857767636,
        ),
        (
            "phase_none_w3_periodic_it0",
            Extension::None,
            3,
            true,
            3.000039122331691,
        ),
        (
            "phase_hudgin_w3_periodic_it0",
            Extension::Hudgin,
            3,
            true,
            0.9832339298167107,
        ),
        (
            "phase_hudgin_w6_periodic_it0",
            Extension::Hudgin,
            6,
            true,
            1.0542981593909924,
        ),
        (
            "phase_edge_w3_periodic_it0",
            Extension::Edge,
            3,
            true,
            2.9237240176324995,
        ),
        (
            "phase_gerchberg_w3_periodic_it2",
            gerch(2),
            3,
            true,
            1.3134496234234103,
        ),
        (
            "phase_gerchberg_w6_periodic_it6",
            gerch(6),
            6,
            true,
            0.6595288402136115,
        ),
        (
            "phase_gerchberg_w6_noperiodic_it6",
            gerch(6),
            6,
            false,
            0.9113058490912416,
        ),
    ];
    for (file, ext, w, periodic, their_var) in cases {
        let grid = ReconGrid::new(20, w, 0.2).unwrap();
        let r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
        let ours = r.reconstruct_pupil(&sx, &sy);
        let theirs = load_npy(&format!("{dir}/{file}.npy"));
        let diff = masked_residual_var(&ours, &theirs, &pupil).sqrt();
        let var = masked_residual_var(&ours, &truth, &pupil);
        println!(
            "{file}: rms difference to the test vector {diff:.3e} rad, residual {var:.6} rad² (theirs {their_var:.6})"
        );
        assert!(diff < 1e-8, "{file}: rms difference {diff:e} rad");
        assert!(
            (var - their_var).abs() < 1e-8 * their_var.max(1.0),
            "{file}: residual {var} vs {their_var}"
        );
    }
}

#[test]
fn von_karman_residuals_order_the_extensions() {
    // 40×40 circular pupil, noise-free geometric SH of von Kármán phase; mean over screens.
    let (nl, p, d) = (40, 6, 0.2);
    let (pupil, valid) = pupil_case(nl);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let screens: Vec<Array2<f64>> = (0..3)
        .map(|_| {
            let s = PhaseScreen::von_karman(512, d / p as f64, 0.15, 30.0, true, &mut rng);
            s.phase_rad
                .slice(ndarray::s![..nl * p, ..nl * p])
                .to_owned()
        })
        .collect();
    let slopes: Vec<_> = screens
        .iter()
        .map(|s| geometric_slopes(s, &pupil, nl))
        .collect();
    let residual = |ext: Extension, w: usize, periodic: bool| -> f64 {
        let grid = ReconGrid::new(nl, w, d).unwrap();
        let r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
        screens
            .iter()
            .zip(&slopes)
            .map(|(s, (sx, sy))| masked_residual_var(&r.reconstruct_pupil(sx, sy), s, &pupil))
            .sum::<f64>()
            / screens.len() as f64
    };
    println!(
        "residual variance [rad² at the screen wavelength], mean of 3 screens, r0 = 0.15 m, L0 = 30 m"
    );
    println!(
        "{:>10} {:>9} {:>9} {:>9} {:>9}",
        "case", "w3 per", "w3 noper", "w6 per", "w6 noper"
    );
    for it in 0..=10 {
        let e = gerch(it);
        println!(
            "{:>10} {:>9.4} {:>9.4} {:>9.4} {:>9.4}",
            format!("gerch {it}"),
            residual(e, 3, true),
            residual(e, 3, false),
            residual(e, 6, true),
            residual(e, 6, false)
        );
    }
    for (name, e) in [("hudgin", Extension::Hudgin), ("edge", Extension::Edge)] {
        println!(
            "{:>10} {:>9.4} {:>9.4} {:>9.4} {:>9.4}",
            name,
            residual(e, 3, true),
            residual(e, 3, false),
            residual(e, 6, true),
            residual(e, 6, false)
        );
    }
    for w in [3, 6] {
        let g10 = residual(gerch(10), w, true);
        let hud = residual(Extension::Hudgin, w, true);
        let zero = residual(Extension::None, w, false);
        assert!(
            g10 < hud,
            "window {w}: Gerchberg 10 it {g10} not below Hudgin {hud}"
        );
        assert!(
            hud < 0.2 * zero,
            "window {w}: Hudgin {hud} not far below zero padding {zero}"
        );
        let g: Vec<f64> = (0..=3).map(|it| residual(gerch(it), w, true)).collect();
        assert!(
            g[1] < g[0] && g[2] < g[1],
            "window {w}: Gerchberg residual does not fall: {g:?}"
        );
    }
}

#[test]
fn noise_propagation_exact_matches_monte_carlo() {
    let (nl, w) = (20, 3);
    let (_, valid) = pupil_case(nl);
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (ext, periodic) in [
        (Extension::Hudgin, true),
        (gerch(3), true),
        (gerch(3), false),
    ] {
        let r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
        let exact = noise_propagation_exact(&r);
        let mc = noise_propagation_monte_carlo(&r, 400, &mut rng);
        println!("η {ext:?} periodic={periodic}: exact {exact:.4}, Monte Carlo {mc:.4}");
        assert!(
            (mc / exact - 1.0).abs() < 0.03,
            "{ext:?}: exact {exact} vs MC {mc}"
        );
    }
}

#[test]
fn mvm_agrees_with_fourier_least_squares_on_a_periodic_square() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 12;
    let grid = ReconGrid::new(n, 0, 0.2).unwrap();
    let all = Array2::from_elem((n, n), true);
    for kind in [FilterKind::Hudgin, FilterKind::Fried] {
        let mvm = MvmReconstructor::new(
            model(kind).as_ref(),
            &grid,
            &all,
            PhasePoints::FullGrid,
            1e-10,
        )
        .unwrap();
        let fourier = recon(&grid, &all, kind, &config(Extension::None, false));
        let sx: Vec<f64> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let sy: Vec<f64> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let slopes =
            faer::Mat::<f64>::from_fn(
                2 * n * n,
                1,
                |i, _| if i < n * n { sx[i] } else { sy[i - n * n] },
            );
        let mut phi = faer::Mat::<f64>::zeros(n * n, 1);
        mvm.apply(&slopes, &mut phi);
        let mut a: Vec<f64> = (0..n * n).map(|i| phi[(i, 0)]).collect();
        let mut s = fourier.make_scratch();
        fourier.reconstruct(&sx, &sy, &mut s);
        let mut b = vec![0.0; n * n];
        fourier.phase_grid(&mut s, &mut b);
        remove_unseen(&mut a, n, kind);
        remove_unseen(&mut b, n, kind);
        let err = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-8, "{kind:?}: MVM and Fourier LS differ by {err:e}");
    }
}

#[test]
fn periodic_condition_writes_only_the_last_column_and_row() {
    let n = 8;
    let mut sx: Vec<f64> = (0..n * n).map(|k| k as f64).collect();
    let mut sy = sx.clone();
    let (ox, oy) = (sx.clone(), sy.clone());
    periodic_condition(&mut sx, &mut sy, n);
    for k in 0..n * n {
        if k % n != n - 1 {
            assert_eq!(sx[k], ox[k]);
        }
        if k / n != n - 1 {
            assert_eq!(sy[k], oy[k]);
        }
    }
    let _ = signed_index(0, n);
}

/// The packed real Gerchberg iterate equals the complex one at one iteration and stays within a
/// small fraction of its residual beyond; the f32 reconstructor matches the f64 one to ~1e−6 of
/// the phase (the accuracy cost of the real-time precision, reported by the bench).
#[test]
fn real_iterate_and_f32_track_the_reference_path() {
    let (sx, sy, valid, pupil, truth) = test_vector_inputs();
    let cfg = |ext: Extension, periodic, iterate| {
        let extension = match ext {
            Extension::Gerchberg { iterations, .. } => Extension::Gerchberg {
                iterations,
                iterate,
            },
            other => other,
        };
        config(extension, periodic)
    };
    let rigaut = model(FilterKind::Rigaut);
    for (w, it, periodic) in [(3, 2, true), (6, 6, true), (6, 6, false)] {
        let grid = ReconGrid::new(20, w, 0.2).unwrap();
        let ext = gerch(it);
        let run = |iterate| {
            FourierReconstructor::new(&grid, &valid, rigaut.as_ref(), &cfg(ext, periodic, iterate))
                .unwrap()
                .reconstruct_pupil(&sx, &sy)
        };
        let (c, r) = (run(GerchbergIterate::Complex), run(GerchbergIterate::Real));
        let (vc, vr) = (
            masked_residual_var(&c, &truth, &pupil),
            masked_residual_var(&r, &truth, &pupil),
        );
        let diff = masked_residual_var(&c, &r, &pupil).sqrt();
        println!(
            "w{w} it{it} periodic {periodic}: residual complex {vc:.6}, real {vr:.6} rad², rms difference {diff:.2e} rad"
        );
        assert!((vr - vc).abs() < 2e-3 * vc, "residuals {vr} vs {vc}");
        assert!(
            diff < 0.05 * vc.sqrt(),
            "difference {diff} vs residual rms {}",
            vc.sqrt()
        );
    }
    // One iteration: the two routines themselves (the reconstructor runs the packed one for both).
    let grid = ReconGrid::new(20, 3, 0.2).unwrap();
    let plain = recon(
        &grid,
        &valid,
        FilterKind::Rigaut,
        &cfg(Extension::None, false, GerchbergIterate::Complex),
    );
    let mut s = plain.make_scratch();
    plain.extend(sx.as_slice().unwrap(), sy.as_slice().unwrap(), &mut s);
    let n = grid.n();
    let mask = gerchberg::MaskIndex::new(plain.mask());
    let proj = gerchberg::GerchbergProjector::new(&SampledModel::new(rigaut.as_ref(), &grid));
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut g = gerchberg::GerchbergScratch::new(n);
    let mut fs = fft.make_scratch();
    let plan = gerchberg::GerchbergPlan {
        mask: &mask,
        input_rows: 0..n,
        projector: &proj,
        fft: &fft,
    };
    let (mut cx, mut cy) = (s.sx.clone(), s.sy.clone());
    gerchberg::gerchberg_complex(
        &mut cx,
        &mut cy,
        gerchberg::Stop::After(1),
        &plan,
        &mut g,
        &mut fs,
    );
    let (mut rx, mut ry) = (s.sx.clone(), s.sy.clone());
    gerchberg::gerchberg_real(
        &mut rx,
        &mut ry,
        gerchberg::Stop::After(1),
        &plan,
        &mut g,
        &mut fs,
    );
    let worst = (0..n * n)
        .map(|k| (cx[k] - rx[k]).abs().max((cy[k] - ry[k]).abs()))
        .fold(0.0, f64::max);
    println!("one iteration: complex vs real routine, largest slope difference {worst:.2e} rad");
    assert!(worst < 1e-12, "one iteration: routines differ by {worst:e}");
    let moved = (0..n * n)
        .filter(|&k| plain.mask()[k] && rx[k] != s.sx[k])
        .count();
    assert_eq!(moved, 0, "the real iterate changed measured slopes");
    let sx32 = sx.mapv(|v| v as f32);
    let sy32 = sy.mapv(|v| v as f32);
    for (ext, periodic, iterate) in [
        (Extension::None, true, GerchbergIterate::Complex),
        (Extension::Hudgin, true, GerchbergIterate::Complex),
        (Extension::Edge, true, GerchbergIterate::Complex),
        (gerch(2), false, GerchbergIterate::Complex),
        (gerch(6), true, GerchbergIterate::Real),
    ] {
        let grid = ReconGrid::new(20, 3, 0.2).unwrap();
        let c = cfg(ext, periodic, iterate);
        let p64 = FourierReconstructor::<f64>::new(&grid, &valid, rigaut.as_ref(), &c)
            .unwrap()
            .reconstruct_pupil(&sx, &sy);
        let p32 = FourierReconstructor::<f32>::new(&grid, &valid, rigaut.as_ref(), &c)
            .unwrap()
            .reconstruct_pupil(&sx32, &sy32)
            .mapv(|v| v as f64);
        let rel = masked_residual_var(&p32, &p64, &pupil).sqrt()
            / masked_residual_var(&p64, &(&p64 * 0.0), &pupil).sqrt();
        println!("f32 vs f64, {ext:?} periodic {periodic} {iterate:?}: relative rms {rel:.2e}");
        assert!(rel < 1e-5, "{ext:?}: f32 relative error {rel:e}");
    }
}

/// The transposed-layout transforms are the plain 2-D DFT, transposed.
#[test]
fn transposed_transforms_match_the_plain_ones() {
    let n = 12;
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut s = fft.make_scratch();
    let x: Vec<Complex64> = (0..n * n)
        .map(|k| Complex64::new((k as f64 * 0.37).sin(), (k as f64 * 0.11).cos()))
        .collect();
    let mut plain = x.clone();
    fft.forward(&mut plain, &mut s);
    let (mut a, mut t) = (x.clone(), vec![Complex64::new(0.0, 0.0); n * n]);
    fft.forward_transposed(&mut a, &mut t, &mut s);
    for p in 0..n {
        for q in 0..n {
            assert!((t[q * n + p] - plain[p * n + q]).norm() < 1e-12);
        }
    }
    let mut back = vec![Complex64::new(0.0, 0.0); n * n];
    fft.inverse_transposed(&mut t, &mut back, &mut s);
    for k in 0..n * n {
        assert!((back[k] / (n * n) as f64 - x[k]).norm() < 1e-12);
    }
}

/// Buffers carry nothing from one frame to the next: after a frame of junk, the same slopes give
/// bit-for-bit the phase of fresh buffers — for every extension, both iterates, both loop stages
/// (Fourier and MVM) behind the loop's `Reconstructor` interface (RustFFT's dirty-scratch check).
#[test]
fn a_reused_scratch_gives_the_fresh_result() {
    use fourier_ao::reconstruct::mvm::MvmStage;
    use fourier_ao::reconstruct::{FourierStage, Reconstructor};
    let (sx, sy, valid, _, _) = test_vector_inputs();
    let (sx, sy) = (sx.as_slice().unwrap(), sy.as_slice().unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut junk = || -> Vec<f64> { (0..400).map(|_| rng.random_range(-5.0..5.0)).collect() };
    let (jx, jy) = (junk(), junk());
    let grid = ReconGrid::new(20, 3, 0.2).unwrap();
    let side = 20 * P;
    let real3 = Extension::Gerchberg {
        iterations: 3,
        iterate: GerchbergIterate::Real,
    };
    let mut stages: Vec<(String, Box<dyn Reconstructor>)> = Vec::new();
    for ext in [
        Extension::None,
        Extension::Hudgin,
        Extension::Edge,
        gerch(3),
        real3,
    ] {
        for periodic in [false, true] {
            let r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
            stages.push((
                format!("{ext:?} periodic={periodic}"),
                Box::new(FourierStage::new(Arc::new(r))),
            ));
        }
    }
    let mvm = MvmReconstructor::new(
        model(FilterKind::Rigaut).as_ref(),
        &ReconGrid::new(20, 1, 0.2).unwrap(),
        &valid,
        PhasePoints::PupilCorners,
        1e-3,
    )
    .unwrap();
    stages.push((
        "mvm".into(),
        Box::new(MvmStage::new(
            Arc::new(mvm),
            &ReconGrid::new(20, 1, 0.2).unwrap(),
            &valid,
            P,
        )),
    ));
    for (name, mut used) in stages {
        let mut fresh = used.fresh();
        let (mut a, mut b) = (vec![0.0; side * side], vec![0.0; side * side]);
        used.reconstruct(&jx, &jy);
        used.phase_pupil(&mut a);
        used.reconstruct(sx, sy);
        used.phase_pupil(&mut a);
        fresh.reconstruct(sx, sy);
        fresh.phase_pupil(&mut b);
        assert!(a == b, "{name}: a reused scratch changed the result");
        assert_eq!(used.extended_slopes(), fresh.extended_slopes(), "{name}");
    }
}

/// The half-plane inverse equals the real part of the complex inverse on a spectrum that is not
/// Hermitian (as the filter's Nyquist lines make it), for every row range: all rows, an odd count,
/// one row, none.
#[test]
fn half_plane_inverse_is_the_real_part_of_the_complex_one() {
    use fourier_ao::fft::HalfInverse;
    for n in [8, 12, 48] {
        let mut planner = FftPlanner::new();
        let fft = Fft2::new(n, &mut planner);
        let half = HalfInverse::new(n, &mut planner);
        let (mut fs, mut hs) = (fft.make_scratch(), half.make_scratch());
        let x: Vec<Complex64> = (0..n * n)
            .map(|k| Complex64::new((k as f64 * 0.37).sin(), (k as f64 * 0.11).cos()))
            .collect();
        let (mut a, mut full) = (x.clone(), vec![Complex64::new(0.0, 0.0); n * n]);
        fft.inverse_transposed(&mut a, &mut full, &mut fs);
        let scale = full.iter().map(|z| z.re.abs()).fold(0.0, f64::max);
        for rows in [0..n, 1..n - 2, 3..4, 2..2] {
            let mut out = vec![f64::NAN; n * n];
            half.re_idft_rows(&x, rows.clone(), &mut out, &mut hs);
            for (k, (&o, z)) in out.iter().zip(&full).enumerate() {
                if rows.contains(&(k / n)) {
                    assert!((o - z.re).abs() < 1e-12 * scale, "n={n} {rows:?} k={k}");
                } else {
                    assert!(o.is_nan(), "n={n} {rows:?}: row {} written", k / n);
                }
            }
        }
    }
}

/// The real-time path (`reconstruct_valid_points`: half-plane filter and inverse) gives the phase
/// of `reconstruct` + `phase_valid_points` up to rounding, for every extension, in f64 and f32,
/// with and without a Gerchberg re-insertion mask, and `phase_grid` matches the complex inverse
/// of the spectrum.
#[test]
fn the_real_time_path_matches_the_spectrum_path() {
    let (sx, sy, valid, _, _) = test_vector_inputs();
    let (sx, sy) = (sx.as_slice().unwrap(), sy.as_slice().unwrap());
    let grid = ReconGrid::new(20, 3, 0.2).unwrap();
    let trusted = Array2::from_shape_fn(valid.dim(), |(i, j)| {
        valid[[i, j]] && !(i + 2 * j).is_multiple_of(5)
    });
    let n = grid.n();
    let real2 = Extension::Gerchberg {
        iterations: 2,
        iterate: GerchbergIterate::Real,
    };
    for ext in [
        Extension::None,
        Extension::Hudgin,
        Extension::Edge,
        gerch(2),
        real2,
    ] {
        for (periodic, masked) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
            let mut r32 = FourierReconstructor::<f32>::new(
                &grid,
                &valid,
                model(FilterKind::Rigaut).as_ref(),
                &config(ext, periodic),
            )
            .unwrap();
            if masked {
                r = r.with_gerchberg_mask(&trusted).unwrap();
                r32 = r32.with_gerchberg_mask(&trusted).unwrap();
            }
            let mut s = r.make_scratch();
            r.reconstruct(sx, sy, &mut s);
            let mut slow = vec![0.0; r.n_valid()];
            r.phase_valid_points(&mut s, &mut slow);
            let mut g = vec![0.0; n * n];
            r.phase_grid(&mut s, &mut g);
            let (mut t, mut spectrum_inverse) =
                (s.spectrum.clone(), vec![Complex64::new(0.0, 0.0); n * n]);
            Fft2::new(n, &mut FftPlanner::new()).inverse_transposed(
                &mut t,
                &mut spectrum_inverse,
                &mut Fft2::new(n, &mut FftPlanner::new()).make_scratch(),
            );
            let mut fast = vec![0.0; r.n_valid()];
            r.reconstruct_valid_points(sx, sy, &mut r.make_scratch(), &mut fast);
            let scale = slow.iter().map(|v: &f64| v.abs()).fold(0.0, f64::max);
            let err = |a: &[f64], b: &[f64]| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
            };
            let case = format!("{ext:?} periodic {periodic} masked {masked}");
            assert!(err(&fast, &slow) < 1e-12 * scale, "{case}");
            let re: Vec<f64> = spectrum_inverse.iter().map(|z| z.re).collect();
            assert!(err(&g, &re) < 1e-12 * scale, "{case}: phase_grid");
            let (x32, y32): (Vec<f32>, Vec<f32>) = (
                sx.iter().map(|&v| v as f32).collect(),
                sy.iter().map(|&v| v as f32).collect(),
            );
            let mut f32_out = vec![0.0f32; r32.n_valid()];
            r32.reconstruct_valid_points(&x32, &y32, &mut r32.make_scratch(), &mut f32_out);
            let f32_err = f32_out
                .iter()
                .zip(&slow)
                .map(|(&a, b)| (a as f64 - b).abs())
                .fold(0.0, f64::max);
            assert!(f32_err < 1e-5 * scale, "{case}: f32 {f32_err:e}");
        }
    }
}

/// The frame's shortcuts — the first pass of the forward transform skipping the rows the
/// extension leaves at zero, the real Gerchberg iterate transformed as it is left packed (its
/// periodic cells re-packed), the first Gerchberg transform on the pupil's rows — give exactly the
/// spectrum of the plain path (`extend`, then `spectrum_from_extended`: every row packed and
/// transformed), for every extension, with and without the periodic condition and a Gerchberg
/// re-insertion mask smaller than the valid one.
#[test]
fn the_frame_shortcuts_give_the_plain_spectrum() {
    let (sx, sy, valid, _, _) = test_vector_inputs();
    let (sx, sy) = (sx.as_slice().unwrap(), sy.as_slice().unwrap());
    let grid = ReconGrid::new(20, 3, 0.2).unwrap();
    // The valid lenslets with all four neighbours valid.
    let trusted = Array2::from_shape_fn(valid.dim(), |(i, j)| {
        let at = |i: usize, j: usize| valid.get((i, j)).copied().unwrap_or(false);
        at(i, j) && i > 0 && j > 0 && at(i - 1, j) && at(i + 1, j) && at(i, j - 1) && at(i, j + 1)
    });
    let real = |iterations| Extension::Gerchberg {
        iterations,
        iterate: GerchbergIterate::Real,
    };
    for ext in [
        Extension::None,
        Extension::Hudgin,
        Extension::Edge,
        gerch(1),
        gerch(2),
        real(2),
        real(3),
    ] {
        for periodic in [false, true] {
            for masked in [false, true] {
                let mut r = recon(&grid, &valid, FilterKind::Rigaut, &config(ext, periodic));
                if masked {
                    r = r.with_gerchberg_mask(&trusted).unwrap();
                }
                let (mut fast, mut plain) = (r.make_scratch(), r.make_scratch());
                // A scratch used before, by another frame, as in a loop.
                r.reconstruct(sy, sx, &mut fast);
                r.reconstruct(sx, sy, &mut fast);
                r.extend(sx, sy, &mut plain);
                r.spectrum_from_extended(&mut plain);
                let case = format!("{ext:?} periodic {periodic} masked {masked}");
                assert!(fast.sx == plain.sx && fast.sy == plain.sy, "{case}: slopes");
                assert!(fast.spectrum == plain.spectrum, "{case}: spectrum");
            }
        }
    }
}

/// The extensions on precomputed lines and the blocked sums of the periodic condition give
/// bit for bit what a plain scan of the mask and one fold per line give, on a pupil with interior
/// holes (central obstruction, a missing column of lenslets).
#[test]
fn extensions_on_lines_match_a_plain_scan_bit_for_bit() {
    use fourier_ao::reconstruct::extension::{edge_correction, hudgin_extension};
    let n = 26;
    let mask: Vec<bool> = (0..n * n)
        .map(|k| {
            let (m, q) = ((k / n) as f64 - 12.5, (k % n) as f64 - 12.5);
            let r = (m * m + q * q).sqrt();
            (3.0..10.5).contains(&r) && k % n != 15
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut draw = || -> Vec<f64> {
        (0..n * n)
            .map(|k| {
                if mask[k] {
                    rng.random_range(-1.0..1.0)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let (sx0, sy0) = (draw(), draw());
    let span = |f: &dyn Fn(usize) -> bool| -> Option<(usize, usize)> {
        let first = (0..n).find(|&i| f(i))?;
        Some((first, (0..n).rev().find(|&i| f(i)).unwrap()))
    };
    // Plain references: scan the mask per frame, one fold per line.
    let (mut ex, mut ey) = (sx0.clone(), sy0.clone());
    for row in 0..n {
        if let Some((l, r)) = span(&|q| mask[row * n + q]) {
            let t = -0.5
                * (l..=r)
                    .filter(|&q| mask[row * n + q])
                    .fold(0.0, |a, q| a + ex[row * n + q]);
            ex[row * n + l - 1] = t;
            ex[row * n + r + 1] = t;
        }
    }
    for col in 0..n {
        if let Some((t0, b)) = span(&|m| mask[m * n + col]) {
            let t = -0.5
                * (t0..=b)
                    .filter(|&m| mask[m * n + col])
                    .fold(0.0, |a, m| a + ey[m * n + col]);
            ey[(t0 - 1) * n + col] = t;
            ey[(b + 1) * n + col] = t;
        }
    }
    for row in 0..n {
        ex[row * n + n - 1] = -(0..n - 1).fold(0.0, |a, q| a + ex[row * n + q]);
    }
    for col in 0..n {
        ey[(n - 1) * n + col] = -(0..n - 1).fold(0.0, |a, m| a + ey[m * n + col]);
    }
    let (mut sx, mut sy) = (sx0.clone(), sy0.clone());
    edge_correction(&mut sx, &mut sy, &mask, n);
    periodic_condition(&mut sx, &mut sy, n);
    assert!(
        sx.iter().zip(&ex).all(|(a, b)| a.to_bits() == b.to_bits()),
        "edge + periodic, x"
    );
    assert!(
        sy.iter().zip(&ey).all(|(a, b)| a.to_bits() == b.to_bits()),
        "edge + periodic, y"
    );
    // Hudgin: the first/last valid value of each column (x) and row (y) copied outwards.
    let (mut hx, mut hy) = (sx0.clone(), sy0.clone());
    for col in 0..n {
        if let Some((t0, b)) = span(&|m| mask[m * n + col]) {
            let (a, z) = (hx[t0 * n + col], hx[b * n + col]);
            (0..t0).for_each(|m| hx[m * n + col] = a);
            (b + 1..n).for_each(|m| hx[m * n + col] = z);
        }
    }
    for row in 0..n {
        if let Some((l, r)) = span(&|q| mask[row * n + q]) {
            let (a, z) = (hy[row * n + l], hy[row * n + r]);
            (0..l).for_each(|q| hy[row * n + q] = a);
            (r + 1..n).for_each(|q| hy[row * n + q] = z);
        }
    }
    let (mut sx, mut sy) = (sx0.clone(), sy0.clone());
    hudgin_extension(&mut sx, &mut sy, &mask, n);
    assert_eq!(sx, hx);
    assert_eq!(sy, hy);
}

#[test]
fn a_final_filter_factor_scales_the_phase_and_leaves_the_gerchberg_extension_as_it_is() {
    // pyramid.md §4: optical-gain compensation is one multiply in the final filter; the Gerchberg
    // projector, built from the model, does not see it.
    let nl = 16;
    let grid = ReconGrid::new(nl, 4, 0.5).unwrap();
    let c = nl as f64 / 2.0;
    let valid = Array2::from_shape_fn((nl, nl), |(i, j)| {
        (i as f64 + 0.5 - c).hypot(j as f64 + 0.5 - c) < c - 0.3
    });
    let r = recon(&grid, &valid, FilterKind::Rigaut, &config(gerch(2), false));
    let mut rng = ChaCha8Rng::seed_from_u64(40);
    let mut draw = || -> Vec<f64> { (0..nl * nl).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let (sx, sy) = (draw(), draw());
    let n = grid.n();
    let run = |r: &FourierReconstructor| {
        let mut s = r.make_scratch();
        let mut out = vec![0.0; r.n_valid()];
        r.reconstruct_valid_points(&sx, &sy, &mut s, &mut out);
        (out, s.sx.clone(), s.sy.clone())
    };
    let (base, bx, by) = run(&r);
    let (same, _, _) = run(&r.with_final_filter_factor(&vec![1.0; n * n]));
    assert_eq!(base, same, "a unit factor is the filter as built");
    let (doubled, dx, dy) = run(&r.with_final_filter_factor(&vec![2.0; n * n]));
    assert_eq!((bx, by), (dx, dy), "the extended slopes do not change");
    let rms = (base.iter().map(|v| v * v).sum::<f64>() / base.len() as f64).sqrt();
    for (a, b) in base.iter().zip(&doubled) {
        assert!((b - 2.0 * a).abs() < 1e-12 * rms, "{b} against 2 × {a}");
    }
}
