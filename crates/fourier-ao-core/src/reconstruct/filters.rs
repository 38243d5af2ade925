//! Reconstruction filters `R̃ = G̃*/(|G̃|² + γ W_η/W_φ)` (paper Eq. 3) from a sampled forward model,
//! optionally with the aliasing term of the anti-alias filter (Correia & Teixeira 2014).

use super::grid::ReconGrid;
use super::model::{ForwardModel, FriedModel, HudginModel, ModifiedHudginModel, SampledModel};
use crate::atmosphere::psd::von_karman_psd;
use num_complex::Complex64;
use std::sync::Arc;

/// The filters the paper and its references name: which forward model the reconstructor assumes
/// and whether the aliasing term is added. The one vocabulary of experiment files and the CLI.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum FilterKind {
    /// The sensor's own model; for the Shack–Hartmann the paper's "Rigaut filter" (OOMAO
    /// `'exact'`): derivative over `d − d/P`, transverse average over `d`.
    Rigaut,
    /// Plain Hudgin (Freischlad 1986), slope on the lenslet's lower edge.
    Hudgin,
    /// Poyneer's modified Hudgin (OOMAO `'Hudgin'`).
    ModifiedHudgin,
    /// Fried geometry; blind to waffle.
    Fried,
    /// The sensor's own model with the aliasing term of Correia & Teixeira 2014 in the denominator.
    Antialias,
}

impl FilterKind {
    /// Every filter, in the order the CLI lists them.
    pub const ALL: [FilterKind; 5] = [
        FilterKind::Rigaut,
        FilterKind::Hudgin,
        FilterKind::ModifiedHudgin,
        FilterKind::Fried,
        FilterKind::Antialias,
    ];

    /// The filter's name as files and the CLI spell it.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Rigaut => "rigaut",
            FilterKind::Hudgin => "hudgin",
            FilterKind::ModifiedHudgin => "modified-hudgin",
            FilterKind::Fried => "fried",
            FilterKind::Antialias => "antialias",
        }
    }

    /// The forward model this filter assumes, given the sensor's own.
    pub fn model(self, sensor: Arc<dyn ForwardModel>) -> Arc<dyn ForwardModel> {
        match self {
            FilterKind::Rigaut | FilterKind::Antialias => sensor,
            FilterKind::Hudgin => Arc::new(HudginModel),
            FilterKind::ModifiedHudgin => Arc::new(ModifiedHudginModel),
            FilterKind::Fried => Arc::new(FriedModel),
        }
    }

    /// Whether the filter adds the aliasing term.
    pub fn antialias(self) -> bool {
        self == FilterKind::Antialias
    }
}

/// Statistics for the MMSE (Wiener) term of Eq. 3 and for the anti-aliasing filter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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

impl Mmse {
    /// `γ ≥ 0`, `σ² ≥ 0`, `r0 > 0`, `L0 > 0`, all finite.
    pub fn is_valid(&self) -> bool {
        self.gamma >= 0.0
            && self.gamma.is_finite()
            && self.noise_var_rad2 >= 0.0
            && self.noise_var_rad2.is_finite()
            && self.r0_m > 0.0
            && self.outer_scale_m > 0.0
    }
}

/// Noise-to-signal ratio `γ·W_η/W_φ` in the physically consistent normalisation
/// `W_η/W_φ = σ² d² / W_φ(f)`: with the `1/N²` DFT, white slope noise has `E|n̂|² = σ²/N²` and the
/// phase `E|φ̂|² = W_φ/(N d)²`. OOMAO instead uses `σ²/N²` against the continuous `W_φ`, so
/// `γ_OOMAO ≈ (N d)²·γ` (and `π²` more if its noise is in pixel units): `γ = 1` here is the MMSE.
pub fn noise_to_signal(mmse: &Mmse, grid: &ReconGrid, f_per_m: f64) -> f64 {
    mmse.gamma * mmse.noise_var_rad2 * grid.pitch_m.powi(2)
        / von_karman_psd(f_per_m, mmse.r0_m, mmse.outer_scale_m)
}

/// Reconstruction filters `R̃_x, R̃_y` (Eq. 3) in FFT order, zero at `f = 0` and where the
/// denominator vanishes (modes the model cannot see, e.g. waffle for Fried).
#[derive(Debug, Clone)]
pub struct ReconFilter {
    /// `R̃_x`, FFT order.
    pub rx: Vec<Complex64>,
    /// `R̃_y`, FFT order.
    pub ry: Vec<Complex64>,
}

impl ReconFilter {
    /// `antialias` is the gain `k_A` of the aliasing term (`None`: no term); it needs `mmse` for
    /// r0 and L0 and a model that defines the term (checked by the caller).
    pub fn new(
        grid: &ReconGrid,
        model: &dyn ForwardModel,
        g: &SampledModel,
        mmse: Option<&Mmse>,
        antialias: Option<f64>,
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
                let (ax, ay) = match (antialias, mmse) {
                    (Some(gain), Some(m)) if gain != 0.0 => {
                        let (ax, ay) = model
                            .aliasing_terms(grid.pitch_m, fx, fy, m.r0_m, m.outer_scale_m)
                            .unwrap_or((0.0, 0.0));
                        (gain * ax, gain * ay)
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
