//! Wind-layer identification from telemetry (Poyneer, van Dam & Véran 2009; fourier-control.md
//! §3): peaks of each mode's POL PSD, then a search over velocities `v` for the planes of peaks
//! `f = −k·v T` (cycles per frame) a frozen layer puts in every mode. The sign: a layer moving as
//! `φ(x − vt)` turns mode `k` by `e^{−i2π k·v T}` per frame, whose forward temporal transform
//! peaks at `−k·v T` — and not at `+k·v T`, which the search uses to tell a layer from the peaks
//! on both sides of zero that the slow part and the noise leave ([`directional_map`]).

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
    /// Its directional likelihood ([`directional_map`]): the share of the modes with peaks whose
    /// peak this velocity predicts, less the share the opposite velocity's would, in `[−1, 1]`.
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
    /// Layers whose directional likelihood ([`directional_map`]) is below this are not accepted.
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
    predicted_at(modes.k_per_m(bin), v, frame_s)
}

/// The predicted peak of the mode of spatial frequency `(k_x, k_y)` (cycles per metre) for
/// velocity `v`, cycles per frame.
fn predicted_at((kx, ky): (f64, f64), v: (f64, f64), frame_s: f64) -> f64 {
    -(kx * v.0 + ky * v.1) * frame_s
}

/// The likelihood map over the velocity grid: for each `v`, matched / possible over the modes
/// with peaks whose predicted |f| lies in `[min_f, ½)`, a match weighing `1 − |Δf|/tolerance` for
/// the nearest peak within the tolerance (so the map peaks at the velocity rather than plateauing
/// over the tolerance); a velocity possible in fewer than 40 % of those modes scores 0 (Poyneer's
/// rule). Row-major `(v_y, v_x)`, side `2·max/step + 1`. Each mode is visited once: along a row
/// of the grid its predicted peak is monotone, so the velocities it can see and those near one of
/// its peaks are runs of the row, found by bisection, and only the latter are evaluated; each
/// velocity's sums take the modes in their order (the map is bit for bit the velocity-by-velocity
/// one, kept as the test's reference).
pub fn likelihood_map(modes: &ModeGrid, peaks: &[ModePeaks], s: &SearchParams) -> Vec<f64> {
    let side = s.side();
    let with_peaks: Vec<&ModePeaks> = peaks.iter().filter(|p| !p.f.is_empty()).collect();
    let v: Vec<f64> = (0..side).map(|i| s.velocity(i as f64)).collect();
    // `possible` as differences along each row (summed at the end), `matched` as is
    let mut starts = vec![0i32; side * (side + 1)];
    let mut matched = vec![0.0; side * side];
    let mut bands: Vec<(usize, usize)> = Vec::with_capacity(4);
    for p in &with_peaks {
        let k = modes.k_per_m(p.bin);
        let kx = k.0;
        for (iy, &vy) in v.iter().enumerate() {
            // the predicted peak of this mode for velocity (vx, vy), cycles per frame: monotone
            // along the row (non-decreasing in `j`, the column read backwards when kx > 0), so
            // each condition on it holds on one run of columns, found by bisection
            let f = |ix: usize| predicted_at(k, (v[ix], vy), s.frame_s);
            let col = |j: usize| if kx > 0.0 { side - 1 - j } else { j };
            let first = |pred: &dyn Fn(f64) -> bool| partition_point(side, |j| !pred(f(col(j))));
            let columns = |j0: usize, j1: usize| {
                if kx > 0.0 {
                    (side - j1, side - j0)
                } else {
                    (j0, j1)
                }
            };
            // seen: min_f ≤ |f| < ½, one run each side of zero
            let positive = columns(first(&|x| x >= s.min_f), first(&|x| x >= 0.5));
            let negative = columns(first(&|x| x > -0.5), first(&|x| x > -s.min_f));
            let row = iy * (side + 1);
            for (c0, c1) in [positive, negative] {
                if c0 < c1 {
                    starts[row + c0] += 1;
                    starts[row + c1] -= 1;
                }
            }
            // matched: only where a peak lies within the tolerance, |g − f| < tolerance
            bands.clear();
            for &gk in &p.f {
                let j0 = first(&|x| gk - x < s.tolerance_f);
                let j1 = first(&|x| gk - x <= -s.tolerance_f);
                if j0 < j1 {
                    bands.push(columns(j0, j1));
                }
            }
            bands.sort_unstable();
            let mut next = 0;
            for &(c0, c1) in &bands {
                for ix in c0.max(next)..c1 {
                    let f = f(ix);
                    if !(f.abs() >= s.min_f && f.abs() < 0.5) {
                        continue;
                    }
                    let nearest =
                        p.f.iter()
                            .map(|&g| (g - f).abs())
                            .fold(f64::INFINITY, f64::min);
                    // the sum over the modes in their order, without its +0 terms
                    matched[iy * side + ix] += (1.0 - nearest / s.tolerance_f).max(0.0);
                }
                next = next.max(c1);
            }
        }
    }
    let mut possible = vec![0u32; side * side];
    for iy in 0..side {
        let mut n = 0i32;
        for ix in 0..side {
            n += starts[iy * (side + 1) + ix];
            possible[iy * side + ix] = n as u32;
        }
    }
    let needed = with_peaks.len().max(1) * 4;
    possible
        .iter()
        .zip(&matched)
        .map(|(&n, &m)| {
            if n as usize * 10 >= needed {
                m / n as f64
            } else {
                0.0
            }
        })
        .collect()
}

