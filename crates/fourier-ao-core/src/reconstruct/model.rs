//! Forward models `G̃(f)`: a sensor's linear response to phase in the Fourier domain (paper Eq. 1:
//! `s̃ = G̃ φ̃ + η̃`), for phase on the lenslet-corner grid of pitch `d` and slopes centred on the
//! lenslets (the `e^{iπd(f_x+f_y)}` half-pitch shift). The reconstruction filters (Eq. 3) and the
//! Gerchberg projector are built from a model sampled on the grid, so a sensor brings its own
//! model (the Shack–Hartmann the paper's Rigaut filter; a pyramid its own non-gradient response)
//! and everything downstream is unchanged.
//!
//! References: Poyneer, Gavel & Brase 2002 (Hudgin, Fried); Rigaut, Véran & Lai 1998 and Correia &
//! Teixeira 2014 (continuous-aperture SH and its aliasing spectrum); Bond et al. 2017 §2.

use super::grid::ReconGrid;
use crate::atmosphere::psd::von_karman_psd;
use num_complex::Complex64;
use std::f64::consts::PI;

/// A sensor's response `(G̃_x, G̃_y)` in slopes (radians of phase difference across `d`) per radian
/// of phase, as a function of spatial frequency.
pub trait ForwardModel: Send + Sync + std::fmt::Debug {
    /// `(G̃_x, G̃_y)` at `(f_x, f_y)` cycles/m on a grid of pitch `pitch_m`.
    fn response(&self, pitch_m: f64, fx: f64, fy: f64) -> (Complex64, Complex64);

    /// Aliasing terms `(R_Ax, R_Ay)` of the anti-alias filter at `(f_x, f_y)` (Correia & Teixeira
    /// 2014), where the model defines the spectrum folded onto the lenslet band; `None` otherwise.
    fn aliasing_terms(
        &self,
        _pitch_m: f64,
        _fx: f64,
        _fy: f64,
        _r0_m: f64,
        _outer_scale_m: f64,
    ) -> Option<(f64, f64)> {
        None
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

/// The Shack–Hartmann as the paper models it (the "Rigaut filter", OOMAO `'exact'`): the
/// derivative is a difference over `d_av = d − d/P` (the span between the first and last of the
/// `P` pupil samples of a lenslet), the transverse average is over `d`:
/// `G_x = 2πi d f_x · sinc(d_av f_x) · sinc(d f_y) · e^{iπd(f_x+f_y)}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShackHartmannModel {
    /// Pupil samples per lenslet `P` (the SH's `d_px = d/P`).
    pub samples_per_lenslet: usize,
}

impl ShackHartmannModel {
    /// Averaging length `d_av = d − d/P` (metres).
    pub fn averaging_length_m(&self, pitch_m: f64) -> f64 {
        pitch_m * (1.0 - 1.0 / self.samples_per_lenslet as f64)
    }
}

impl ForwardModel for ShackHartmannModel {
    fn response(&self, d: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        let i = Complex64::i();
        let dav = self.averaging_length_m(d);
        let shift = cis(PI * d * (fx + fy));
        let gx = 2.0 * PI * i * d * fx * sinc(dav * fx) * sinc(d * fy) * shift;
        let gy = 2.0 * PI * i * d * fy * sinc(d * fx) * sinc(dav * fy) * shift;
        (gx, gy)
    }

