//! What defines one Fourier reconstructor besides its geometry and forward model, and its checks.

use super::*;

/// Everything that defines one reconstructor besides its geometry and forward model.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierConfig {
    /// How the slopes are extended beyond the valid lenslets (§2.2).
    pub extension: Extension,
    /// Apply the periodic condition (Eq. 5) after the extension.
    pub periodic: bool,
    /// Modes removed from the estimate (piston, waffle).
    pub modes: ModeRemoval,
    /// Wiener term of Eq. 3; `None` is least squares (`γ = 0`).
    pub mmse: Option<Mmse>,
    /// Gain `k_A` of the anti-alias filter's aliasing term (`None`: no term; needs `mmse`).
    pub antialias: Option<f64>,
    /// Pupil samples per lenslet `P` of the phase on the pupil grid (OOMAO `interpolationFactor`).
    pub pupil_samples_per_lenslet: usize,
}

impl Default for FourierConfig {
    /// The paper's choice: Gerchberg extension, least squares, 6 pupil samples per lenslet.
    fn default() -> Self {
        Self {
            extension: Extension::Gerchberg {
                iterations: 2,
                iterate: crate::reconstruct::gerchberg::GerchbergIterate::Complex,
            },
            periodic: true,
            modes: ModeRemoval::default(),
            mmse: None,
            antialias: None,
            pupil_samples_per_lenslet: 6,
        }
    }
}

impl FourierConfig {
    /// Checks the configuration against a grid and model: the constructor's own validation.
    pub fn validate(&self, grid: &ReconGrid, model: &dyn ForwardModel) -> Result<(), ReconError> {
        if self.extension == Extension::Edge && grid.window == 0 {
            return Err(ReconError::EdgeNeedsWindow);
        }
        if let Some(m) = &self.mmse
            && !m.is_valid()
        {
            return Err(ReconError::BadMmse(*m));
        }
        if let Some(gain) = self.antialias {
            let Some(m) = &self.mmse else {
                return Err(ReconError::AntialiasNeedsStatistics);
            };
            if !gain.is_finite() {
                return Err(ReconError::BadAliasingGain(gain));
            }
            if model
                .aliasing_terms(grid.pitch_m, 1.0, 1.0, m.r0_m, m.outer_scale_m)
                .is_none()
            {
                return Err(ReconError::AntialiasUnsupported);
            }
        }
        if self.pupil_samples_per_lenslet < 1 {
            return Err(ReconError::BadPupilSampling(self.pupil_samples_per_lenslet));
        }
        Ok(())
    }
}
