//! Non-Cartesian mirrors (issue 40; reference `non-cartesian-dm.md` §4): lattice counts, the
//! M4-like layout's invariants, the flat-command gain, the projections of a tilt, a poke through
//! the SH and the FTR back to its actuator, the aligned lattice's unseen mode pair under a
//! Cartesian SH (gone when the lattice is clocked), seam slaving and trimming, and bad input.

use fourier_ao::correct::calibration::InteractionMatrix;
use fourier_ao::correct::dm::layout::{m4_like_lattice, triangular_lattice};
use fourier_ao::correct::dm::{
    ActuatorLayout, DmProjection, LatticeCorrector, LatticeDm, LatticeSpec, Mirror, Petals,
};
use fourier_ao::optics::{PupilShape, circular_pupil};
use fourier_ao::reconstruct::{
    FourierConfig, FourierReconstructor, FourierStage, ReconGrid, Reconstructor, ShackHartmannModel,
};
use fourier_ao::wfs::{GeometricSh, LensletGeometry, Slopes, WaveFrontSensor};
use ndarray::Array2;
use rand::SeedableRng;
use std::sync::Arc;

/// Equal density with a 0.2 m square grid: `a = d·√(2/√3)` (reference §0).
const TRI_PITCH_M: f64 = 0.2149;

fn spec(layout: ActuatorLayout, coupling: f64) -> LatticeSpec {
    LatticeSpec {
        layout,
        coupling,
        margin_pitches: 1.0,
        slave_seams: false,
    }
}

fn triangular(rotation_deg: f64) -> ActuatorLayout {
    ActuatorLayout::Triangular {
        pitch_m: TRI_PITCH_M,
        rotation_deg,
    }
}

#[test]
fn lattice_counts_match_the_reference() {
    // §4.1: a lattice point at the centre, r ≤ R + 1e-9.
    assert_eq!(triangular_lattice(0.2, 0.0, 4.0).len(), 1459);
    assert_eq!(triangular_lattice(0.2149, 0.0, 4.0).len(), 1261);
    assert_eq!(triangular_lattice(0.2149, 0.0, 4.0 + 0.2149).len(), 1393);
    assert_eq!(triangular_lattice(0.5, 0.0, 19.573).len(), 5563);
    // Clocking turns the lattice, not its count in a circle (to a few boundary points).
    let turned = triangular_lattice(0.2149, 15.0, 4.0).len() as i64;
    assert!((turned - 1261).abs() <= 12, "{turned}");
}

#[test]
fn m4_like_layout_keeps_its_invariants() {
    let p = 0.5;
    let pts = m4_like_lattice(p, 0.0, 19.5);
    let petals = Petals { rotation_deg: 0.0 };
    let mut per = [0usize; 6];
    for &(x, y) in &pts {
        per[petals.petal_at(x, y)] += 1;
    }
    assert!(per.iter().all(|&n| n == per[0]), "per petal {per:?}");
    let r_min = pts
        .iter()
        .map(|(x, y)| x.hypot(*y))
        .fold(f64::MAX, f64::min);
    assert!((r_min - p).abs() < 1e-9, "innermost ring at {r_min}");
    let seam_min = pts
        .iter()
        .map(|&(x, y)| petals.seam_distance(x, y).0)
        .fold(f64::MAX, f64::min);
    assert!((seam_min - p / 2.0).abs() < 1e-9, "seam rows at {seam_min}");
    // Nearest neighbour = p everywhere, across the seams too.
    let (mut within, mut across) = (f64::MAX, f64::MAX);
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            let d = (a.0 - b.0).hypot(a.1 - b.1);
            if petals.petal_at(a.0, a.1) == petals.petal_at(b.0, b.1) {
                within = within.min(d);
            } else {
                across = across.min(d);
            }
        }
    }
    assert!(
        (within - p).abs() < 1e-9 && (across - p).abs() < 1e-9,
        "{within} {across}"
    );
}

