//! Von Kármán phase screens by the FFT method with Johansson & Gavel (1994) sub-harmonics
//! (three levels of 3×3 low-frequency modes).

use super::psd::von_karman_psd;
use crate::fft::{Fft2, signed_index};
use ndarray::Array2;
use num_complex::Complex64;
use rand::Rng;
use rand_distr::StandardNormal;
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// A square phase screen in radians (at the wavelength its r0 is given at), pixel pitch `dx_m`.
#[derive(Debug, Clone)]
pub struct PhaseScreen {
    /// Phase, rad, row = y.
    pub phase_rad: Array2<f64>,
    /// Pixel pitch, m.
    pub dx_m: f64,
}

/// The part of the spectrum a screen keeps. The random draws do not depend on it, so for one
/// seed the screens of [`SpatialBand::Below`] and [`SpatialBand::Above`] at the same cutoff add
/// up to the [`SpatialBand::Full`] screen (the error budget's fitting/aliasing split).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpatialBand {
    /// Every frequency.
    Full,
    /// Only `|fx| < fc` and `|fy| < fc` (cycles/m): the square band a corrector of pitch
    /// `d = 1/(2 fc)` can represent (sub-harmonics included).
    Below(f64),
    /// The complement of [`SpatialBand::Below`]: what such a corrector cannot fit.
    Above(f64),
}

impl SpatialBand {
    /// Whether the frequency `(fx, fy)` (cycles/m) is kept.
    pub fn keeps(self, fx: f64, fy: f64) -> bool {
        let inside = |fc: f64| fx.abs() < fc && fy.abs() < fc;
        match self {
            SpatialBand::Full => true,
            SpatialBand::Below(fc) => inside(fc),
            SpatialBand::Above(fc) => !inside(fc),
        }
    }
}

impl PhaseScreen {
    /// Draws an `n × n` von Kármán screen. Without sub-harmonics the screen is periodic and its
    /// lowest frequency is `1/(n dx)`; with them, frequencies down to `1/(27 n dx)` are added.
    pub fn von_karman(
        n: usize,
        dx_m: f64,
        r0_m: f64,
        outer_scale_m: f64,
        subharmonics: bool,
        rng: &mut impl Rng,
    ) -> Self {
        Self::von_karman_band(
            n,
            dx_m,
            r0_m,
            outer_scale_m,
            subharmonics,
            SpatialBand::Full,
            rng,
        )
    }

    /// [`PhaseScreen::von_karman`] keeping only the frequencies of `band` (the same draws).
    pub fn von_karman_band(
        n: usize,
        dx_m: f64,
        r0_m: f64,
        outer_scale_m: f64,
        subharmonics: bool,
        band: SpatialBand,
        rng: &mut impl Rng,
    ) -> Self {
        Self::von_karman_weighted(n, dx_m, r0_m, outer_scale_m, subharmonics, band, None, rng)
    }

    /// [`PhaseScreen::von_karman_band`] with its power times `share` where
    /// `|fx|, |fy| < below_cycles_per_m` (the same draws): `weight = Some((below, share))`.
    #[allow(clippy::too_many_arguments)] // the screen's statistics, its band and the weight
    pub fn von_karman_weighted(
        n: usize,
        dx_m: f64,
        r0_m: f64,
        outer_scale_m: f64,
        subharmonics: bool,
        band: SpatialBand,
        weight: Option<(f64, f64)>,
        rng: &mut impl Rng,
    ) -> Self {
        let df = 1.0 / (n as f64 * dx_m);
        let w = |fx: f64, fy: f64| match weight {
            Some((fc, share)) if fx.abs() < fc && fy.abs() < fc => share,
            _ => 1.0,
        };
        // without a weight the factor is 1, which leaves every value bit for bit
        let psd = |fx: f64, fy: f64| {
            von_karman_psd((fx * fx + fy * fy).sqrt(), r0_m, outer_scale_m) * w(fx, fy)
        };
        let mut phase = fft_screen(
            n,
            df,
            &|fx, fy| band.keeps(fx, fy).then(|| psd(fx, fy)),
            rng,
        );
        if subharmonics {
            // Sub-harmonics (Lane et al. 1992): three levels of 3 × 3 frequencies around zero,
            // each a separable phasor e^{2πi fx x} e^{2πi fy y} of amplitude `cn`.
            let mut components = Vec::new();
            for level in 1..=3 {
                let dfp = df / 3f64.powi(level);
                for i in -1i32..=1 {
                    for j in -1i32..=1 {
                        let (a, b): (f64, f64) =
                            (rng.sample(StandardNormal), rng.sample(StandardNormal));
                        let (fx, fy) = (j as f64 * dfp, i as f64 * dfp);
                        if (i == 0 && j == 0) || !band.keeps(fx, fy) {
                            continue;
                        }
                        let amp = psd(fx, fy).sqrt() * dfp;
                        let cn = Complex64::new(a, b) * amp;
                        let ex: Vec<Complex64> = (0..n)
                            .map(|col| {
                                Complex64::from_polar(1.0, 2.0 * PI * fx * col as f64 * dx_m)
                            })
                            .collect();
                        components.push((cn, fy, ex));
                    }
                }
            }
            let low = subharmonic_sum(n, dx_m, &components);
            let mean = low.mean().unwrap_or(0.0);
            phase.zip_mut_with(&low, |p, l| *p += l - mean);
        }
        Self {
            phase_rad: phase,
            dx_m,
        }
    }

