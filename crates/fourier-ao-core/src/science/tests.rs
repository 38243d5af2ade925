//! The perfect coronagraph on fields whose answer is known in closed form.

use super::*;

/// `J₁(x)` by its power series (small `x`).
fn bessel_j1(x: f64) -> f64 {
    let (mut term, mut sum) = (x / 2.0, 0.0);
    for m in 0..20 {
        sum += term;
        let m = m as f64;
        term *= -(x / 2.0).powi(2) / ((m + 1.0) * (m + 2.0));
    }
    sum
}

fn square_camera(n: usize, pad: usize) -> ScienceCamera {
    ScienceCamera::new(&Array2::ones((n, n)), 1e-6, pad).with_coronagraph(Coronagraph::Perfect)
}

#[test]
fn a_flat_wave_leaves_no_light() {
    let cam = square_camera(16, 2);
    let img = cam.psf(&Array2::from_elem((16, 16), 3e-7), &mut cam.make_scratch());
    assert!(
        img.iter().all(|v| *v < 1e-28),
        "max {}",
        img.fold(0.0, |a: f64, b| a.max(*b))
    );
}

#[test]
fn a_cosine_ripple_leaves_its_two_speckles_at_j1_squared() {
    // φ = a cos(2π·5x/D) on a square pupil: e^{iφ} = Σ iⁿ Jₙ(a) e^{inθ}; the coronagraph removes
    // the J₀ term, the first speckles sit 5 λ/D (10 pixels at pad 2) off axis at J₁(a)².
    let (n, pad, a_rad, cycles) = (32, 2, 0.1, 5.0);
    let cam = square_camera(n, pad);
    let k = 2.0 * PI / cam.wavelength_m;
    let opd = Array2::from_shape_fn((n, n), |(_, j)| {
        a_rad * (2.0 * PI * cycles * j as f64 / n as f64).cos() / k
    });
    let img = cam.psf(&opd, &mut cam.make_scratch());
    let c = n * pad / 2;
    let want = bessel_j1(a_rad).powi(2);
    for j in [c - 10, c + 10] {
        assert!(
            (img[[c, j]] / want - 1.0).abs() < 1e-9,
            "{} vs {want}",
            img[[c, j]]
        );
    }
    assert!(img[[c, c]] < 1e-28, "on axis {}", img[[c, c]]);
    // Without the coronagraph the same field's peak is J₀(a)² (the Strehl).
    let plain = cam.clone().with_coronagraph(Coronagraph::None);
    let psf = plain.psf(&opd, &mut plain.make_scratch());
    let j0 = 1.0 - a_rad.powi(2) / 4.0 + a_rad.powi(4) / 64.0 - a_rad.powi(6) / 2304.0;
    assert!((psf[[c, c]] / (j0 * j0) - 1.0).abs() < 1e-9);
}

#[test]
fn a_wedge_profile_sees_a_bar_along_its_axis_only() {
    // A bright bar along +x through the centre of a 64² image at pad 2.
    let n = 64;
    let img = Array2::from_shape_fn((n, n), |(i, _)| if i == n / 2 { 1.0 } else { 0.0 });
    let along = wedge_profile(&img, 2, 10.0, 0.0, 20.0);
    let across = wedge_profile(&img, 2, 10.0, 90.0, 20.0);
    assert!(along.iter().filter(|p| p.0 > 1.0).all(|p| p.1 > 0.0));
    assert!(across.iter().all(|p| p.1 == 0.0));
    // the azimuthal mean dilutes the bar over each ring
    let all = contrast_profile(&img, 2, 10.0);
    let rings = all.iter().filter(|p| p.0 > 1.0);
    assert!(rings.clone().all(|p| p.1 < 0.5) && rings.clone().any(|p| p.1 > 0.0));
}