#[test]
fn elt_m4_like_mirror_counts_and_slaving() {
    let shape = PupilShape::Elt {
        spider_width_m: 0.51,
        rotation_deg: 0.0,
        supersample: 4,
    };
    let (n_px, extent) = (480, 40.0);
    let pupil = shape.transmission(n_px, extent);
    let layout = ActuatorLayout::M4Like {
        pitch_m: 0.5,
        rotation_deg: 0.0,
    };
    let dm = LatticeDm::new(&spec(layout.clone(), 0.3), &pupil, extent).unwrap();
    let groups = dm.petal_groups();
    let per: Vec<usize> = groups.iter().map(Vec::len).collect();
    let seam = dm
        .positions_m
        .iter()
        .filter(|&&(x, y)| dm.petals.unwrap().seam_distance(x, y).0 <= 0.5)
        .count();
    let slaved = LatticeDm::new(
        &LatticeSpec {
            slave_seams: true,
            ..spec(layout, 0.3)
        },
        &pupil,
        extent,
    )
    .unwrap();
    // Measured 5486 actuators (913–917 per petal), 372 within 0.5 m of a seam, 186 slaved
    // pairs (reference, COMPASS's pupil at D = 40: 5306, 885 per petal, 360 seam actuators).
    // The pixelised ELT pupil is not exactly 6-fold: petals agree to 0.5 %.
    let (lo, hi) = (per.iter().min().unwrap(), per.iter().max().unwrap());
    assert!((hi - lo) as f64 <= 0.005 * *hi as f64, "per petal {per:?}");
    // Each slaved pair is two seam actuators facing each other (OOPAO: 30 per petal side).
    let pairs = dm.n_actuators() - slaved.n_dof;
    assert!(
        pairs * 2 <= seam && pairs * 2 + 24 >= seam,
        "{pairs} pairs of {seam}"
    );
    // No influence function crosses a seam.
    let q = dm.petals.unwrap();
    for k in (0..dm.n_actuators()).step_by(37) {
        let (x, y) = dm.positions_m[k];
        for (dx, dy) in [(0.3, 0.0), (0.0, 0.3), (-0.3, 0.0), (0.0, -0.3)] {
            let (u, v) = (x + dx, y + dy);
            if q.petal_at(u, v) != dm.petal[k] {
                assert_eq!(dm.influence_at(k, u, v), 0.0);
            }
        }
    }
}

#[test]
fn flat_command_gain_of_the_triangular_lattice() {
    let pupil = circular_pupil(240, 0.0);
    let dm = LatticeDm::new(&spec(triangular(0.0), 0.3), &pupil, 8.0).unwrap();
    assert_eq!(dm.n_actuators(), 1393, "r ≤ 4 m + one pitch (§1)");
    assert!(
        (dm.flat_gain() / 3.0133 - 1.0).abs() < 1e-4,
        "{}",
        dm.flat_gain()
    );
}

/// rms of `a − b` over the pupil (and over r < R − 2d), relative to the rms of `b`.
fn relative_error(pupil: &Array2<f64>, a: &Array2<f64>, b: &Array2<f64>, inner: f64) -> f64 {
    let n = pupil.nrows() as f64;
    let (mut e, mut s) = (0.0, 0.0);
    for ((i, j), &w) in pupil.indexed_iter() {
        let r = ((i as f64 + 0.5 - n / 2.0).hypot(j as f64 + 0.5 - n / 2.0)) / (n / 2.0);
        if w > 0.0 && r < inner {
            e += (a[[i, j]] - b[[i, j]]).powi(2);
            s += b[[i, j]].powi(2);
        }
    }
    (e / s).sqrt()
}

#[test]
fn a_tilt_through_each_projection() {
    let pupil = circular_pupil(240, 0.0);
    let tilt = Array2::from_shape_fn((240, 240), |(_, j)| ((j as f64 + 0.5) / 30.0 - 4.0) * 1e-7);
    for projection in [
        DmProjection::LeastSquares,
        DmProjection::Sampling,
        DmProjection::Deconvolution,
    ] {
        let dm = LatticeDm::new(&spec(triangular(0.0), 0.3), &pupil, 8.0).unwrap();
        let mut c = LatticeCorrector::new(dm, &pupil, projection, false).unwrap();
        let a = c.project(&tilt).to_vec();
        let mut surface = Array2::zeros((240, 240));
        c.dm()
            .surface_m(&a, &mut Array2::zeros((0, 0)), &mut surface);
        let whole = relative_error(&pupil, &surface, &tilt, 1.0);
        let inner = relative_error(&pupil, &surface, &tilt, 1.0 - 2.0 * 0.2 / 4.0);
        // §4.3 (tri, c = 0.3): P1 0.20 % | 0.06 %, P2 1.3 % | 0.01 %, P3 1.1 % | 0.16 %;
        // measured 0.20 | 0.06, 1.33 | 0.02, 1.04 | 0.16.
        let (whole_max, inner_max) = match projection {
            DmProjection::LeastSquares => (0.005, 0.002),
            DmProjection::Sampling => (0.02, 0.002),
            _ => (0.02, 0.003),
        };
        assert!(
            whole < whole_max && inner < inner_max,
            "{projection:?}: whole {whole:.4}, inner {inner:.4}"
        );
    }
}