    /// An `n × n` periodic screen of spectrum `psd(f)` (f in cycles/m, radial), no sub-harmonics:
    /// the test phases of a reconstructor, e.g. white in an annulus of `|f|`.
    pub fn from_radial_psd(
        n: usize,
        dx_m: f64,
        psd: &dyn Fn(f64) -> f64,
        rng: &mut impl Rng,
    ) -> Self {
        let df = 1.0 / (n as f64 * dx_m);
        Self {
            phase_rad: fft_screen(n, df, &|fx, fy| Some(psd(fx.hypot(fy))), rng),
            dx_m,
        }
    }

    /// Side in pixels.
    pub fn n(&self) -> usize {
        self.phase_rad.nrows()
    }

    /// Bicubic (Keys, a = −½) sample of an `out`-sized window whose pixel `(0, 0)` sits at
    /// screen coordinates `(x0_px, y0_px)` (fractional pixels, columns = x), added to `out` with
    /// weight `scale`. Separable: x pass into `tmp`, then y pass. Coordinates wrap periodically.
    pub fn add_window(
        &self,
        x0_px: f64,
        y0_px: f64,
        scale: f64,
        out: &mut Array2<f64>,
        tmp: &mut Vec<f64>,
    ) {
        let n = self.n() as i64;
        let (ix, fx) = (x0_px.floor() as i64, x0_px - x0_px.floor());
        let (iy, fy) = (y0_px.floor() as i64, y0_px - y0_px.floor());
        let (wx, wy) = (keys_weights(fx), keys_weights(fy));
        let (rows, cols) = out.dim();
        tmp.resize((rows + 3) * cols, 0.0);
        let ph = self.phase_rad.as_slice().expect("standard layout");
        let out = out.as_slice_mut().expect("standard layout");
        crate::simd::avx2(
            #[inline(always)]
            || bicubic_window(ph, n, ix, iy, wx, wy, scale, rows, cols, out, tmp),
        );
    }
}

/// The FFT method: a complex normal draw per frequency bin of spacing `df` (every bin draws, so
/// the draws do not depend on the spectrum), scaled by `√psd(fx, fy)·df` where `psd` is `Some`,
/// piston zero; the real part of the inverse transform.
fn fft_screen(
    n: usize,
    df: f64,
    psd: &dyn Fn(f64, f64) -> Option<f64>,
    rng: &mut impl Rng,
) -> Array2<f64> {
    let mut c = vec![Complex64::new(0.0, 0.0); n * n];
    for p in 0..n {
        let fy = signed_index(p, n) as f64 * df;
        for q in 0..n {
            let fx = signed_index(q, n) as f64 * df;
            let (a, b): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
            if p == 0 && q == 0 {
                continue;
            }
            if let Some(w) = psd(fx, fy) {
                c[p * n + q] = Complex64::new(a, b) * (w.sqrt() * df);
            }
        }
    }
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut s = fft.make_scratch();
    fft.inverse(&mut c, &mut s);
    Array2::from_shape_vec((n, n), c.iter().map(|z| z.re).collect()).expect("n × n")
}

