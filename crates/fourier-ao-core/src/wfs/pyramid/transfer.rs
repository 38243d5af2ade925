//! The pyramid's linear transfer function measured by pokes (reference `pyramid.md` §2.3): a
//! Fourier mode `e^{2πi ν·x/D}` of small amplitude, as its cosine and sine each pushed and pulled,
//! demodulated on the valid pixels of the pupil's interior.

use super::Pyramid;
use crate::random::SimRng;
use crate::wfs::Slopes;
use ndarray::Array2;
use num_complex::Complex64;
use rand::SeedableRng;
use std::f64::consts::PI;

/// `(TF_x, TF_y)` at `ν = (νx, νy)` cycles per pupil: the complex response of the slopes-maps
/// (harness sign, signal per radian) to the mode `e^{iθ}`, `θ = 2π(νx u + νy v)` with `(u, v)` the
/// pixel centre in pupil diameters from the centre, averaged as `Z·e^{−iθ}` over the valid pixels
/// whose centre lies within `interior` of the pupil radius. Push–pull of `amplitude_rad` removes
/// the even orders. Noise is off for the pokes whatever the pyramid's settings. Around `base`
/// (a residual phase, radians on the pupil grid) when given, else around a flat wavefront: the
/// ratio of the two is the optical gain (reference `pyramid.md` §4).
pub fn measure_transfer(
    pyr: &mut Pyramid,
    base: Option<&Array2<f64>>,
    nu: (f64, f64),
    amplitude_rad: f64,
    interior: f64,
) -> (Complex64, Complex64) {
    let n = pyr.pupil_px();
    let n_sub = pyr.geometry().n_lenslets;
    let centre = |k: usize, side: usize| (k as f64 + 0.5) / side as f64 - 0.5;
    let theta = |i: usize, j: usize, side: usize| {
        2.0 * PI * (nu.0 * centre(j, side) + nu.1 * centre(i, side))
    };
    let noise = pyr.noise();
    pyr.set_noise(false);
    let mut rng = SimRng::seed_from_u64(0);
    let mut response = |part: fn(f64) -> f64| {
        let mut s = Slopes::zeros(n_sub);
        let mut push_pull = |sign: f64| {
            let phase = Array2::from_shape_fn((n, n), |(i, j)| {
                base.map_or(0.0, |b| b[[i, j]]) + sign * amplitude_rad * part(theta(i, j, n))
            });
            pyr.measure(&phase, &mut rng, &mut s);
            (s.x.clone(), s.y.clone())
        };
        let (px, py) = push_pull(1.0);
        let (mx, my) = push_pull(-1.0);
        let k = 0.5 / amplitude_rad;
        ((px - mx) * k, (py - my) * k)
    };
    let (cx, cy) = response(f64::cos);
    let (sx, sy) = response(f64::sin);
    pyr.set_noise(noise);
    let valid = &pyr.geometry().valid;
    let (mut tx, mut ty, mut count) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0), 0usize);
    for ((i, j), &ok) in valid.indexed_iter() {
        let (u, v) = (centre(j, n_sub), centre(i, n_sub));
        if !ok || (u * u + v * v).sqrt() > 0.5 * interior {
            continue;
        }
        let demod = Complex64::from_polar(1.0, -theta(i, j, n_sub));
        tx += Complex64::new(cx[[i, j]], sx[[i, j]]) * demod;
        ty += Complex64::new(cy[[i, j]], sy[[i, j]]) * demod;
        count += 1;
    }
    let c = count.max(1) as f64;
    (tx / c, ty / c)
}

#[cfg(test)]
mod tests {
    use super::super::PyramidSettings;
    use super::*;
    use crate::optics::aperture::circular_pupil;
    use crate::reconstruct::model::pyramid_w;

    #[test]
    fn a_20x20_pyramid_follows_the_closed_form_on_the_axis_and_the_diagonal() {
        let mut pyr = Pyramid::new(
            &circular_pupil(80, 0.0),
            20,
            PyramidSettings {
                modulation_lambda_over_d: 3.0,
                ..PyramidSettings::default()
            },
        )
        .unwrap();
        let (r, eta) = (pyr.realised_modulation(), pyr.eta());
        let pixel = |nu: f64| crate::reconstruct::model::sinc(nu / 20.0);
        // Below the modulation on the axis, and in the phase-sensor region on the diagonal.
        for nu in [(1.0, 0.0), (6.0, 0.0), (5.0, 5.0)] {
            let (tx, ty) = measure_transfer(&mut pyr, None, nu, 0.02, 0.7);
            let model = pyramid_w(nu.0, nu.1, r) / eta * pixel(nu.0) * pixel(nu.1);
            assert!(
                (tx.norm() / model - 1.0).abs() < 0.1,
                "ν {nu:?}: measured {} model {model}",
                tx.norm()
            );
            // The response is imaginary (±90°) and y follows x by symmetry.
            assert!(tx.re.abs() < 0.1 * tx.norm(), "{tx}");
            let model_y = pyramid_w(nu.1, nu.0, r) / eta * pixel(nu.0) * pixel(nu.1);
            assert!(
                (ty.norm() - model_y).abs() < 0.1 * tx.norm(),
                "{ty} vs {model_y}"
            );
        }
    }
}
