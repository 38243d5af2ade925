//! The controller's periodic estimate from its telemetry: OFC's gains (§2) and PFC's layers and
//! per-mode predictors (§3). PFC keeps, for each mode, whichever of its candidate predictors and
//! OFC's integrator has the smallest error `|z(t) − u(t − d)|²` replayed on the telemetry (the
//! loop's residual plus the noise: what that law would have left), so a mode the layers do not
//! describe stays an integrator.

use super::identify::{Layer, ModePeaks, SearchParams, find_peaks, identify_layers};
use super::kalman::{ModePredictor, kalman_gains, replay_error};
use super::ofc::{bin_phasors, optimal_gain};
use super::telemetry::{Welch, bin_frequency, high_band, noise_floor};
use super::{ControllerKind, FourierController};
use num_complex::Complex64;
use std::f64::consts::PI;

/// Pole radii tried for every component of a mode's model (the aperture, boiling and model error
/// make a frozen layer decay; fourier-control.md §3 accepts 0.95–0.9998).
const POLE_RADII: [f64; 4] = [0.95, 0.98, 0.995, 0.998];
/// Frames replayed before an error is counted (the predictor's own transient).
const SETTLE_FRAMES: usize = 64;
/// The smallest measurement noise a predictor assumes, as a share of its mode's power.
const MIN_NOISE_SHARE: f64 = 1e-2;
/// Peaks kept per mode.
const PEAKS_PER_MODE: usize = 3;

/// One canonical mode's telemetry statistics.
struct ModeStats {
    psd: Vec<f64>,
    /// White-noise variance, rad².
    noise: f64,
    /// Spread of the high band (the peak threshold).
    spread: f64,
}

impl FourierController {
    /// Re-estimates the law from the telemetry (OFC gains; PFC layers and predictors).
    pub(super) fn estimate(&mut self) {
        let Some(t) = &self.telemetry else { return };
        let bins = self.spec.psd_frames;
        let mut welch = Welch::new(bins);
        let phasors = bin_phasors(bins, self.delay);
        let max_gain = self.spec.max_gain_for(self.delay);
        let first = self.report.estimates == 0;
        let rate = if first { 1.0 } else { self.spec.gain_rate };
        let canonical = self.modes.canonical().to_vec();
        let mut series = Vec::new();
        let mut stats = Vec::with_capacity(canonical.len());
        let mut controlled = 0;
        for (pos, &i) in canonical.iter().enumerate() {
            t.series(pos, &mut series);
            let mut psd = vec![0.0; bins];
            welch.psd(&series, &mut psd);
            let floor = noise_floor(&psd);
            let spread = high_band_spread(&psd, floor);
            let g = if i == self.modes.piston() {
                0.0
            } else {
                optimal_gain(&psd, &phasors, self.spec.leak, max_gain).0
            };
            let g = self.gains[i] + rate * (g - self.gains[i]);
            self.gains[i] = g;
            self.gains[self.modes.conjugate(i)] = g;
            controlled += usize::from(g > 0.0);
            stats.push(ModeStats {
                psd,
                noise: floor * bins as f64,
                spread,
            });
        }
        self.report.controlled_modes = controlled;
        if self.spec.kind == ControllerKind::Pfc {
            self.estimate_predictors(&canonical, &stats);
        }
    }

