//! Real pupils (issue 11): the geometry numbers of `pupils-and-dm.md` §5 (valid-lenslet counts,
//! spider-touched lenslets, segments, lattice pitch, VLT arm angles), areas against analytic
//! ones, rotation, petals, what each extension does with interior holes, the geometric SH on a
//! hidden step, and bad pupil parameters.

use fourier_ao::optics::PupilShape;
use fourier_ao::optics::elt::{EltPupil, elt_lattice_pitch_m};
use fourier_ao::optics::vlt::{
    VLT_DIAMETER_M, VLT_OBSTRUCTION_M, VLT_SPIDER_OFFSET_M, VltPupil, vlt_spider_start_radius_m,
};
use fourier_ao::reconstruct::extension::{edge_correction, hudgin_extension};
use fourier_ao::reconstruct::{
    Extension, FourierConfig, FourierReconstructor, GerchbergIterate, ReconGrid, ShackHartmannModel,
};
use fourier_ao::wfs::{LensletGeometry, geometric_slopes};
use ndarray::Array2;
use std::f64::consts::PI;
use std::process::Command;

fn vlt(rotation_deg: f64) -> PupilShape {
    PupilShape::Vlt {
        spider_width_m: 0.04,
        rotation_deg,
        supersample: 16,
    }
}

fn elt_mini(spider_width_m: f64) -> PupilShape {
    PupilShape::EltMini {
        spider_width_m,
        rotation_deg: 0.0,
        supersample: 8,
    }
}

/// Valid lenslets of a shape on `n` lenslets of 6 pixels over `extent_m`.
fn lenslets(shape: &PupilShape, n: usize, extent_m: f64) -> (Array2<f64>, LensletGeometry) {
    let t = shape.transmission(n * 6, extent_m);
    let g = LensletGeometry::new(&t, n, 0.5).unwrap();
    (t, g)
}

fn area_m2(t: &Array2<f64>, extent_m: f64) -> f64 {
    t.sum() * (extent_m / t.nrows() as f64).powi(2)
}

#[test]
fn valid_lenslet_counts_match_the_reference() {
    let circle = PupilShape::Circle { obstruction: 0.0 };
    let annulus = PupilShape::Circle {
        obstruction: VLT_OBSTRUCTION_M / VLT_DIAMETER_M,
    };
    assert_eq!(lenslets(&circle, 40, 8.0).1.n_valid(), 1264);
    assert_eq!(lenslets(&annulus, 40, 8.0).1.n_valid(), 1240);
    let (_, g_vlt) = lenslets(&vlt(0.0), 40, 8.0);
    assert_eq!(g_vlt.n_valid(), 1236);
    // Rotating the spiders: 1238 / 1236 / 1240 at 10° / 22.5° / 45°.
    for (deg, n) in [(10.0, 1238), (22.5, 1236), (45.0, 1240)] {
        assert_eq!(lenslets(&vlt(deg), 40, 8.0).1.n_valid(), n, "{deg}°");
    }
    // Spider-touched valid lenslets: lit less than on the annulus alone (same supersampling).
    let no_spiders = PupilShape::Vlt {
        spider_width_m: 0.0,
        rotation_deg: 0.0,
        supersample: 16,
    };
    let (_, g_ann) = lenslets(&no_spiders, 40, 8.0);
    let touched = g_vlt
        .valid
        .iter()
        .zip(&g_vlt.illumination)
        .zip(&g_ann.illumination)
        .filter(|((v, a), b)| **v && **a < **b - 1e-9)
        .count();
    assert_eq!(touched, 80);
    // ELT, HCIPy geometry on a 40 m grid of 80 × 80 lenslets; ELT-mini on 42 × 42 over 8.4 m.
    let elt = |w: f64| PupilShape::Elt {
        spider_width_m: w,
        rotation_deg: 0.0,
        supersample: 8,
    };
    assert_eq!(lenslets(&elt(0.40), 80, 40.0).1.n_valid(), 4288);
    assert_eq!(lenslets(&elt(0.51), 80, 40.0).1.n_valid(), 4260);
    for (w, n) in [(0.0, 1144), (0.1, 1120), (0.2, 1084)] {
        assert_eq!(
            lenslets(&elt_mini(w), 42, 8.4).1.n_valid(),
            n,
            "spider {w} m"
        );
    }
}

