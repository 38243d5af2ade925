//! Timing of the pyramid's frame: the sensor's forward model (2 transforms of `M²` per
//! modulation point, the detector's photon and read noise, the slopes-maps), the cost the loop
//! pays per frame with a pyramid (reference `pyramid.md` §1.6).

use super::Timer;
use crate::optics::aperture::circular_pupil;
use crate::results::BenchRow;
use crate::wfs::Slopes;
use crate::wfs::{Pyramid, PyramidPrecision, PyramidSettings};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Photons per subaperture and read noise of the timed frames (a bright guide star; the noise is
/// drawn, so its cost is in the row).
const PHOTONS_PER_SUBAPERTURE: f64 = 1000.0;
const READ_NOISE_E: f64 = 1.0;

/// The pyramid frame of `n_sub × n_sub` subapertures of `p` pixels at modulation `r` λ/D, on a
/// random phase of 1 rad rms, as a [`Timer`].
pub fn prepare_pyramid(
    n_sub: usize,
    p: usize,
    r: f64,
    precision: PyramidPrecision,
    frames: usize,
) -> anyhow::Result<Timer> {
    let settings = PyramidSettings {
        modulation_lambda_over_d: r,
        photons_per_subaperture: PHOTONS_PER_SUBAPERTURE,
        noise: true,
        read_noise_e: READ_NOISE_E,
        precision,
        ..PyramidSettings::default()
    };
    let n = n_sub * p;
    let mut pyr = Pyramid::new(&circular_pupil(n, 0.0), n_sub, settings)
        .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let phase = Array2::from_shape_fn((n, n), |_| rng.random_range(-1.7..1.7));
    let mut slopes = Slopes::zeros(n_sub);
    let (m, _) = pyr.sizes();
    let row = BenchRow {
        n_lenslets: n_sub,
        reconstructor: format!("pyramid-wfs r{r}"),
        iterations: pyr.n_points(),
        precision: match precision {
            PyramidPrecision::F64 => "f64",
            PyramidPrecision::F32 => "f32",
        }
        .into(),
        us_per_frame: f64::NAN,
        transform_us: f64::NAN,
        iterate: String::new(),
        window: 0,
        n_modes: m * m,
        n_slopes: 2 * pyr.n_valid(),
        exact_matrix: true,
    };
    Ok(Timer {
        row,
        frame: Box::new(move || pyr.measure(&phase, &mut rng, &mut slopes)),
        transforms: None,
        frames,
        scale: 1.0,
    })
}