    /// PFC: layers from the modes' peaks, then each mode's best law on its telemetry.
    fn estimate_predictors(&mut self, canonical: &[usize], stats: &[ModeStats]) {
        let bins = self.spec.psd_frames;
        let s = SearchParams {
            max_m_per_s: self.spec.max_wind_m_per_s,
            step_m_per_s: self.spec.wind_step_m_per_s,
            frame_s: self.frame_s,
            min_f: (2.0 * self.frame_s).max(1.0 / bins as f64),
            tolerance_f: 0.5 / bins as f64,
            max_layers: self.spec.layers,
            min_likelihood: self.spec.min_likelihood,
        };
        let peaks: Vec<ModePeaks> = canonical
            .iter()
            .zip(stats)
            .map(|(&bin, st)| ModePeaks {
                bin,
                f: if self.modes.self_conjugate(bin) {
                    Vec::new()
                } else {
                    find_peaks(
                        &st.psd,
                        st.noise / bins as f64,
                        st.spread,
                        0.0,
                        PEAKS_PER_MODE,
                    )
                },
            })
            .collect();
        let for_layers: Vec<ModePeaks> = peaks
            .iter()
            .map(|p| ModePeaks {
                bin: p.bin,
                f: p.f.iter().copied().filter(|f| f.abs() >= s.min_f).collect(),
            })
            .collect();
        let given = &self.spec.given_layers;
        let layers = if given.is_empty() {
            identify_layers(&self.modes, for_layers, &s)
        } else {
            given
                .iter()
                .map(|v| Layer {
                    v_m_per_s: (v[0], v[1]),
                    likelihood: 1.0,
                })
                .collect()
        };
        let Some(t) = &self.telemetry else { return };
        let mut series = Vec::new();
        let mut predicted = 0;
        for (pos, &i) in canonical.iter().enumerate() {
            self.predictors[pos] = None;
            if self.modes.self_conjugate(i) || self.gains[i] == 0.0 {
                continue;
            }
            t.series(pos, &mut series);
            let history = &series[..series.len() - 1];
            let integrator = integrator_error(history, self.gains[i], self.spec.leak, self.delay);
            let (kx, ky) = self.modes.k_per_m(i);
            // the layers' rotations, then the mode's own peaks they do not explain (the pupil
            // mixes neighbouring modes; vibrations)
            let mut rot: Vec<f64> = layers
                .iter()
                .map(|l| -2.0 * PI * (kx * l.v_m_per_s.0 + ky * l.v_m_per_s.1) * self.frame_s)
                .collect();
            for &f in peaks[pos].f.iter().filter(|_| given.is_empty()) {
                let w = 2.0 * PI * f;
                if rot.len() + 1 < super::kalman::MAX_COMPONENTS
                    && rot.iter().all(|r| (r - w).abs() > 2.0 * PI * s.tolerance_f)
                {
                    rot.push(w);
                }
            }
            let st = &stats[pos];
            let powers = component_powers(&st.psd, st.noise / bins as f64, &rot, history, st.noise);
            let mut best: Option<(f64, ModePredictor)> = None;
            for a in POLE_RADII {
                let alpha: Vec<Complex64> = std::iter::once(Complex64::new(a, 0.0))
                    .chain(rot.iter().map(|&w| Complex64::from_polar(a, w)))
                    .collect();
                let (k, _) = kalman_gains(&alpha, &powers, noise_floor_of(st.noise, &powers));
                let mut p = ModePredictor::new(&alpha, &k, self.delay);
                let err = p.prediction_error(history, self.delay, SETTLE_FRAMES);
                if best.as_ref().is_none_or(|(b, _)| err < *b) {
                    best = Some((err, p));
                }
            }
            if let Some((err, p)) = best
                && (err < integrator || !self.spec.replay_guard)
            {
                self.predictors[pos] = Some(Box::new(p));
                self.watch[pos] = (err, err);
                predicted += 1;
            }
        }
        self.report.layer_history.push((self.frame, layers.clone()));
        self.report.layers = layers;
        self.report.predicted_modes = predicted;
    }
}

/// Spread (standard deviation) of a periodogram's high band about its median `floor`.
fn high_band_spread(psd: &[f64], floor: f64) -> f64 {
    let band = high_band(psd);
    (band.iter().map(|p| (p - floor).powi(2)).sum::<f64>() / band.len() as f64).sqrt()
}

/// Variances of a mode's components: the slow part (index 0) and one per layer (rotation `rot`
/// radians per frame). A layer takes the atmospheric PSD (`psd − floor`, ≥ 0) within ±2 bins of
/// its frequency; the slow part the rest of the series' mean square above the noise.
fn component_powers(psd: &[f64], floor: f64, rot: &[f64], z: &[Complex64], noise: f64) -> Vec<f64> {
    let l = psd.len();
    let mut layer = vec![0.0; rot.len()];
    for (j, &p) in psd.iter().enumerate() {
        let f = bin_frequency(j, l);
        let near = rot
            .iter()
            .enumerate()
            .map(|(m, w)| (m, ((f - w / (2.0 * PI)) * l as f64).abs()))
            .filter(|(_, d)| *d <= 2.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((m, _)) = near {
            layer[m] += (p - floor).max(0.0);
        }
    }
    let total = z.iter().map(|v| v.norm_sqr()).sum::<f64>() / z.len().max(1) as f64 - noise;
    let slow = (total - layer.iter().sum::<f64>()).max(1e-6 * total.abs().max(1e-30));
    std::iter::once(slow)
        .chain(layer.iter().map(|p| p.max(1e-9 * slow)))
        .collect()
}

/// The replayed error ([`replay_error`]) of the leaky integrator `u ← c·u + g·e`, after
/// [`SETTLE_FRAMES`].
fn integrator_error(z: &[Complex64], gain: f64, leak: f64, delay: usize) -> f64 {
    let mut u = Complex64::new(0.0, 0.0);
    replay_error(z, delay, SETTLE_FRAMES, |_, e| {
        u = u * leak + e * gain;
        u
    })
}

/// The measurement noise a mode's Kalman filter assumes: the telemetry's floor, at least
/// [`MIN_NOISE_SHARE`] of the mode's modelled power (a noise-free telemetry would make the
/// filter trust a model the aperture only approximates).
fn noise_floor_of(noise: f64, powers: &[f64]) -> f64 {
    noise
        .max(MIN_NOISE_SHARE * powers.iter().sum::<f64>())
        .max(1e-30)
}