/// A geometric SH of `nl` lenslets over `pupil` (8 m, 6 px per lenslet).
fn sensor(pupil: &Array2<f64>, nl: usize) -> (LensletGeometry, GeometricSh) {
    let g = LensletGeometry::new(pupil, nl, 0.5).unwrap();
    let sh = GeometricSh::new(pupil, &g, WFS_M, 0.0);
    (g, sh)
}

const WFS_M: f64 = 0.55e-6;

/// The 40×40 geometric SH over a full 8 m square (6 px per lenslet) and its FTR (window 3).
fn full_square_ftr() -> (Array2<f64>, GeometricSh, FourierStage, ReconGrid) {
    let (nl, p) = (40, 6);
    let pupil = Array2::ones((nl * p, nl * p));
    let (g, sh) = sensor(&pupil, nl);
    let grid = ReconGrid::new(nl, 3, 0.2).unwrap();
    let model = ShackHartmannModel {
        samples_per_lenslet: p,
    };
    let plan = Arc::new(
        FourierReconstructor::new(&grid, &g.valid, &model, &FourierConfig::default()).unwrap(),
    );
    (pupil, sh, FourierStage::new(plan), grid)
}

/// `opd_m` through the SH and the FTR: the pupil-grid phase, radians at the WFS wavelength.
fn ftr_phase(
    sh: &mut GeometricSh,
    recon: &mut FourierStage,
    opd_m: &Array2<f64>,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Array2<f64> {
    let nl = sh.geometry().n_lenslets;
    let mut s = Slopes::zeros(nl);
    sh.measure(opd_m, rng, &mut s);
    let (sx, sy) = s.as_slices();
    recon.reconstruct(sx, sy);
    let mut est = Array2::zeros(opd_m.dim());
    recon.phase_pupil(est.as_slice_mut().unwrap());
    est
}

#[test]
fn a_poke_through_the_sh_and_the_ftr_comes_back() {
    // §4.5: 40×40 lenslets over a full square, c = 0.3, triangular at equal density; the poke
    // near the centre measured, reconstructed and projected by least squares.
    let (pupil, mut sh, mut recon, _) = full_square_ftr();
    for projection in [
        DmProjection::LeastSquares,
        DmProjection::Deconvolution,
        DmProjection::Sampling,
    ] {
        let dm = LatticeDm::new(&spec(triangular(0.0), 0.3), &pupil, 8.0).unwrap();
        let k = (0..dm.n_actuators())
            .min_by(|&a, &b| {
                let r = |k: usize| dm.positions_m[k].0.hypot(dm.positions_m[k].1 - 0.1);
                r(a).total_cmp(&r(b))
            })
            .unwrap();
        let stroke = 1e-7;
        let mut a = vec![0.0; dm.n_dof];
        a[k] = stroke;
        let mut opd = Array2::zeros(pupil.dim());
        dm.surface_m(&a, &mut Array2::zeros((0, 0)), &mut opd);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let est = ftr_phase(&mut sh, &mut recon, &opd, &mut rng)
            .mapv(|v| v * WFS_M / (2.0 * std::f64::consts::PI));
        let positions = dm.positions_m.clone();
        let mut c = LatticeCorrector::new(dm, &pupil, projection, false).unwrap();
        let back = c.project(&est);
        let poke = back[k] / stroke;
        let neighbour = (0..back.len())
            .filter(|&j| {
                let d = (positions[j].0 - positions[k].0).hypot(positions[j].1 - positions[k].1);
                d > 0.0 && d < 1.01 * TRI_PITCH_M
            })
            .map(|j| back[j] / stroke)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        // §4.5: P1 0.972, P3 0.908, P2 0.322 (reference, its own FTR); measured 0.995, 0.922,
        // 0.324: sampling recovers a third of a poke, it is not a control projection.
        let (lo, hi, near) = match projection {
            DmProjection::LeastSquares => (0.95, 1.02, 0.06),
            DmProjection::Deconvolution => (0.85, 0.98, 0.08),
            _ => (0.25, 0.40, 0.15),
        };
        assert!(
            (lo..=hi).contains(&poke) && neighbour < near,
            "{projection:?}: poke {poke:.3}, largest neighbour {neighbour:.3}"
        );
    }
}

/// Singular values of the push–pull interaction matrix over the largest, ascending.
fn sh_spectrum(layout: ActuatorLayout) -> Vec<f64> {
    let pupil = circular_pupil(240, 0.0);
    let (_, mut sh) = sensor(&pupil, 40);
    let dm = LatticeDm::new(&spec(layout, 0.3), &pupil, 8.0).unwrap();
    let im = InteractionMatrix::push_pull(&mut sh, &dm, 1e-8).unwrap();
    let mut s = im.matrix.singular_values().unwrap();
    let max = s[0];
    s.iter_mut().for_each(|v| *v /= max);
    s.reverse();
    s
}

#[test]
fn the_aligned_lattice_hides_a_mode_pair_that_clocking_removes() {
    // §3: rows parallel to the lenslet rows leave piston and a degenerate pair at the zone
    // edge M unseen; clocked by 15° only piston stays below 1 % of the largest singular value.
    let aligned = sh_spectrum(triangular(0.0));
    let clocked = sh_spectrum(triangular(15.0));
    // Measured: aligned 0.00136 (piston), 0.00270, 0.00272, then 0.0101; clocked 0.0019, then
    // 0.0117 (reference, 40×40: 0.0014, the pair at 0.0038, next 0.0146; clocked 0.0021, ≥ 0.012).
    let below = |s: &[f64]| s.iter().filter(|&&v| v < 1e-2).count();
    assert_eq!(below(&aligned), 3, "aligned {:?}", &aligned[..6]);
    assert!(
        (aligned[1] - aligned[2]).abs() < 0.02 * aligned[2],
        "pair {:?}",
        &aligned[..3]
    );
    assert_eq!(below(&clocked), 1, "clocked {:?}", &clocked[..6]);
}

#[test]
fn the_triangular_lattice_fits_turbulence_better_than_fried_at_equal_density() {
    // §3 / §4.6: LS fitting coefficient a_F, triangular/square = 0.95 ± 0.01 at c = 0.3
    // (reference: 8 m finite fit, 2.5 cm pixels). Here: 240-px pupil (3.3 cm), von Kármán
    // r0 0.15 m, L0 30 m, four screens, the same screens for both mirrors.
    use fourier_ao::atmosphere::PhaseScreen;
    use fourier_ao::correct::dm::{Dm, DmFit, ValidActuators, fitting_residual_variance};
    let pupil = circular_pupil(240, 0.0);
    let g = LensletGeometry::new(&pupil, 40, 0.5).unwrap();
    let fried = Dm::fried(&g.valid, 6, 0.2, 0.3, ValidActuators::Corners).unwrap();
    let fit = DmFit::new(&fried, &pupil, 1e-6).unwrap();
    let tri = LatticeDm::new(&spec(triangular(0.0), 0.3), &pupil, 8.0).unwrap();
    let mut c = LatticeCorrector::new(tri, &pupil, DmProjection::LeastSquares, false).unwrap();
    let (mut sq, mut tr) = (0.0, 0.0);
    for seed in 0..4 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let s = PhaseScreen::von_karman(960, 8.0 / 240.0, 0.15, 30.0, false, &mut rng);
        let ph = s
            .phase_rad
            .slice(ndarray::s![360..600, 360..600])
            .to_owned();
        sq += fitting_residual_variance(&fried, &fit, &pupil, &ph);
        let a = c.project(&ph).to_vec();
        let mut surf = Array2::zeros((240, 240));
        c.dm().surface_m(&a, &mut Array2::zeros((0, 0)), &mut surf);
        let res = &ph - &surf;
        let w = pupil.sum();
        let mean = (&res * &pupil).sum() / w;
        tr += (res.mapv(|v| (v - mean).powi(2)) * &pupil).sum() / w;
    }
    let k = (0.2f64 / 0.15).powf(5.0 / 3.0) * 4.0;
    // Measured: a_F 0.2435 (Fried, corner rule) and 0.2118 (triangular), ratio 0.870.
    let (a_sq, a_tri) = (sq / k, tr / k);
    assert!((0.20..0.28).contains(&a_sq), "Fried a_F {a_sq}");
    assert!(
        a_tri < 0.97 * a_sq,
        "triangular a_F {a_tri} against Fried {a_sq}"
    );
}

