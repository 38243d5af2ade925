//! How a phase estimate becomes DM commands: the projections and the Fourier least-squares
//! projector on the actuator lattice.

use super::*;

/// How a phase estimate becomes DM commands (reference §3.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum DmProjection {
    /// (d) Least-squares fit of the pupil estimate by the influence functions, weighted by the
    /// pupil transmission.
    #[default]
    LeastSquares,
    /// (b) Fourier deconvolution of the grid phase by the DM transfer, `â = Φ̂/Hd` (OOMAO's
    /// `dmFilter`): the mirror then passes through the estimate at the actuators; waffle gains
    /// `Hd(0)/Hd(waffle)` (27.5 at c = 0.35).
    Deconvolution,
    /// (c) The least-squares fit in the Fourier domain of the band-limited grid phase,
    /// `â = Φ̂ ĥ(u)/Σ_m |ĥ(u + m)|²` (`ĥ` the continuous influence spectrum, `u` in cycles per
    /// pitch).
    FourierLeastSquares,
    /// (P2 of `non-cartesian-dm.md`) The estimate sampled at the actuators divided by the
    /// flat-command gain `Hd(0)`: the cheap baseline, right at DC, attenuated as `Hd(f)/Hd(0)`
    /// at high frequencies.
    Sampling,
    /// Not a projection of the Fourier estimate: the slopes → commands matrix calibrated on the
    /// sensor by push–pull and inverted by a truncated SVD (`correct::calibration`, feature
    /// `mvm`), what OOPAO and OOMAO users run.
    CalibratedMvm,
}

/// Continuous spectrum of one axis of the influence function in pitch units,
/// `ĥ(u) = √(2π) s e^{−2π² s² u²}`, `s = σ/d`.
fn influence_spectrum_1d(u: f64, coupling: f64) -> f64 {
    let s = sigma_over_pitch(coupling);
    (2.0 * std::f64::consts::PI).sqrt()
        * s
        * (-2.0 * std::f64::consts::PI.powi(2) * s * s * u * u).exp()
}

/// One axis of the Fourier least-squares gain, `ĥ(u)/Σ_m ĥ(u + m)²`.
fn fourier_ls_gain_1d(u: f64, coupling: f64) -> f64 {
    let den: f64 = (-6..=6)
        .map(|m| influence_spectrum_1d(u + m as f64, coupling).powi(2))
        .sum();
    influence_spectrum_1d(u, coupling) / den
}

/// The Fourier-domain projection on the reconstructor's `N × N` grid (window `w`: actuator
/// `(k, l)` is grid point `(k + w, l + w)`): [`DmProjection::Deconvolution`] or
/// [`DmProjection::FourierLeastSquares`] of the reconstructor's phase spectrum.
pub struct FourierProjector {
    fft: Fft2<f64>,
    scratch: Fft2Scratch<f64>,
    /// Real gain per frequency in the spectrum's transposed layout.
    gain_t: Vec<f64>,
    buf: Vec<Complex64>,
    out: Vec<Complex64>,
    n: usize,
    window: usize,
}

impl FourierProjector {
    /// The projector for grid `n`, window `window` and influence coupling `coupling`
    /// (`projection` other than the two Fourier ones gives the Fourier least squares).
    pub fn new(n: usize, window: usize, coupling: f64, projection: DmProjection) -> Self {
        let fft = Fft2::new(n, &mut FftPlanner::new());
        let gain_1d = |k: usize| {
            let u = signed_index(k, n) as f64 / n as f64;
            match projection {
                DmProjection::Deconvolution => 1.0 / transfer_1d(u, coupling),
                DmProjection::Sampling => 1.0 / transfer_1d(0.0, coupling),
                _ => fourier_ls_gain_1d(u, coupling),
            }
        };
        // Transposed layout: position `q·n + p` holds frequency row `p`, column `q`.
        let gain_t = (0..n * n)
            .map(|kt| gain_1d(kt % n) * gain_1d(kt / n))
            .collect();
        Self {
            scratch: fft.make_scratch(),
            fft,
            gain_t,
            buf: vec![Complex64::new(0.0, 0.0); n * n],
            out: vec![Complex64::new(0.0, 0.0); n * n],
            n,
            window,
        }
    }

    /// Commands at the DM's valid actuators into `a` (`n_side²`, row-major, zero elsewhere): the
    /// projection of the phase spectrum `spectrum_t` (transposed layout, as
    /// [`crate::reconstruct::Reconstructor::spectrum`]) times `scale` (metres per radian of the
    /// estimate, or 1 for radians).
    pub fn commands(
        &mut self,
        spectrum_t: &[Complex64],
        valid: &Array2<bool>,
        scale: f64,
        a: &mut [f64],
    ) {
        for ((b, s), g) in self.buf.iter_mut().zip(spectrum_t).zip(&self.gain_t) {
            *b = s * g;
        }
        self.fft
            .inverse_transposed(&mut self.buf, &mut self.out, &mut self.scratch);
        let side = valid.nrows();
        for ((k, l), &v) in valid.indexed_iter() {
            a[k * side + l] = if v {
                self.out[(k + self.window) * self.n + l + self.window].re * scale
            } else {
                0.0
            };
        }
    }
}
