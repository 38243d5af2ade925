//! Fourier-domain forward models `G̃` of the Shack–Hartmann (paper Eq. 4) and the reconstruction
//! filters `R̃ = G̃*/(|G̃|² + γ W_η/W_φ)` (paper Eq. 3), one function per filter.
//!
//! All filters map phase on the lenslet-corner grid to slopes at lenslet centres, in radians of
//! phase difference across one pitch `d`. References: Poyneer, Gavel & Brase 2002 (Hudgin, Fried);
//! Rigaut, Véran & Lai 1998 and Correia & Teixeira 2014 (continuous-aperture SH and its
//! anti-aliasing Wiener filter); Bond et al. 2017 §2 (difference over `d − d_px`).

use super::grid::ReconGrid;
use num_complex::Complex64;
use std::f64::consts::PI;

/// The slope models of the paper and its references.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// The paper's "Rigaut filter" (OOMAO `'exact'`): derivative over `d_av = d − d/P`,
    /// transverse average over `d`:
    /// `G_x = 2πi d f_x · sinc(d_av f_x) · sinc(d f_y) · e^{iπd(f_x+f_y)}`.
    Rigaut,
    /// Plain Hudgin (Freischlad 1986): `G_x = e^{2πi d f_x} − 1`, slope on the lenslet's lower edge.
    Hudgin,
    /// Poyneer's modified Hudgin (OOMAO `'Hudgin'`): `G_x = (e^{2πi d f_x} − 1)·e^{iπ d f_y}`.
    ModifiedHudgin,
    /// Fried geometry: `G_x = (e^{2πi d f_x} − 1)·½(1 + e^{2πi d f_y})`; blind to waffle.
    Fried,
    /// Rigaut `G` with the aliasing term of Correia & Teixeira 2014 in the denominator.
    Antialias,
}

impl FilterKind {
    pub const ALL: [FilterKind; 5] = [
        FilterKind::Rigaut,
        FilterKind::Hudgin,
        FilterKind::ModifiedHudgin,
        FilterKind::Fried,
        FilterKind::Antialias,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Rigaut => "rigaut",
            FilterKind::Hudgin => "hudgin",
            FilterKind::ModifiedHudgin => "modified-hudgin",
            FilterKind::Fried => "fried",
            FilterKind::Antialias => "antialias",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// `sinc(u) = sin(πu)/(πu)`.
#[inline]
pub fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-12 {
        1.0
    } else {
        (PI * u).sin() / (PI * u)
    }
}

#[inline]
fn cis(theta: f64) -> Complex64 {
    Complex64::from_polar(1.0, theta)
}

/// `(G_x, G_y)` of one filter at one frequency (cycles/m).
pub fn forward_model_at(
    kind: FilterKind,
    grid: &ReconGrid,
    fx: f64,
    fy: f64,
) -> (Complex64, Complex64) {
    let d = grid.pitch_m;
    let i = Complex64::i();
    match kind {
        FilterKind::Rigaut | FilterKind::Antialias => {
            let dav = grid.averaging_length_m();
            let shift = cis(PI * d * (fx + fy));
            let gx = 2.0 * PI * i * d * fx * sinc(dav * fx) * sinc(d * fy) * shift;
            let gy = 2.0 * PI * i * d * fy * sinc(d * fx) * sinc(dav * fy) * shift;
            (gx, gy)
        }
        FilterKind::Hudgin => (cis(2.0 * PI * d * fx) - 1.0, cis(2.0 * PI * d * fy) - 1.0),
        FilterKind::ModifiedHudgin => (
            (cis(2.0 * PI * d * fx) - 1.0) * cis(PI * d * fy),
            (cis(2.0 * PI * d * fy) - 1.0) * cis(PI * d * fx),
        ),
        FilterKind::Fried => (
            (cis(2.0 * PI * d * fx) - 1.0) * 0.5 * (cis(2.0 * PI * d * fy) + 1.0),
            (cis(2.0 * PI * d * fy) - 1.0) * 0.5 * (cis(2.0 * PI * d * fx) + 1.0),
        ),
    }
}

/// Forward model sampled on the `N × N` grid in FFT order.
#[derive(Debug, Clone)]
pub struct ForwardModel {
    pub gx: Vec<Complex64>,
    pub gy: Vec<Complex64>,
}

impl ForwardModel {
    pub fn new(kind: FilterKind, grid: &ReconGrid) -> Self {
        let n = grid.n();
        let mut gx = Vec::with_capacity(n * n);
        let mut gy = Vec::with_capacity(n * n);
        for p in 0..n {
            let fy = grid.freq_per_m(p);
            for q in 0..n {
                let (x, y) = forward_model_at(kind, grid, grid.freq_per_m(q), fy);
                gx.push(x);
                gy.push(y);
            }
        }
        Self { gx, gy }
    }

    /// `|G_x|² + |G_y|²` at each bin.
    pub fn power(&self) -> Vec<f64> {
        self.gx
            .iter()
            .zip(&self.gy)
            .map(|(a, b)| a.norm_sqr() + b.norm_sqr())
            .collect()
    }
}

/// Von Kármán phase PSD `W_φ(f) = 0.022896 r0^{−5/3} (f² + L0^{−2})^{−11/6}` in rad² m²
/// (`f` in cycles/m; r0 at the wavelength the phase is expressed in).
pub fn von_karman_psd(f_per_m: f64, r0_m: f64, outer_scale_m: f64) -> f64 {
    VON_KARMAN_PSD_CONSTANT
        * r0_m.powf(-5.0 / 3.0)
        * (f_per_m * f_per_m + outer_scale_m.powi(-2)).powf(-11.0 / 6.0)
}

/// `(24 Γ(6/5)/5)^{5/6} Γ(11/6)² / (2 π^{11/3})`.
pub const VON_KARMAN_PSD_CONSTANT: f64 = 0.022_895_587_108_555_7;

/// Statistics for the MMSE (Wiener) term of Eq. 3 and for the anti-aliasing filter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mmse {
    /// `γ` of Eq. 3: 0 = least squares, 1 = the true MMSE in this normalisation.
    pub gamma: f64,
    /// Slope-noise variance `σ²`, rad² of phase difference across `d` (WFS wavelength).
    pub noise_var_rad2: f64,
    /// Fried parameter at the WFS wavelength, metres.
    pub r0_m: f64,
    /// Outer scale, metres.
    pub outer_scale_m: f64,
}