#[test]
fn stitching_sets_the_petal_pistons_by_continuity_across_the_seams() {
    // A smooth phase plus a piston on each petal (what a sensor behind the spiders cannot see):
    // fitted per petal, the pistons stay on the mirror; stitched, each petal's piston is set by
    // its seam neighbours and the mirror follows the smooth phase alone.
    let pupil = circular_pupil(240, 0.14);
    let layout = ActuatorLayout::M4Like {
        pitch_m: 0.3,
        rotation_deg: 0.0,
    };
    let dm = LatticeDm::new(&spec(layout, 0.3), &pupil, 8.0).unwrap();
    let petals = dm.petals.unwrap();
    let px = |j: usize| (j as f64 + 0.5) / 30.0 - 4.0;
    let pistons = [40e-9, -25e-9, 10e-9, 35e-9, -30e-9, 5e-9];
    let smooth = |i: usize, j: usize| 1e-7 * (px(j) / 4.0) + 5e-8 * (px(i) / 4.0).powi(2);
    let stepped = Array2::from_shape_fn((240, 240), |(i, j)| {
        smooth(i, j) + pistons[petals.petal_at(px(j), px(i))]
    });
    let target = Array2::from_shape_fn((240, 240), |(i, j)| smooth(i, j));
    // The surface's mean over each petal's lit pixels minus the smooth phase's, piston removed.
    let petal_offsets = |stitch: bool| {
        let mut c =
            LatticeCorrector::new(dm.clone(), &pupil, DmProjection::LeastSquares, stitch).unwrap();
        let a = c.project(&stepped).to_vec();
        let mut surf = Array2::zeros((240, 240));
        dm.surface_m(&a, &mut Array2::zeros((0, 0)), &mut surf);
        let mut sum = [(0.0, 0.0); 6];
        for ((i, j), &w) in pupil.indexed_iter() {
            if w > 0.0 {
                let k = petals.petal_at(px(j), px(i));
                sum[k].0 += surf[[i, j]] - target[[i, j]];
                sum[k].1 += 1.0;
            }
        }
        let m: Vec<f64> = sum.iter().map(|(s, n)| s / n).collect();
        let mean = m.iter().sum::<f64>() / 6.0;
        m.into_iter().map(|v| v - mean).collect::<Vec<f64>>()
    };
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let injected = {
        let mean = pistons.iter().sum::<f64>() / 6.0;
        rms(&pistons.iter().map(|p| p - mean).collect::<Vec<_>>())
    };
    // Measured: 79 seam pairs; petal offsets 27 nm rms free (of 27 injected), 2.6 nm stitched.
    let (free, stitched) = (rms(&petal_offsets(false)), rms(&petal_offsets(true)));
    assert!(free > 0.8 * injected, "free {free:e} of {injected:e}");
    assert!(
        stitched < 0.1 * injected,
        "stitched {stitched:e} of {injected:e}"
    );
}

