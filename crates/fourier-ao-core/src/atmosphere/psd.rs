//! Von Kármán turbulence statistics: the phase power spectral density, the phase variance and the
//! structure function (OOMAO `phaseStats`; algorithms.md §2). Phase in radians at the wavelength
//! `r0` is given at.

use std::f64::consts::PI;

/// `(24 Γ(6/5)/5)^{5/6} Γ(11/6)² / (2 π^{11/3})`.
pub const VON_KARMAN_PSD_CONSTANT: f64 = 0.022_895_587_108_555_7;

/// Von Kármán phase PSD `W_φ(f) = 0.022896 r0^{−5/3} (f² + L0^{−2})^{−11/6}` in rad² m²
/// (`f` in cycles/m; r0 at the wavelength the phase is expressed in).
pub fn von_karman_psd(f_per_m: f64, r0_m: f64, outer_scale_m: f64) -> f64 {
    VON_KARMAN_PSD_CONSTANT
        * r0_m.powf(-5.0 / 3.0)
        * (f_per_m * f_per_m + outer_scale_m.powi(-2)).powf(-11.0 / 6.0)
}

/// Phase variance of von Kármán turbulence, rad²:
/// `σ² = (24Γ(6/5)/5)^{5/6} Γ(11/6)Γ(5/6)/(2π^{8/3}) (L0/r0)^{5/3}`.
pub fn von_karman_variance(r0_m: f64, outer_scale_m: f64) -> f64 {
    0.086_314_329_911_834_6 * (outer_scale_m / r0_m).powf(5.0 / 3.0)
}

/// Modified Bessel function `K_ν(x)`, `x > 0`, from `∫₀^∞ e^{−x cosh t} cosh(νt) dt`.
pub fn bessel_k(nu: f64, x: f64) -> f64 {
    let t_max = (2.0 * (60.0 / x).max(1.0)).ln().max(1.0) + 2.0;
    let steps = 4000;
    let h = t_max / steps as f64;
    let f = |t: f64| (-x * t.cosh()).exp() * (nu * t).cosh();
    let mut s = 0.5 * (f(0.0) + f(t_max));
    for k in 1..steps {
        s += f(k as f64 * h);
    }
    s * h
}

/// Von Kármán phase structure function `D(ρ) = 2[σ² − C(ρ)]`, rad², with
/// `C(ρ) = c'(L0/r0)^{5/3}(2πρ/L0)^{5/6}K_{5/6}(2πρ/L0)`, `c' = (24Γ(6/5)/5)^{5/6}Γ(11/6)/(2^{5/6}π^{8/3})`.
pub fn von_karman_structure_function(rho_m: f64, r0_m: f64, outer_scale_m: f64) -> f64 {
    if rho_m <= 0.0 {
        return 0.0;
    }
    let u = 2.0 * PI * rho_m / outer_scale_m;
    let c = 0.085_830_681_062_285_5;
    let cov =
        c * (outer_scale_m / r0_m).powf(5.0 / 3.0) * u.powf(5.0 / 6.0) * bessel_k(5.0 / 6.0, u);
    2.0 * (von_karman_variance(r0_m, outer_scale_m) - cov)
}

/// Fried parameter at another wavelength (`r0 ∝ λ^{6/5}`).
pub fn r0_at_wavelength(r0_m: f64, r0_wavelength_m: f64, wavelength_m: f64) -> f64 {
    r0_m * (wavelength_m / r0_wavelength_m).powf(1.2)
}