/// A sub-harmonic component: amplitude `cn`, frequency `fy` (cycles/m) and its phasor along x
/// at each column.
type Subharmonic = (Complex64, f64, Vec<Complex64>);

/// `Σ_c re(cn_c e^{2πi fy_c y} e^{2πi fx_c x})` on the `n × n` grid of pitch `dx_m`, row by row,
/// each pixel adding the components in their order.
fn subharmonic_sum(n: usize, dx_m: f64, components: &[Subharmonic]) -> Array2<f64> {
    let mut low = Array2::<f64>::zeros((n, n));
    for (row, out) in low.rows_mut().into_iter().enumerate() {
        let out = out.into_slice().expect("standard layout");
        for (cn, fy, ex) in components {
            let ey = cn * Complex64::from_polar(1.0, 2.0 * PI * fy * row as f64 * dx_m);
            for (l, e) in out.iter_mut().zip(ex) {
                *l += (ey * e).re;
            }
        }
    }
    low
}

/// The two passes of [`PhaseScreen::add_window`] (in a function so they can be compiled for AVX2).
#[allow(clippy::too_many_arguments)] // the screen, the window's placement and weights, buffers
#[inline(always)]
fn bicubic_window(
    ph: &[f64],
    n: i64,
    ix: i64,
    iy: i64,
    wx: [f64; 4],
    wy: [f64; 4],
    scale: f64,
    rows: usize,
    cols: usize,
    out: &mut [f64],
    tmp: &mut [f64],
) {
    let nu = n as usize;
    let first = ix - 1; // leftmost tap of output column 0
    let contiguous = first >= 0 && first + cols as i64 + 3 <= n;
    let cols_idx: Vec<usize> = if contiguous {
        Vec::new()
    } else {
        (0..cols + 3)
            .map(|c| (first + c as i64).rem_euclid(n) as usize)
            .collect()
    };
    for r in 0..rows + 3 {
        let yy = (iy + r as i64 - 1).rem_euclid(n) as usize;
        let row = &ph[yy * nu..yy * nu + nu];
        let t = &mut tmp[r * cols..r * cols + cols];
        if contiguous {
            // No wrap (the usual case: screens are sized so runs never wrap): plain slices.
            let src = &row[first as usize..first as usize + cols + 3];
            for (c, o) in t.iter_mut().enumerate() {
                *o = wx[0] * src[c] + wx[1] * src[c + 1] + wx[2] * src[c + 2] + wx[3] * src[c + 3];
            }
        } else {
            for (c, o) in t.iter_mut().enumerate() {
                let g = |b: usize| row[cols_idx[c + b]];
                *o = wx[0] * g(0) + wx[1] * g(1) + wx[2] * g(2) + wx[3] * g(3);
            }
        }
    }
    for r in 0..rows {
        let (t0, t1, t2, t3) = (
            &tmp[r * cols..(r + 1) * cols],
            &tmp[(r + 1) * cols..(r + 2) * cols],
            &tmp[(r + 2) * cols..(r + 3) * cols],
            &tmp[(r + 3) * cols..(r + 4) * cols],
        );
        for (c, o) in out[r * cols..(r + 1) * cols].iter_mut().enumerate() {
            let v = wy[0] * t0[c] + wy[1] * t1[c] + wy[2] * t2[c] + wy[3] * t3[c];
            *o += scale * v;
        }
    }
}