#[test]
fn the_phase_at_the_actuators_from_the_spectrum_is_the_pupil_grid_phase() {
    // The loop's collocation and sampling read the FTR phase at the actuators from the spectrum
    // (2× Fourier grid, cubic convolution); the pupil-grid phase (6 px per lenslet, bilinear)
    // is the same band-limited function. A von Kármán screen through the 40×40 SH and the FTR.
    use fourier_ao::atmosphere::PhaseScreen;
    use fourier_ao::correct::dm::SpectrumSampler;
    let (pupil, mut sh, mut recon, grid) = full_square_ftr();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let screen = PhaseScreen::von_karman(960, 8.0 / 240.0, 0.15, 30.0, false, &mut rng);
    let opd = screen
        .phase_rad
        .slice(ndarray::s![0..240, 0..240])
        .mapv(|v| v * WFS_M / (2.0 * std::f64::consts::PI));
    let est = ftr_phase(&mut sh, &mut recon, &opd, &mut rng);
    let dm = LatticeDm::new(&spec(triangular(15.0), 0.3), &pupil, 8.0).unwrap();
    // Interior actuators (the pupil-grid phase is clamped beyond its edge).
    let inner: Vec<usize> = (0..dm.n_actuators())
        .filter(|&k| dm.positions_m[k].0.abs().max(dm.positions_m[k].1.abs()) < 3.8)
        .collect();
    let mut from_spectrum = vec![0.0; dm.n_actuators()];
    SpectrumSampler::new(grid.n(), 3, 0.2, 8.0, &dm.positions_m).sample(
        recon.spectrum(),
        1.0,
        &mut from_spectrum,
    );
    let px = |c: f64| ((c + 4.0) * 30.0 - 0.5).clamp(0.0, 238.999);
    let bilinear = |(x, y): (f64, f64)| {
        let (u, v) = (px(x), px(y));
        let (j, i) = (u.floor() as usize, v.floor() as usize);
        let (fu, fv) = (u - j as f64, v - i as f64);
        (1.0 - fv) * ((1.0 - fu) * est[[i, j]] + fu * est[[i, j + 1]])
            + fv * ((1.0 - fu) * est[[i + 1, j]] + fu * est[[i + 1, j + 1]])
    };
    // Piston: the pupil-grid phase has it removed.
    let d: Vec<f64> = inner
        .iter()
        .map(|&k| from_spectrum[k] - bilinear(dm.positions_m[k]))
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let err = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    let rms = {
        let v: Vec<f64> = inner.iter().map(|&k| bilinear(dm.positions_m[k])).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    println!(
        "spectrum vs pupil grid at the actuators: {:.4} of the rms",
        err / rms
    );
    assert!(err < 0.02 * rms, "{err} of {rms}");
}

/// Collocation passes the mirror through the phase at its actuators, `Σⱼ aⱼ IFⱼ(xᵢ) = φ(xᵢ)`:
/// on the triangular lattice at each coupling of `ext-dm-hex` (where `G` itself is factored) and
/// on the M4-like mirror with trimmed influence functions, free and slaved (`BᵀB`, least squares:
/// measured 0.96 % of the tilt at the actuators).
#[test]
fn collocation_passes_through_the_phase_at_the_actuators() {
    let n = 240;
    let pupil = circular_pupil(n, 0.0);
    let slope_m = 1e-7 / 30.0;
    let tilt = Array2::from_shape_fn((n, n), |(i, j)| {
        (j as f64 + 0.5 - n as f64 / 2.0) * slope_m
            + 0.3 * (i as f64 + 0.5 - n as f64 / 2.0) * slope_m
    });
    let px_m = 8.0 / n as f64;
    let at = |(x, y): (f64, f64)| (x / px_m) * slope_m + 0.3 * (y / px_m) * slope_m;
    let m4 = || ActuatorLayout::M4Like {
        pitch_m: 0.5,
        rotation_deg: 0.0,
    };
    let cases = [
        (spec(triangular(0.0), 0.15), 1e-10),
        (spec(triangular(0.0), 0.3), 1e-10),
        (spec(triangular(15.0), 0.5), 1e-10),
        (spec(m4(), 0.3), 1e-10),
        (
            LatticeSpec {
                slave_seams: true,
                ..spec(m4(), 0.3)
            },
            0.2,
        ),
    ];
    for (s, tol) in cases {
        let dm = LatticeDm::new(&s, &pupil, 8.0).unwrap();
        let mut c = LatticeCorrector::new(dm, &pupil, DmProjection::Deconvolution, false).unwrap();
        let a = c.project(&tilt).to_vec();
        let dm = c.dm();
        let half = 4.0 - px_m;
        let (mut e, mut ss) = (0.0, 0.0);
        for &p in &dm.positions_m {
            if p.0.abs() >= half || p.1.abs() >= half {
                continue; // the bilinear sample is clamped at the grid's edge
            }
            let surface: f64 = (0..dm.n_actuators())
                .map(|j| a[dm.dof[j]] * dm.influence_at(j, p.0, p.1))
                .sum();
            e += (surface - at(p)).powi(2);
            ss += at(p).powi(2);
        }
        let rel = (e / ss).sqrt();
        assert!(
            rel < tol,
            "{:?} slaved {}: {rel:.3e}",
            s.layout,
            s.slave_seams
        );
    }
}