/// Noise-to-signal ratio `γ·W_η/W_φ` in the physically consistent normalisation
/// `W_η/W_φ = σ² d² / W_φ(f)`: with the `1/N²` DFT, white slope noise has `E|n̂|² = σ²/N²` and the
/// phase `E|φ̂|² = W_φ/(N d)²`. OOMAO instead uses `σ²/N²` against the continuous `W_φ`, so
/// `γ_OOMAO ≈ (N d)²·γ` (and `π²` more if its noise is in pixel units): `γ = 1` here is the MMSE.
pub fn noise_to_signal(mmse: &Mmse, grid: &ReconGrid, f_per_m: f64) -> f64 {
    mmse.gamma * mmse.noise_var_rad2 * grid.pitch_m.powi(2)
        / von_karman_psd(f_per_m, mmse.r0_m, mmse.outer_scale_m)
}

/// Aliasing terms `(R_Ax, R_Ay) = ((W_Sx − W_Sx0)/W_φ, (W_Sy − W_Sy0)/W_φ)` of the anti-alias filter
/// (Correia & Teixeira 2014, as in OOMAO): the spectrum folded from `f + (m, n)/d`, with OOMAO's fold
/// range `m, n ∈ [−⌊(P−1)/2⌋, ⌈(P−1)/2⌉]` and its sign rule (fold towards the centre).
pub fn aliasing_terms(
    grid: &ReconGrid,
    fx: f64,
    fy: f64,
    r0_m: f64,
    outer_scale_m: f64,
) -> (f64, f64) {
    let d = grid.pitch_m;
    let dav = grid.averaging_length_m();
    let m = grid.pixels_per_lenslet as i64 - 1;
    let (lo, hi) = (-(m / 2), (m + 1) / 2);
    let slope_psd = |kx: f64, ky: f64| {
        let w = von_karman_psd((kx * kx + ky * ky).sqrt(), r0_m, outer_scale_m);
        let sx = w * (2.0 * PI * d * kx).powi(2) * (sinc(dav * kx) * sinc(d * ky)).powi(2);
        let sy = w * (2.0 * PI * d * ky).powi(2) * (sinc(d * kx) * sinc(dav * ky)).powi(2);
        (sx, sy)
    };
    let (mut wsx, mut wsy) = (0.0, 0.0);
    for mi in lo..=hi {
        for ni in lo..=hi {
            let kx = if fx < 0.0 {
                fx + mi as f64 / d
            } else {
                fx - mi as f64 / d
            };
            let ky = if fy < 0.0 {
                fy + ni as f64 / d
            } else {
                fy - ni as f64 / d
            };
            let (a, b) = slope_psd(kx, ky);
            wsx += a;
            wsy += b;
        }
    }
    let (a0, b0) = slope_psd(fx, fy);
    let wphi = von_karman_psd((fx * fx + fy * fy).sqrt(), r0_m, outer_scale_m);
    ((wsx - a0) / wphi, (wsy - b0) / wphi)
}

/// Reconstruction filters `R̃_x, R̃_y` (Eq. 3) in FFT order, zero at `f = 0` and where the
/// denominator vanishes (modes the model cannot see, e.g. waffle for Fried).
#[derive(Debug, Clone)]
pub struct ReconFilter {
    pub rx: Vec<Complex64>,
    pub ry: Vec<Complex64>,
}

impl ReconFilter {
    pub fn new(
        kind: FilterKind,
        grid: &ReconGrid,
        g: &ForwardModel,
        mmse: Option<&Mmse>,
        aliasing_gain: f64,
    ) -> Self {
        let n = grid.n();
        let mut rx = vec![Complex64::new(0.0, 0.0); n * n];
        let mut ry = rx.clone();
        for p in 0..n {
            let fy = grid.freq_per_m(p);
            for q in 0..n {
                let k = p * n + q;
                if k == 0 {
                    continue;
                }
                let fx = grid.freq_per_m(q);
                let g2 = g.gx[k].norm_sqr() + g.gy[k].norm_sqr();
                let nsr = mmse.map_or(0.0, |m| {
                    noise_to_signal(m, grid, (fx * fx + fy * fy).sqrt())
                });
                let (ax, ay) = match (kind, mmse) {
                    (FilterKind::Antialias, Some(m)) if aliasing_gain != 0.0 => {
                        let (ax, ay) = aliasing_terms(grid, fx, fy, m.r0_m, m.outer_scale_m);
                        (aliasing_gain * ax, aliasing_gain * ay)
                    }
                    _ => (0.0, 0.0),
                };
                let (dx, dy) = (g2 + nsr + ax, g2 + nsr + ay);
                if dx > 1e-12 {
                    rx[k] = g.gx[k].conj() / dx;
                }
                if dy > 1e-12 {
                    ry[k] = g.gy[k].conj() / dy;
                }
            }
        }
        Self { rx, ry }
    }
}