/// The on-axis Strehl over the lit pixels has the bits of the sum over every pixel, on an
/// obstructed pupil with spider-like dark rows and fractional edge pixels.
#[test]
fn on_axis_strehl_over_lit_pixels_matches_the_full_sum_bit_for_bit() {
    let n = 100;
    let pupil = Array2::from_shape_fn((n, n), |(i, j)| {
        let (x, y) = (j as f64 - 49.5, i as f64 - 49.5);
        let r = (x * x + y * y).sqrt();
        if !(7.0..=49.0).contains(&r) || i == 50 {
            0.0
        } else if r > 48.0 {
            0.5
        } else {
            1.0
        }
    });
    let cam = ScienceCamera::new(&pupil, 2.2e-6, 2);
    for scale in [0.0, 1e-7, 1e-6] {
        let opd = Array2::from_shape_fn((n, n), |(i, j)| {
            scale * (((i * 7919 + j * 104_729) % 1000) as f64 / 500.0 - 1.0)
        });
        assert_eq!(
            cam.strehl_on_axis(&opd).to_bits(),
            cam.strehl_on_axis_reference(&opd).to_bits(),
            "scale {scale}"
        );
    }
}

/// The image as first written: the full 2-D transform, then every pixel of the accumulator
/// read at its shifted index.
fn add_image_reference(cam: &ScienceCamera, opd_m: &Array2<f64>, acc: &mut Array2<f64>) {
    let (n, np) = (cam.fft.n(), cam.pupil.nrows());
    let mut s = cam.make_scratch();
    let amp = cam.pupil.as_slice().expect("standard layout");
    let opd = opd_m.as_slice().expect("standard layout");
    phasors(amp, opd, 2.0 * PI / cam.wavelength_m, &mut s.re, &mut s.im);
    if cam.coronagraph == Coronagraph::Perfect {
        cam.remove_coherent(&mut s.re, &mut s.im);
    }
    for i in 0..np {
        for j in 0..np {
            s.field[i * n + j] = Complex64::new(s.re[i * np + j], s.im[i * np + j]);
        }
    }
    cam.fft.forward(&mut s.field, &mut s.fft);
    let h = n / 2;
    for ((i, j), a) in acc.indexed_iter_mut() {
        *a += s.field[((i + h) % n) * n + (j + h) % n].norm_sqr() / cam.dl_on_axis;
    }
}

/// The image from the pupil's rows only, read row by row, has the bits of the reference, with
/// and without the coronagraph, at even and odd sides, over two accumulated frames.
#[test]
fn the_accumulated_image_matches_the_full_transform_bit_for_bit() {
    for (np, pad) in [(24, 1), (21, 2), (20, 3), (18, 4)] {
        let pupil = Array2::from_shape_fn((np, np), |(i, j)| {
            let (x, y) = (j as f64 - 0.5 * np as f64, i as f64 - 0.5 * np as f64);
            let r = x.hypot(y) / (0.5 * np as f64);
            if r < 1.0 && x.abs() > 0.8 {
                1.0 - 0.3 * r
            } else {
                0.0
            }
        });
        for coronagraph in [Coronagraph::None, Coronagraph::Perfect] {
            let cam = ScienceCamera::new(&pupil, 1.6e-6, pad).with_coronagraph(coronagraph);
            let side = cam.psf_side();
            let (mut got, mut want) = (Array2::zeros((side, side)), Array2::zeros((side, side)));
            let mut s = cam.make_scratch();
            for frame in 0..2 {
                let opd = Array2::from_shape_fn((np, np), |(i, j)| {
                    3e-7 * ((0.37 * i as f64 + 0.11 * j as f64 + frame as f64).sin())
                });
                cam.add_psf(&opd, &mut s, &mut got);
                add_image_reference(&cam, &opd, &mut want);
            }
            let bits = |a: &Array2<f64>| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert!(
                bits(&got) == bits(&want),
                "np {np} pad {pad} {coronagraph:?}"
            );
        }
    }
}