/// Keys cubic-convolution weights for the samples at offsets −1, 0, 1, 2 of a fractional position `t`.
pub(crate) fn keys_weights(t: f64) -> [f64; 4] {
    let a = -0.5;
    let k = |x: f64| {
        let x = x.abs();
        if x <= 1.0 {
            (a + 2.0) * x.powi(3) - (a + 3.0) * x.powi(2) + 1.0
        } else if x < 2.0 {
            a * x.powi(3) - 5.0 * a * x.powi(2) + 8.0 * a * x - 4.0 * a
        } else {
            0.0
        }
    };
    [k(t + 1.0), k(t), k(1.0 - t), k(2.0 - t)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A share of 0 below `fc` is the band above `fc`: the weight scales the same draws.
    #[test]
    fn a_zero_weight_below_the_edge_is_the_band_above_it() {
        let (n, dx, fc) = (32, 0.1, 1.5);
        let draw = |weight: Option<(f64, f64)>, band| {
            let mut rng = crate::random::SimRng::seed_from_u64(5);
            PhaseScreen::von_karman_weighted(n, dx, 0.15, 30.0, true, band, weight, &mut rng)
        };
        let a = draw(Some((fc, 0.0)), SpatialBand::Full);
        let b = draw(None, SpatialBand::Above(fc));
        let worst = (&a.phase_rad - &b.phase_rad)
            .mapv(f64::abs)
            .fold(0.0, |x: f64, y| x.max(*y));
        assert!(worst < 1e-12, "{worst}");
        let full = draw(None, SpatialBand::Full);
        let same = draw(Some((fc, 1.0)), SpatialBand::Full);
        assert_eq!(full.phase_rad, same.phase_rad);
    }
    /// The sub-harmonics summed row by row have the bits of the sum component by component over
    /// the whole grid (the loop as first written).
    #[test]
    fn the_subharmonics_row_by_row_match_the_component_loop_bit_for_bit() {
        let (n, dx) = (37, 0.07);
        let components: Vec<Subharmonic> = (0..8)
            .map(|c| {
                let (fx, fy) = (0.013 * (c as f64 - 3.5), 0.009 * (c as f64 - 2.0));
                let ex = (0..n)
                    .map(|col| Complex64::from_polar(1.0, 2.0 * PI * fx * col as f64 * dx))
                    .collect();
                (
                    Complex64::new(0.3 * c as f64 - 1.0, 0.7 - 0.2 * c as f64),
                    fy,
                    ex,
                )
            })
            .collect();
        let mut want = Array2::<f64>::zeros((n, n));
        for (cn, fy, ex) in &components {
            for row in 0..n {
                let ey = cn * Complex64::from_polar(1.0, 2.0 * PI * fy * row as f64 * dx);
                for col in 0..n {
                    want[[row, col]] += (ey * ex[col]).re;
                }
            }
        }
        let got = subharmonic_sum(n, dx, &components);
        assert!(
            got.iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    /// The window has, pixel for pixel, the bits of the Keys sum
    /// written out (x taps first, then y taps, then scaled and added), inside the screen and
    /// across its periodic edge.
    #[test]
    fn the_window_matches_the_keys_sum_bit_for_bit() {
        let n = 24;
        let screen = PhaseScreen {
            phase_rad: Array2::from_shape_fn((n, n), |(i, j)| {
                ((i * 7919 + j * 104_729) % 1000) as f64 / 250.0 - 2.0
            }),
            dx_m: 0.1,
        };
        let (rows, cols) = (9, 11);
        for (x0, y0) in [(3.25, 4.75), (-1.6, 20.3), (17.9, -2.1)] {
            let mut out = Array2::from_elem((rows, cols), 0.125);
            screen.add_window(x0, y0, 0.7, &mut out, &mut Vec::new());
            let (wx, wy) = (
                keys_weights(x0 - f64::floor(x0)),
                keys_weights(y0 - f64::floor(y0)),
            );
            let at = |i: i64, j: i64| {
                screen.phase_rad[[
                    i.rem_euclid(n as i64) as usize,
                    j.rem_euclid(n as i64) as usize,
                ]]
            };
            let (ix, iy) = (x0.floor() as i64, y0.floor() as i64);
            for (r, c) in (0..rows).flat_map(|r| (0..cols).map(move |c| (r, c))) {
                let t = |a: i64| {
                    let (y, x) = (iy + r as i64 + a - 1, ix + c as i64 - 1);
                    wx[0] * at(y, x)
                        + wx[1] * at(y, x + 1)
                        + wx[2] * at(y, x + 2)
                        + wx[3] * at(y, x + 3)
                };
                let v = wy[0] * t(0) + wy[1] * t(1) + wy[2] * t(2) + wy[3] * t(3);
                let want: f64 = 0.125 + 0.7 * v;
                assert_eq!(
                    out[[r, c]].to_bits(),
                    want.to_bits(),
                    "({r}, {c}) at ({x0}, {y0})"
                );
            }
        }
    }
}