#[test]
fn segments_pitch_and_vlt_arms_match_the_reference() {
    assert_eq!(EltPupil::new(1.0, 0.4, 0.0, true).n_segments(), 798);
    assert!((elt_lattice_pitch_m() - 1.259737).abs() < 1e-6);
    let v = VltPupil::new(0.04, 0.0);
    let arms = v.arm_angles_deg();
    for (a, want) in arms.iter().zip([354.50, 95.50, 174.50, 275.50]) {
        assert!((a - want).abs() < 0.01, "arm at {a}°, want {want}°");
    }
    assert!((vlt_spider_start_radius_m() - 0.52424).abs() < 1e-4);
    // Each spider's centre line passes 0.4045 m from the centre: the start point lies on it, so
    // its distance from the centre along the normal is the offset.
    let r = vlt_spider_start_radius_m();
    let angle = (45f64 + 5.5).to_radians(); // between the start point (45°) and the −5.5° arm
    assert!((r * angle.sin() - VLT_SPIDER_OFFSET_M).abs() < 1e-4);
}

#[test]
fn areas_match_the_analytic_ones_and_do_not_move_under_rotation() {
    let (d, obs, h, w) = (VLT_DIAMETER_M, VLT_OBSTRUCTION_M, VLT_SPIDER_OFFSET_M, 0.04);
    let annulus = PI / 4.0 * (d * d - obs * obs);
    // Each arm's centre line crosses the annulus from √((D_obs/2)² − h²) to √((D/2)² − h²)
    // along the line.
    let arm = ((d / 2.0).powi(2) - h * h).sqrt() - ((obs / 2.0).powi(2) - h * h).sqrt();
    let want = annulus - 4.0 * w * arm;
    for deg in [0.0, 10.0, 45.0] {
        let a = area_m2(&vlt(deg).transmission(240, 8.0), 8.0);
        assert!((a - want).abs() < 0.01, "{deg}°: {a} vs {want}");
    }
    // ELT-mini without spiders: 798 hexagons of the segment's flat-to-flat width.
    let scale = 8.0 / fourier_ao::optics::elt::ELT_DIAMETER_M;
    let flat = (elt_lattice_pitch_m() - fourier_ao::optics::elt::ELT_GAP_M) * scale;
    let want = 798.0 * 3f64.sqrt() / 2.0 * flat * flat;
    let a = area_m2(&elt_mini(0.0).transmission(240, 8.0), 8.0);
    assert!((a / want - 1.0).abs() < 2e-3, "{a} vs {want}");
    // Binary (pixel-centre) rendering agrees within its pixel quantisation.
    let binary = PupilShape::EltMini {
        spider_width_m: 0.0,
        rotation_deg: 0.0,
        supersample: 1,
    };
    let a = area_m2(&binary.transmission(240, 8.0), 8.0);
    assert!((a / want - 1.0).abs() < 0.02, "binary {a} vs {want}");
}

#[test]
fn petals_split_the_pupil_into_its_fragments() {
    // ELT: six equal petals; VLT: four, the pairs facing each other equal (the arms of a pair are
    // 101° apart, the others 79°, so the fragments are not all alike).
    for (shape, n, same) in [
        (vlt(0.0), 4, vec![(0, 2), (1, 3)]),
        (elt_mini(0.1), 6, (1..6).map(|k| (0, k)).collect()),
    ] {
        let t = shape.transmission(240, 8.0);
        let s = shape.sectors(240, 8.0).unwrap();
        assert_eq!(s.n_sectors, n);
        let mut w = vec![0.0; n];
        for (t, k) in t.iter().zip(&s.label) {
            w[*k] += t;
        }
        for (a, b) in same {
            assert!(
                (w[a] / w[b] - 1.0).abs() < 0.01,
                "{shape}: petals {a}, {b}: {w:?}"
            );
        }
        assert!(w.iter().all(|&v| v > 0.15 * t.sum()), "{shape}: {w:?}");
    }
    assert!(
        PupilShape::Circle { obstruction: 0.0 }
            .sectors(240, 8.0)
            .is_none()
    );
    // The metric: a piston on one petal of P shows as P(1 − 1/n) on it and −P/n on the others
    // (equal petals), rms P·√(n − 1)/n.
    let shape = elt_mini(0.1);
    let t = shape.transmission(240, 8.0);
    let s = shape.sectors(240, 8.0).unwrap();
    let m = fourier_ao::metrics::PetalMetric::new(&t, &s);
    let opd = s.label.mapv(|k| if k == 2 { 1e-7 } else { 0.0 });
    let mut p = vec![0.0; 6];
    let rms = m.rms(&opd, &mut p);
    assert!(
        (rms / (1e-7 * 5f64.sqrt() / 6.0) - 1.0).abs() < 0.02,
        "{rms}"
    );
    assert!((p[2] / (1e-7 * 5.0 / 6.0) - 1.0).abs() < 0.02, "{p:?}");
}

