//! Wind-layer identification from telemetry (Poyneer, van Dam & Véran 2009; fourier-control.md
//! §3): peaks of each mode's POL PSD, then a search over velocities `v` for the planes of peaks
//! `f = −k·v T` (cycles per frame) a frozen layer puts in every mode. The sign: a layer moving as
//! `φ(x − vt)` turns mode `k` by `e^{−i2π k·v T}` per frame, whose forward temporal transform
//! peaks at `−k·v T`.

use super::modes::ModeGrid;
use super::telemetry::bin_frequency;

/// One mode's spectral peaks (cycles per frame), strongest first.
#[derive(Debug, Clone, Default)]
pub struct ModePeaks {
    /// The canonical bin.
    pub bin: usize,
    /// Peak frequencies, cycles per frame.
    pub f: Vec<f64>,
}

/// An identified frozen-flow layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer {
    /// Velocity, m/s (`(v_x, v_y)`, the direction the layer moves towards).
    pub v_m_per_s: (f64, f64),
    /// The share of the modes with peaks whose peak this velocity predicts, in `[0, 1]`.
    pub likelihood: f64,
}

/// Settings of the search.
#[derive(Debug, Clone, Copy)]
pub struct SearchParams {
    /// Velocities `|v_x|, |v_y| ≤` this, m/s.
    pub max_m_per_s: f64,
    /// Grid step, m/s.
    pub step_m_per_s: f64,
    /// Frame period, s.
    pub frame_s: f64,
    /// Peaks below this |f| (cycles per frame) carry no velocity (2 Hz at 1 kHz: 0.002).
    pub min_f: f64,
    /// A peak matches a prediction within this, cycles per frame.
    pub tolerance_f: f64,
    /// Layers at most.
    pub max_layers: usize,
    /// Layers below this likelihood are not accepted.
    pub min_likelihood: f64,
}

impl SearchParams {
    /// Velocities per axis of the search grid, `2·max/step + 1`.
    fn side(&self) -> usize {
        (2.0 * self.max_m_per_s / self.step_m_per_s).round() as usize + 1
    }

    /// The velocity of (fractional) grid index `i` along an axis, m/s.
    fn velocity(&self, i: f64) -> f64 {
        -self.max_m_per_s + i * self.step_m_per_s
    }
}

/// Up to `max_peaks` peaks of a two-sided periodogram (FFT order): local maxima above
/// `floor + 3·spread` with `|f| ≥ min_f`, located between bins by a 3-point parabola.
pub fn find_peaks(psd: &[f64], floor: f64, spread: f64, min_f: f64, max_peaks: usize) -> Vec<f64> {
    let l = psd.len();
    let mut found: Vec<(f64, f64)> = Vec::new();
    for j in 0..l {
        let (a, b, c) = (psd[(j + l - 1) % l], psd[j], psd[(j + 1) % l]);
        if !(b > a && b >= c && b > floor + 3.0 * spread) {
            continue;
        }
        let den = a - 2.0 * b + c;
        let shift = if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 };
        let f = bin_frequency(j, l) + shift / l as f64;
        if f.abs() >= min_f {
            found.push((b, f));
        }
    }
    found.sort_by(|x, y| y.0.total_cmp(&x.0));
    found.into_iter().take(max_peaks).map(|(_, f)| f).collect()
}

/// The predicted peak of mode `bin` for velocity `v`, cycles per frame.
fn predicted_f(modes: &ModeGrid, bin: usize, v: (f64, f64), frame_s: f64) -> f64 {
    let (kx, ky) = modes.k_per_m(bin);
    -(kx * v.0 + ky * v.1) * frame_s
}

/// The likelihood map over the velocity grid: for each `v`, matched / possible over the modes
/// with peaks whose predicted |f| lies in `[min_f, ½)`, a match weighing `1 − |Δf|/tolerance` for
/// the nearest peak within the tolerance (so the map peaks at the velocity rather than plateauing
/// over the tolerance); a velocity possible in fewer than 40 % of those modes scores 0 (Poyneer's
/// rule). Row-major `(v_y, v_x)`, side `2·max/step + 1`.
pub fn likelihood_map(modes: &ModeGrid, peaks: &[ModePeaks], s: &SearchParams) -> Vec<f64> {
    let side = s.side();
    let with_peaks = peaks.iter().filter(|p| !p.f.is_empty()).count().max(1);
    let mut map = vec![0.0; side * side];
    for iy in 0..side {
        for ix in 0..side {
            let v = (s.velocity(ix as f64), s.velocity(iy as f64));
            let (mut possible, mut matched) = (0usize, 0.0);
            for p in peaks.iter().filter(|p| !p.f.is_empty()) {
                let f = predicted_f(modes, p.bin, v, s.frame_s);
                if f.abs() < s.min_f || f.abs() >= 0.5 {
                    continue;
                }
                possible += 1;
                let nearest =
                    p.f.iter()
                        .map(|&g| (g - f).abs())
                        .fold(f64::INFINITY, f64::min);
                matched += (1.0 - nearest / s.tolerance_f).max(0.0);
            }
            if possible * 10 >= with_peaks * 4 {
                map[iy * side + ix] = matched / possible as f64;
            }
        }
    }
    map
}

/// Layers from the modes' peaks: the best velocity of the map, refined to the likelihood-weighted
/// centroid of its neighbours within 75 % of the maximum (±2 cells), accepted above
/// `min_likelihood`; the peaks it explains are removed and the search repeats, up to `max_layers`.
pub fn identify_layers(
    modes: &ModeGrid,
    mut peaks: Vec<ModePeaks>,
    s: &SearchParams,
) -> Vec<Layer> {
    let side = s.side();
    let mut layers = Vec::new();
    while layers.len() < s.max_layers {
        let map = likelihood_map(modes, &peaks, s);
        let best = (0..map.len())
            .max_by(|&a, &b| map[a].total_cmp(&map[b]))
            .unwrap_or(0);
        let top = map[best];
        if top.is_nan() || top < s.min_likelihood {
            break;
        }
        let (by, bx) = (best / side, best % side);
        let (mut wsum, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for iy in by.saturating_sub(2)..(by + 3).min(side) {
            for ix in bx.saturating_sub(2)..(bx + 3).min(side) {
                let w = map[iy * side + ix];
                if w >= 0.75 * top {
                    wsum += w;
                    cx += w * ix as f64;
                    cy += w * iy as f64;
                }
            }
        }
        let v = (s.velocity(cx / wsum), s.velocity(cy / wsum));
        layers.push(Layer {
            v_m_per_s: v,
            likelihood: top,
        });
        for p in &mut peaks {
            let f = predicted_f(modes, p.bin, v, s.frame_s);
            p.f.retain(|&g| (g - f).abs() > s.tolerance_f);
        }
    }
    layers
}