    /// `((W_Sx − W_Sx0)/W_φ, (W_Sy − W_Sy0)/W_φ)`: the slope spectrum folded from `f + (m, n)/d`,
    /// with OOMAO's fold range `m, n ∈ [−⌊(P−1)/2⌋, ⌈(P−1)/2⌉]` and its sign rule (fold towards
    /// the centre).
    fn aliasing_terms(
        &self,
        d: f64,
        fx: f64,
        fy: f64,
        r0_m: f64,
        outer_scale_m: f64,
    ) -> Option<(f64, f64)> {
        let dav = self.averaging_length_m(d);
        let m = self.samples_per_lenslet as i64 - 1;
        let (lo, hi) = (-(m / 2), (m + 1) / 2);
        let slope_psd = |kx: f64, ky: f64| {
            let w = von_karman_psd((kx * kx + ky * ky).sqrt(), r0_m, outer_scale_m);
            let sx = w * (2.0 * PI * d * kx).powi(2) * (sinc(dav * kx) * sinc(d * ky)).powi(2);
            let sy = w * (2.0 * PI * d * ky).powi(2) * (sinc(d * kx) * sinc(dav * ky)).powi(2);
            (sx, sy)
        };
        let fold = |f: f64, k: i64| {
            if f < 0.0 {
                f + k as f64 / d
            } else {
                f - k as f64 / d
            }
        };
        let (mut wsx, mut wsy) = (0.0, 0.0);
        for mi in lo..=hi {
            for ni in lo..=hi {
                let (a, b) = slope_psd(fold(fx, mi), fold(fy, ni));
                wsx += a;
                wsy += b;
            }
        }
        let (a0, b0) = slope_psd(fx, fy);
        let wphi = von_karman_psd((fx * fx + fy * fy).sqrt(), r0_m, outer_scale_m);
        Some(((wsx - a0) / wphi, (wsy - b0) / wphi))
    }
}

/// Plain Hudgin (Freischlad 1986): `G_x = e^{2πi d f_x} − 1`, the slope on the lenslet's lower edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HudginModel;

impl ForwardModel for HudginModel {
    fn response(&self, d: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        (cis(2.0 * PI * d * fx) - 1.0, cis(2.0 * PI * d * fy) - 1.0)
    }
}

/// Poyneer's modified Hudgin (OOMAO `'Hudgin'`): `G_x = (e^{2πi d f_x} − 1)·e^{iπ d f_y}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModifiedHudginModel;

impl ForwardModel for ModifiedHudginModel {
    fn response(&self, d: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        (
            (cis(2.0 * PI * d * fx) - 1.0) * cis(PI * d * fy),
            (cis(2.0 * PI * d * fy) - 1.0) * cis(PI * d * fx),
        )
    }
}

/// Fried geometry: `G_x = (e^{2πi d f_x} − 1)·½(1 + e^{2πi d f_y})`; blind to waffle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FriedModel;

impl ForwardModel for FriedModel {
    fn response(&self, d: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        (
            (cis(2.0 * PI * d * fx) - 1.0) * 0.5 * (cis(2.0 * PI * d * fy) + 1.0),
            (cis(2.0 * PI * d * fy) - 1.0) * 0.5 * (cis(2.0 * PI * d * fx) + 1.0),
        )
    }
}

/// A forward model sampled on the `N × N` grid in FFT order (row = `f_y`, column = `f_x`).
#[derive(Debug, Clone)]
pub struct SampledModel {
    /// `G̃_x`.
    pub gx: Vec<Complex64>,
    /// `G̃_y`.
    pub gy: Vec<Complex64>,
}

impl SampledModel {
    /// `model` sampled on `grid`.
    pub fn new(model: &dyn ForwardModel, grid: &ReconGrid) -> Self {
        let n = grid.n();
        let mut gx = Vec::with_capacity(n * n);
        let mut gy = Vec::with_capacity(n * n);
        for p in 0..n {
            let fy = grid.freq_per_m(p);
            for q in 0..n {
                let (x, y) = model.response(grid.pitch_m, grid.freq_per_m(q), fy);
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

/// The modulated pyramid's linear response (reference `pyramid.md` §2.2, §2.4): the geometric
/// closed form of a point PSF modulated on a circle of `R` λ/D in two dimensions,
/// `G^P_x(f) = (i/η)·W_x(fD)·sinc(d fx)·sinc(d fy)·e^{iπd(fx+fy)}` in the harness's sign
/// (signal per radian of phase; `D = nL·d`). Within 1–4 % of the diffractive pyramid away from
/// `|ν| ≈ R`; OOMAO's separable filter is right on the axes only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PyramidModel {
    /// Which `W` the model uses (the closed form unless comparing).
    pub response: PyramidResponse,
    /// Subapertures across the pupil, `nL`.
    pub n_sub: usize,
    /// The modulation radius the optics realise, λ/D (OOPAO's `R·N/(N − 1)`).
    pub modulation_lambda_over_d: f64,
    /// Valid-pixel light per incident subaperture flux (the global normalisation's gain `1/η`).
    pub eta: f64,
}

/// The pyramid's `W_x(ν)`: the 2-D closed form, or for comparison OOMAO's separable filter and the
/// gradient approximation (reference `pyramid.md` §2.4, §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum PyramidResponse {
    /// [`pyramid_w`], the 2-D closed form.
    #[default]
    ClosedForm,
    /// OOMAO `fourierReconstructor(…, 'filter', 'pyramid')`: `(2/π) asin(νx/R)` below `R`,
    /// `sign(νx)` above, independent of `νy` (right on the axes, 2× too high off them).
    #[cfg_attr(feature = "serde", serde(rename = "oomao-1d"))]
    Oomao1d,
    /// The slope-sensor limit `(2/π) νx/R`, unsaturated.
    Gradient,
    /// Measured by pokes on the sensor at the reconstruction grid's frequencies
    /// ([`crate::wfs::pyramid::MeasuredPyramidModel`]); where a model is needed without the
    /// sensor at hand (the analytic noise terms), the closed form stands in.
    Measured,
}

impl PyramidResponse {
    /// `W_x(ν)` of this response for a modulation radius `r` λ/D.
    pub fn w(self, nu_x: f64, nu_y: f64, r: f64) -> f64 {
        match self {
            PyramidResponse::ClosedForm | PyramidResponse::Measured => pyramid_w(nu_x, nu_y, r),
            PyramidResponse::Oomao1d => {
                if r <= 0.0 || nu_x.abs() >= r {
                    if nu_x == 0.0 { 0.0 } else { nu_x.signum() }
                } else {
                    2.0 / PI * (nu_x / r).asin()
                }
            }
            PyramidResponse::Gradient => {
                if r > 0.0 {
                    2.0 / PI * nu_x / r
                } else {
                    0.0
                }
            }
        }
    }
}

/// `W_x(ν)` of the closed form for a modulation radius `r` λ/D, `ν` in cycles per pupil:
/// `a = asin(min(|νx|/R, 1))`, `b` likewise for `νy`; `sign(νx)·(2/π)·a` when `a + b ≤ π/2`,
/// else `sign(νx)·(1/2 + (a − b)/π)` (the phase-sensor region, where `W_x + W_y = 1`).
pub fn pyramid_w(nu_x: f64, nu_y: f64, r: f64) -> f64 {
    if nu_x == 0.0 {
        return 0.0;
    }
    let angle = |nu: f64| {
        if nu == 0.0 {
            0.0
        } else if r <= 0.0 {
            PI / 2.0
        } else {
            (nu.abs() / r).min(1.0).asin()
        }
    };
    let (a, b) = (angle(nu_x), angle(nu_y));
    let w = if a + b <= PI / 2.0 + 1e-12 {
        2.0 / PI * a
    } else {
        0.5 + (a - b) / PI
    };
    w * nu_x.signum()
}

impl ForwardModel for PyramidModel {
    fn response(&self, d: f64, fx: f64, fy: f64) -> (Complex64, Complex64) {
        let diameter = self.n_sub as f64 * d;
        let (nx, ny) = (fx * diameter, fy * diameter);
        let r = self.modulation_lambda_over_d;
        let common =
            Complex64::i() / self.eta * sinc(d * fx) * sinc(d * fy) * cis(PI * d * (fx + fy));
        let w = |a: f64, b: f64| self.response.w(a, b, r);
        (common * w(nx, ny), common * w(ny, nx))
    }
}

#[cfg(test)]
mod pyramid_tests {
    use super::*;

    #[test]
    fn the_closed_form_has_the_references_values() {
        // pyramid.md §5, R = 3.
        for (nu, w) in [
            ((0.5, 0.0), 0.1066),
            ((1.0, 0.0), 0.2163),
            ((2.0, 0.0), 0.4646),
            ((3.0, 0.0), 1.0),
            ((2.0, 2.0), 0.4646),
            ((2.5, 2.5), 0.5),
            ((0.5, 6.0), 0.0533),
            ((1.0, 6.0), 0.1082),
            ((6.0, 0.5), 0.9467),
            ((10.0, 10.0), 0.5),
        ] {
            let got = pyramid_w(nu.0, nu.1, 3.0);
            assert!((got - w).abs() < 5e-5, "{nu:?}: {got} against {w}");
            assert!(
                (pyramid_w(-nu.0, nu.1, 3.0) + got).abs() < 1e-15,
                "odd in νx"
            );
        }
        // Unmodulated: 1 on the axis, 1/2 elsewhere; nothing along νx = 0.
        assert_eq!(pyramid_w(2.0, 0.0, 0.0), 1.0);
        assert_eq!(pyramid_w(2.0, 1.0, 0.0), 0.5);
        assert_eq!(pyramid_w(0.0, 4.0, 3.0), 0.0);
        // The phase-sensor region: W_x + W_y = 1.
        let (x, y) = (2.9, 2.4);
        assert!((pyramid_w(x, y, 3.0) + pyramid_w(y, x, 3.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn oomaos_filter_and_the_gradient_differ_from_the_closed_form_where_the_reference_says() {
        // pyramid.md §2.3 (the table's /η values, η = 0.915, R_eff = 3.0126): OOMAO 1-D is right
        // on the axis and 2× too high on the diagonal; the gradient grows without bound.
        let (r, eta) = (3.0126, 0.915);
        let o = |x, y| PyramidResponse::Oomao1d.w(x, y, r) / eta;
        let c = |x, y| PyramidResponse::ClosedForm.w(x, y, r) / eta;
        assert!((o(0.5, 0.0) - 0.116).abs() < 1e-3 && (o(1.0, 0.0) - 0.235).abs() < 1e-3);
        assert!((o(10.0, 10.0) - 1.093).abs() < 1e-3 && (c(10.0, 10.0) - 0.546).abs() < 1e-3);
        assert!((o(0.5, 6.0) - 0.116).abs() < 1e-3 && (c(0.5, 6.0) - 0.058).abs() < 1e-3);
        let g = PyramidResponse::Gradient.w(10.0, 0.0, r);
        assert!((g - 2.0 / PI * 10.0 / r).abs() < 1e-12 && g > 2.0);
    }

    #[test]
    fn the_pyramid_model_is_a_gradient_sensor_well_below_the_modulation() {
        // ν ≪ R: G^P_x ≈ (i/η)(2/π) ν/R, the SH's 2πi d f times nL/(π² R η).
        let m = PyramidModel {
            response: PyramidResponse::ClosedForm,
            n_sub: 40,
            modulation_lambda_over_d: 3.0126,
            eta: 0.915,
        };
        let d = 0.2;
        let fx = 0.02 / (40.0 * d); // 0.02 cycles per pupil
        let (gx, gy) = m.response(d, fx, 0.0);
        let sh = 2.0 * PI * d * fx;
        let ratio = gx.norm() / sh;
        let want = 40.0 / (PI * PI * 3.0126 * 0.915);
        assert!((ratio / want - 1.0).abs() < 1e-3, "{ratio} against {want}");
        assert!(gy.norm() < 1e-15);
    }
}
