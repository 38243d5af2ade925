//! The bodies of the fuzz targets (`fuzz/`, run with `cargo +nightly fuzz run <target>`), here so
//! the regression cases in `fuzz/seeds/` replay through the same code in `cargo test`.

use crate::reconstruct::{
    Extension, FourierConfig, FourierReconstructor, GerchbergIterate, ReconGrid, ShackHartmannModel,
};
use ndarray::Array2;

/// Experiment TOML text → plan: a plan whose every point resolved, or a ConfigError.
pub fn plan_toml(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::experiment::Plan::from_toml(text, "fuzz.toml", false, Some(1));
        let _ = crate::experiment::Plan::from_toml(text, "fuzz.toml", true, None);
    }
}

/// NPY bytes → an array or an NpyError.
pub fn npy(data: &[u8]) {
    let _ = crate::io::npy::parse(data);
}

/// Bytes → a reconstructor (2–24 lenslets, window 0–5, every extension, 2–5 samples per
/// lenslet, a random valid mask) and slopes in ±8 rad: finite phases, or a ReconError.
///
/// # Panics
/// On a non-finite phase (what the fuzzer looks for).
pub fn reconstruct(data: &[u8]) {
    if data.len() < 6 {
        return;
    }
    let nl = 2 + (data[0] as usize % 23);
    let window = data[1] as usize % 6;
    let iterations = data[2] as usize % 6;
    let method = data[3] % 4;
    let periodic = data[4] % 2 == 1;
    let samples = 2 + data[5] as usize % 4;
    let rest = &data[6..];
    let byte = |k: usize| rest.get(k % rest.len().max(1)).copied().unwrap_or(0);
    let valid = Array2::from_shape_fn((nl, nl), |(i, j)| byte(i * nl + j) % 3 != 0);
    let slope = |k: usize| (byte(k) as f64 - 127.5) / 16.0;
    let sx: Vec<f64> = (0..nl * nl).map(|k| slope(3 * k + 1)).collect();
    let sy: Vec<f64> = (0..nl * nl).map(|k| slope(3 * k + 2)).collect();
    let extension = match method {
        0 => Extension::None,
        1 => Extension::Hudgin,
        2 => Extension::Edge,
        _ => Extension::Gerchberg {
            iterations,
            iterate: if byte(0) % 2 == 0 {
                GerchbergIterate::Complex
            } else {
                GerchbergIterate::Real
            },
        },
    };
    let Ok(grid) = ReconGrid::new(nl, window, 0.2) else {
        return;
    };
    let config = FourierConfig {
        extension,
        periodic,
        pupil_samples_per_lenslet: samples,
        ..FourierConfig::default()
    };
    let model = ShackHartmannModel {
        samples_per_lenslet: samples,
    };
    let Ok(r) = FourierReconstructor::<f64>::new(&grid, &valid, &model, &config) else {
        return;
    };
    let mut s = r.make_scratch();
    r.reconstruct(&sx, &sy, &mut s);
    let mut phase = vec![0.0; r.pupil_side() * r.pupil_side()];
    r.phase_pupil(&mut s, &mut phase);
    assert!(phase.iter().all(|v| v.is_finite()), "non-finite phase");
}