/// Geometric slopes of `phase` on pupil `t`, zero outside the valid lenslets of `g` (row-major).
fn valid_slopes(phase: &Array2<f64>, t: &Array2<f64>, g: &LensletGeometry) -> (Vec<f64>, Vec<f64>) {
    let (sx, sy) = geometric_slopes(phase, t, g.n_lenslets);
    let masked = |a: &Array2<f64>| -> Vec<f64> {
        a.iter()
            .zip(&g.valid)
            .map(|(v, ok)| if *ok { *v } else { 0.0 })
            .collect()
    };
    (masked(&sx), masked(&sy))
}

/// Interior invalid lenslets: invalid, with valid lenslets on both sides in their row and column.
fn interior_holes(valid: &Array2<bool>) -> Vec<(usize, usize)> {
    let n = valid.nrows();
    let inside = |v: &[bool], k: usize| v[..k].iter().any(|&x| x) && v[k + 1..].iter().any(|&x| x);
    let mut out = Vec::new();
    for m in 0..n {
        for q in 0..n {
            let row: Vec<bool> = valid.row(m).to_vec();
            let col: Vec<bool> = valid.column(q).to_vec();
            if !valid[[m, q]] && inside(&row, q) && inside(&col, m) {
                out.push((m, q));
            }
        }
    }
    out
}

#[test]
fn gerchberg_fills_spider_shadows_where_hudgin_and_edge_leave_zeros() {
    // ELT-mini with 0.2 m spiders (one pitch) on the paper's 40 × 40 over 8 m.
    let (nl, p, w) = (40, 6, 3);
    let (t, g) = lenslets(&elt_mini(0.2), nl, 8.0);
    let holes = interior_holes(&g.valid);
    assert!(holes.len() > 40, "{} interior holes", holes.len());
    // A smooth phase: a few low spatial frequencies over the 8 m grid (radians).
    let npx = nl * p;
    let phase = Array2::from_shape_fn((npx, npx), |(i, j)| {
        let (x, y) = (j as f64 / npx as f64, i as f64 / npx as f64);
        3.0 * (2.0 * PI * (1.3 * x + 0.4 * y)).sin()
            + 2.0 * (2.0 * PI * (0.7 * x - 1.1 * y) + 0.5).cos()
    });
    let (mx, my) = valid_slopes(&phase, &t, &g);
    let (tx, ty) = geometric_slopes(&phase, &Array2::ones((npx, npx)), nl);
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let n = grid.n();
    let at = |m: usize, q: usize| (m + w) * n + q + w;
    let truth: f64 = holes
        .iter()
        .map(|&(m, q)| tx[[m, q]].powi(2) + ty[[m, q]].powi(2))
        .sum::<f64>()
        .sqrt();
    let hole_error = |ext: Extension| -> f64 {
        let config = FourierConfig {
            extension: ext,
            periodic: true,
            ..FourierConfig::default()
        };
        let model = ShackHartmannModel {
            samples_per_lenslet: p,
        };
        let r = FourierReconstructor::<f64>::new(&grid, &g.valid, &model, &config).unwrap();
        let mut s = r.make_scratch();
        r.extend(&mx, &my, &mut s);
        holes
            .iter()
            .map(|&(m, q)| {
                (s.sx[at(m, q)] - tx[[m, q]]).powi(2) + (s.sy[at(m, q)] - ty[[m, q]]).powi(2)
            })
            .sum::<f64>()
            .sqrt()
            / truth
    };
    let gerchberg = |iterations| Extension::Gerchberg {
        iterations,
        iterate: GerchbergIterate::Complex,
    };
    let errors: Vec<f64> = [0, 1, 3, 10]
        .iter()
        .map(|&k| hole_error(gerchberg(k)))
        .collect();
    // 0 iterations leaves the holes at zero (error 1, before the periodic condition's last
    // column); each iteration fills them further.
    assert!(errors.windows(2).all(|e| e[1] < e[0]), "{errors:?}");
    assert!(errors[3] < 0.25, "after 10 iterations {errors:?}");
    // Hudgin and the edge correction act at the first and last valid lenslet of each line only:
    // interior holes stay at zero.
    let padded = |v: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; n * n];
        for m in 0..nl {
            for q in 0..nl {
                out[at(m, q)] = v[m * nl + q];
            }
        }
        out
    };
    let mask: Vec<bool> = {
        let mut out = vec![false; n * n];
        for m in 0..nl {
            for q in 0..nl {
                out[at(m, q)] = g.valid[[m, q]];
            }
        }
        out
    };
    for name in ["hudgin", "edge"] {
        let (mut ex, mut ey) = (padded(&mx), padded(&my));
        if name == "hudgin" {
            hudgin_extension(&mut ex, &mut ey, &mask, n);
        } else {
            edge_correction(&mut ex, &mut ey, &mask, n);
        }
        for &(m, q) in &holes {
            assert_eq!(
                (ex[at(m, q)], ey[at(m, q)]),
                (0.0, 0.0),
                "{name} at {m},{q}"
            );
        }
    }
}