/// The directional likelihood: the map less its value at the opposite velocity, `L(v) − L(−v)`.
/// A frozen layer turns each mode one way (its peaks lie at `−k·vT` only), while the slow part,
/// boiling and noise put peaks on both sides of zero and score alike at `±v` — near `v = 0` they
/// would otherwise pass for a slow layer. The grid's cell `side − 1 − i` is the velocity
/// opposite cell `i`'s exactly when `2·max/step` is a whole number (the defaults, 40 and 0.5), and
/// within one step of it otherwise.
pub fn directional_map(map: &[f64]) -> Vec<f64> {
    map.iter()
        .zip(map.iter().rev())
        .map(|(a, b)| a - b)
        .collect()
}

/// The first `j` in `0..n` where `below(j)` is false, for a `below` true on a prefix.
fn partition_point(n: usize, below: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (0, n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if below(mid) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Layers from the modes' peaks: the best velocity of the directional map ([`directional_map`]),
/// refined to the weighted centroid of its neighbours within 75 % of the maximum (±2 cells),
/// accepted at `min_likelihood` or above; the peaks it explains are removed and the search
/// repeats, up to `max_layers`.
pub fn identify_layers(
    modes: &ModeGrid,
    mut peaks: Vec<ModePeaks>,
    s: &SearchParams,
) -> Vec<Layer> {
    let side = s.side();
    let mut layers = Vec::new();
    while layers.len() < s.max_layers {
        let map = directional_map(&likelihood_map(modes, &peaks, s));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reconstruct::ReconGrid;

    /// The map as first written, one velocity at a time over the modes: the reference the
    /// mode-major map must equal bit for bit.
    fn likelihood_map_reference(
        modes: &ModeGrid,
        peaks: &[ModePeaks],
        s: &SearchParams,
    ) -> Vec<f64> {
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

    #[test]
    fn the_mode_major_map_is_the_reference_bit_for_bit() {
        let grid = ReconGrid::new(20, 3, 0.4).expect("grid");
        let modes = ModeGrid::new(&grid);
        let s = SearchParams {
            max_m_per_s: 20.0,
            step_m_per_s: 0.5,
            frame_s: 1e-3,
            min_f: 0.002,
            tolerance_f: 0.5 / 512.0,
            max_layers: 3,
            min_likelihood: 0.1,
        };
        // a layer at (6, −3) m/s plus clutter on both sides of zero, none to five peaks a mode
        let peaks: Vec<ModePeaks> = modes
            .canonical()
            .iter()
            .enumerate()
            .map(|(n, &bin)| {
                let layer = predicted_f(&modes, bin, (6.0, -3.0), s.frame_s);
                let f = [layer, 0.0031, -0.0031, 0.011, -0.2]
                    .into_iter()
                    .take(n % 6)
                    .collect();
                ModePeaks { bin, f }
            })
            .collect();
        let fast = likelihood_map(&modes, &peaks, &s);
        let reference = likelihood_map_reference(&modes, &peaks, &s);
        assert_eq!(fast.len(), reference.len());
        assert!(
            fast.iter()
                .zip(&reference)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(fast.iter().any(|&v| v > 0.5));
        // scattered peaks (a fixed congruential sequence), none to six a mode, on grids whose
        // sides are odd (step 0.5) and where 2·max/step is no whole number (step 0.3)
        let mut x = 12345u64;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let scattered: Vec<ModePeaks> = modes
            .canonical()
            .iter()
            .map(|&bin| {
                let count = (next() * 7.0) as usize;
                let f = (0..count).map(|_| 0.12 * (next() - 0.5)).collect();
                ModePeaks { bin, f }
            })
            .collect();
        for step in [0.5, 0.3] {
            let t = SearchParams {
                step_m_per_s: step,
                ..s
            };
            let fast = likelihood_map(&modes, &scattered, &t);
            let reference = likelihood_map_reference(&modes, &scattered, &t);
            assert!(
                fast.iter()
                    .zip(&reference)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "step {step}"
            );
            assert!(fast.iter().any(|&v| v > 0.0));
        }
        let layers = identify_layers(&modes, peaks, &s);
        assert!(
            (layers[0].v_m_per_s.0 - 6.0).abs() < 0.3 && (layers[0].v_m_per_s.1 + 3.0).abs() < 0.3,
            "{layers:?}"
        );
    }
}
