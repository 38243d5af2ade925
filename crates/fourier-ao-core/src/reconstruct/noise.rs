//! Noise-propagation coefficient η (Zou & Rolland 2006, the definition the paper uses):
//! `η = σ²_φ/σ²_s`, the mean over the `N_φ` phase points of the variance of the piston-removed
//! reconstructed phase, per unit variance of white slope noise (radians across `d`, so η is
//! dimensionless). Evaluated on the reconstruction grid at the corners of the valid lenslets
//! (`N_φ` = number of valid lenslets). Every step of the chain (extension, Gerchberg, periodic
//! condition, filter) is linear, so `η = ‖P R‖²_F / N_φ` exactly.

use super::fourier::FourierReconstructor;
use rand::Rng;
use rand_distr::StandardNormal;

/// Exact η from the `2 N_s` impulse responses of the whole reconstruction chain.
pub fn noise_propagation_exact(r: &FourierReconstructor) -> f64 {
    let nl = r.grid().n_lenslets;
    let mut s = r.make_scratch();
    let (mut sx, mut sy) = (vec![0.0; nl * nl], vec![0.0; nl * nl]);
    let mut phase = vec![0.0; r.n_valid()];
    let valid: Vec<usize> = (0..nl * nl)
        .filter(|&k| r.valid()[[k / nl, k % nl]])
        .collect();
    let mut total = 0.0;
    for &k in &valid {
        for axis in 0..2 {
            let buf = if axis == 0 { &mut sx } else { &mut sy };
            buf[k] = 1.0;
            r.reconstruct(&sx, &sy, &mut s);
            r.phase_valid_points(&mut s, &mut phase);
            total += phase.iter().map(|v| v * v).sum::<f64>();
            let buf = if axis == 0 { &mut sx } else { &mut sy };
            buf[k] = 0.0;
        }
    }
    total / r.n_valid() as f64
}

/// Monte-Carlo η from `samples` sets of unit-variance white slope noise.
pub fn noise_propagation_monte_carlo(
    r: &FourierReconstructor,
    samples: usize,
    rng: &mut impl Rng,
) -> f64 {
    let nl = r.grid().n_lenslets;
    let mut s = r.make_scratch();
    let (mut sx, mut sy) = (vec![0.0; nl * nl], vec![0.0; nl * nl]);
    let mut phase = vec![0.0; r.n_valid()];
    let mut total = 0.0;
    for _ in 0..samples {
        for k in 0..nl * nl {
            sx[k] = rng.sample(StandardNormal);
            sy[k] = rng.sample(StandardNormal);
        }
        r.reconstruct(&sx, &sy, &mut s);
        r.phase_valid_points(&mut s, &mut phase);
        total += phase.iter().map(|v| v * v).sum::<f64>() / phase.len() as f64;
    }
    total / samples as f64
}