#[test]
fn the_geometric_sh_does_not_see_a_step_hidden_under_a_spider() {
    // One lenslet of 6 px with a dark column 3: a phase step between columns 0–2 and 4–5.
    let (p, nl) = (6, 2);
    let npx = p * nl;
    let mut t = Array2::<f64>::ones((npx, npx));
    t.column_mut(3).fill(0.0);
    let step = Array2::from_shape_fn((npx, npx), |(_, j)| if j > 3 && j < p { 1.0 } else { 0.0 });
    let (sx, _) = geometric_slopes(&step, &t, nl);
    assert_eq!(sx[[0, 0]], 0.0);
    // A tilt is measured in full through the runs on either side.
    let tilt = Array2::from_shape_fn((npx, npx), |(_, j)| 0.1 * j as f64);
    let (sx, _) = geometric_slopes(&tilt, &t, nl);
    assert!((sx[[0, 0]] - 0.6).abs() < 1e-12, "{}", sx[[0, 0]]);
}

#[test]
fn bad_pupil_parameters_exit_2_naming_the_field() {
    let cases: &[(&str, &str)] = &[
        (
            "pupil = { shape = \"circle\", obstruction = 1.0 }",
            "obstruction",
        ),
        (
            "pupil = { shape = \"vlt\", spider_width_m = -0.04 }",
            "spider_width_m",
        ),
        (
            "pupil = { shape = \"vlt\", rotation_deg = nan }",
            "rotation_deg",
        ),
        (
            "pupil = { shape = \"elt-mini\", supersample = 0 }",
            "supersample",
        ),
        ("pupil = { shape = \"hexagon\" }", "hexagon"),
        (
            "diameter_m = 7.0\npupil = { shape = \"vlt\" }",
            "telescope.diameter_m",
        ),
        (
            "pupil = { shape = \"vlt\" }\npetal_piston = { sector = 4, opd_m = 1e-7 }",
            "petal_piston.sector",
        ),
        (
            "petal_piston = { sector = 0, opd_m = 1e-7 }",
            "petal_piston.sector",
        ),
    ];
    for (k, (telescope, needle)) in cases.iter().enumerate() {
        let name = format!("pupil{k}.toml");
        let text = format!("name = \"x\"\n[telescope]\n{telescope}\n");
        let dir = crate::common::fresh_tmpdir("pupils", "bad");
        let (code, err) = crate::common::run_experiment_text(&dir, &name, &text);
        assert_eq!(code, Some(2), "{telescope}: {err}");
        assert!(!err.contains("panicked"), "{telescope}: {err}");
        assert!(
            err.contains(&name) && err.contains(needle),
            "{telescope}: {err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{telescope}: {err}");
    }
}

