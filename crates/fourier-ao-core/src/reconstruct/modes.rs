//! Mode removal in the Fourier domain (OOMAO `removeModes`, Poyneer et al. 2002 SPIE).

use super::grid::ReconGrid;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Which modes to filter from the reconstructed phase spectrum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ModeRemoval {
    /// Global waffle: the single bin `f_x = f_y = −1/(2d)` set to zero.
    pub global_waffle: bool,
    /// Local waffle: multiply by `H(f) = 1 − ¼(1 − e^{2πi d f_x})(1 − e^{2πi d f_y})`
    /// (`H = 1` on both axes, `0` at the waffle frequency).
    pub local_waffle: bool,
    /// Piston, `f = 0` (the filters already zero it; kept for completeness).
    pub piston: bool,
}

impl ModeRemoval {
    /// Whether any mode is removed.
    pub fn any(&self) -> bool {
        self.global_waffle || self.local_waffle || self.piston
    }
}

/// Multiplicative mode filter on the `N × N` grid in FFT order (`None` when nothing is removed).
pub fn mode_filter(modes: &ModeRemoval, grid: &ReconGrid) -> Option<Vec<Complex64>> {
    if !modes.any() {
        return None;
    }
    let n = grid.n();
    let d = grid.pitch_m;
    let mut h = vec![Complex64::new(1.0, 0.0); n * n];
    for p in 0..n {
        let fy = grid.freq_per_m(p);
        for q in 0..n {
            let fx = grid.freq_per_m(q);
            if modes.local_waffle {
                let a = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, 2.0 * PI * d * fx);
                let b = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, 2.0 * PI * d * fy);
                h[p * n + q] *= Complex64::new(1.0, 0.0) - 0.25 * a * b;
            }
        }
    }
    if modes.global_waffle {
        h[(n / 2) * n + n / 2] = Complex64::new(0.0, 0.0);
    }
    if modes.piston {
        h[0] = Complex64::new(0.0, 0.0);
    }
    Some(h)
}