#[test]
fn a_gerchberg_mask_re_estimates_the_untrusted_lenslets() {
    let (nl, p, w) = (20, 6, 3);
    let (t, g) = lenslets(&vlt(0.0), nl, 8.0);
    let grid = ReconGrid::new(nl, w, 0.4).unwrap();
    let model = ShackHartmannModel {
        samples_per_lenslet: p,
    };
    let config = FourierConfig {
        extension: Extension::Gerchberg {
            iterations: 3,
            iterate: GerchbergIterate::Complex,
        },
        ..FourierConfig::default()
    };
    let npx = nl * p;
    let phase = Array2::from_shape_fn((npx, npx), |(i, j)| {
        (2.0 * PI * (0.8 * j as f64 + 0.3 * i as f64) / npx as f64).sin()
    });
    let (mx, my) = valid_slopes(&phase, &t, &g);
    let extended = |r: &FourierReconstructor<f64>| {
        let mut s = r.make_scratch();
        r.extend(&mx, &my, &mut s);
        s.sx
    };
    let plain = FourierReconstructor::<f64>::new(&grid, &g.valid, &model, &config).unwrap();
    // The valid mask itself as the Gerchberg mask: the same extension.
    let same = FourierReconstructor::<f64>::new(&grid, &g.valid, &model, &config)
        .unwrap()
        .with_gerchberg_mask(&g.valid)
        .unwrap();
    assert_eq!(extended(&plain), extended(&same));
    // Trust only fully lit lenslets: the partial ones keep no measured value.
    let full = fourier_ao::wfs::lenslets::valid_by_light_ratio(&g.illumination, 0.95);
    let trusted = &full & &g.valid;
    let untrusted: Vec<(usize, usize)> = g
        .valid
        .indexed_iter()
        .filter(|(k, v)| **v && !trusted[*k])
        .map(|(k, _)| k)
        .collect();
    assert!(untrusted.len() > 50, "{}", untrusted.len());
    let masked_r = FourierReconstructor::<f64>::new(&grid, &g.valid, &model, &config)
        .unwrap()
        .with_gerchberg_mask(&trusted)
        .unwrap();
    let (a, b) = (extended(&plain), extended(&masked_r));
    let n = grid.n();
    let at = |(m, q): (usize, usize)| (m + w) * n + q + w;
    for (m, q) in g.valid.indexed_iter().filter(|(_, v)| **v).map(|(k, _)| k) {
        let k = at((m, q));
        if trusted[[m, q]] {
            assert_eq!(a[k], b[k], "trusted lenslet {m},{q} keeps its measurement");
        }
    }
    let moved = untrusted.iter().filter(|&&k| a[at(k)] != b[at(k)]).count();
    assert_eq!(
        moved,
        untrusted.len(),
        "every untrusted lenslet is re-estimated"
    );
    // Not a subset of the valid lenslets, or empty: an error.
    let all = Array2::from_elem((nl, nl), true);
    let none = Array2::from_elem((nl, nl), false);
    for bad in [all, none] {
        assert!(
            FourierReconstructor::<f64>::new(&grid, &g.valid, &model, &config)
                .unwrap()
                .with_gerchberg_mask(&bad)
                .is_err()
        );
    }
}

#[test]
fn a_pupil_read_from_npy_runs_like_the_shape_it_holds_and_bad_masks_exit_2() {
    let dir = crate::common::fresh_tmpdir("pupils", "mask");
    let (nl, p) = (12, 6);
    let vlt_map = vlt(30.0).transmission(nl * p, 8.0);
    std::fs::write(dir.join("vlt.npy"), fourier_ao::io::npy::to_bytes(&vlt_map)).unwrap();
    std::fs::write(
        dir.join("small.npy"),
        fourier_ao::io::npy::to_bytes(&Array2::ones((10, 10))),
    )
    .unwrap();
    std::fs::write(
        dir.join("hot.npy"),
        fourier_ao::io::npy::to_bytes(&Array2::from_elem((nl * p, nl * p), 1.5)),
    )
    .unwrap();
    let body = |pupil: &str| {
        format!(
            "name = \"mask\"\nseeds = 1\n[telescope]\npupil = {pupil}\n[wfs]\nn_lenslets = {nl}\n[reconstructor]\nwindow = 2\n[loop]\nmode = \"open\"\nwarmup_frames = 0\nexposure_frames = 5\n[outputs]\nrerun = false\n"
        )
    };
    let run = |name: &str, pupil: &str| {
        let file = dir.join(name);
        std::fs::write(&file, body(pupil)).unwrap();
        let out = dir.join(format!("out-{name}"));
        let o = Command::new(env!("CARGO_BIN_EXE_fourier-ao"))
            .args(["run", file.to_str().unwrap(), "--no-rerun", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        (o, out)
    };
    let strehl = |out: &std::path::Path| crate::common::first_strehl(out, "mask");
    let (o, a) = run("shape.toml", "{ shape = \"vlt\", rotation_deg = 30.0 }");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (o, b) = run("file.toml", "{ shape = \"mask\", file = \"vlt.npy\" }");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        strehl(&a),
        strehl(&b),
        "the mask of a shape runs like the shape"
    );
    for (name, pupil, needle) in [
        (
            "missing.toml",
            "{ shape = \"mask\", file = \"nope.npy\" }",
            "nope.npy",
        ),
        (
            "small.toml",
            "{ shape = \"mask\", file = \"small.npy\" }",
            "10×10",
        ),
        (
            "hot.toml",
            "{ shape = \"mask\", file = \"hot.npy\" }",
            "not in [0, 1]",
        ),
    ] {
        let (o, _) = run(name, pupil);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(name) && err.contains("telescope.pupil.file") && err.contains(needle),
            "{name}: {err}"
        );
    }
}
