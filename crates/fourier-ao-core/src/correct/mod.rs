//! Correctors: what the loop's commands do to the wave-front. The paper's loop has no deformable
//! mirror (§4: "a deformable mirror is not included, to separate DM fitting errors from the
//! impacts of the different extension methods"): its corrector subtracts the reconstructed phase
//! itself on the pupil grid ([`IdealCorrector`]). A DM is another implementation of
//! [`Corrector`]; the loop does not change.

#[cfg(feature = "mvm")]
pub mod calibration;
pub mod dm;

use crate::reconstruct::Reconstructor;
use ndarray::Array2;
use std::f64::consts::PI;

/// The phase estimate of one frame as a corrector sees it: the reconstructor, and its phase on
/// the pupil grid in metres of OPD, computed the first time it is asked for.
pub struct Estimate<'a> {
    recon: &'a mut dyn Reconstructor,
    pupil_opd_m: &'a mut Array2<f64>,
    opd_per_rad_m: f64,
    /// This frame's measured `nL × nL` slopes (row-major x, y; radians).
    slopes: (&'a [f64], &'a [f64]),
    reconstructed: bool,
    ready: bool,
}

impl<'a> Estimate<'a> {
    /// The estimate of `slopes` (`nL × nL` row-major x and y, radians) by `recon`, reconstructed
    /// the first time a corrector asks for it; `opd_per_rad_m` = `λ_WFS/2π`.
    pub fn new(
        recon: &'a mut dyn Reconstructor,
        pupil_opd_m: &'a mut Array2<f64>,
        opd_per_rad_m: f64,
        slopes: (&'a [f64], &'a [f64]),
    ) -> Self {
        Self {
            recon,
            pupil_opd_m,
            opd_per_rad_m,
            slopes,
            reconstructed: false,
            ready: false,
        }
    }

    /// Runs the reconstructor on this frame's slopes (once).
    fn reconstruct(&mut self) {
        if !self.reconstructed {
            self.recon.reconstruct(self.slopes.0, self.slopes.1);
            self.reconstructed = true;
        }
    }

    /// The reconstructed OPD on the pupil pixel grid (metres, piston removed over valid lenslets).
    pub fn pupil_opd_m(&mut self) -> &Array2<f64> {
        self.reconstruct();
        if !self.ready {
            let to_m = self.opd_per_rad_m;
            self.recon
                .phase_pupil(self.pupil_opd_m.as_slice_mut().expect("standard layout"));
            self.pupil_opd_m.mapv_inplace(|v| v * to_m);
            self.ready = true;
        }
        self.pupil_opd_m
    }

    /// Runs the reconstructor and lets a Fourier controller turn its spectrum into the command
    /// spectrum (with this frame's pseudo-open-loop spectrum `pol`) before any corrector reads it.
    /// `false` when the reconstructor has no spectrum.
    pub fn control(
        &mut self,
        law: &mut crate::control::FourierController,
        pol: Option<&[num_complex::Complex64]>,
    ) -> bool {
        self.reconstruct();
        debug_assert!(
            !self.ready,
            "the spectrum is edited before the pupil phase is formed"
        );
        match self.recon.spectrum_mut() {
            Some(s) => {
                law.step(s, pol);
                true
            }
            None => false,
        }
    }

    /// Metres of OPD per radian of the reconstructor's phase (`λ_WFS/2π`).
    pub fn opd_per_rad_m(&self) -> f64 {
        self.opd_per_rad_m
    }

    /// The reconstructor after this frame's reconstruction (for correctors that work on its
    /// spectrum).
    pub fn reconstructor(&mut self) -> &dyn Reconstructor {
        self.reconstruct();
        &*self.recon
    }

    /// This frame's measured slopes, `nL × nL` row-major `(x, y)` in radians (for correctors that
    /// map slopes to commands themselves: the calibrated MVM).
    pub fn slopes(&self) -> (&[f64], &[f64]) {
        self.slopes
    }
}

/// A corrector in the loop: commands in, correction out.
pub trait Corrector: Send {
    /// Length of the command vector.
    fn n_commands(&self) -> usize;
    /// The command increment for this frame's estimate (what the controller integrates).
    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64];
    /// The residual OPD (metres) left on `turbulence_m` by `commands`.
    fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    );
}

/// The paper's no-DM correction: the commands are the correction OPD itself on the pupil grid,
/// so the residual is `turbulence − commands` and an increment is the reconstructed OPD.
pub struct IdealCorrector {
    n_px: usize,
}

impl IdealCorrector {
    /// For an `n_px × n_px` pupil grid.
    pub fn new(n_px: usize) -> Self {
        Self { n_px }
    }
}

impl Corrector for IdealCorrector {
    fn n_commands(&self) -> usize {
        self.n_px * self.n_px
    }

    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64] {
        estimate.pupil_opd_m().as_slice().expect("standard layout")
    }

    fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        let t = turbulence_m.as_slice().expect("standard layout");
        let r = residual_m.as_slice_mut().expect("standard layout");
        for ((r, &t), &c) in r.iter_mut().zip(t).zip(commands) {
            *r = t - c;
        }
    }
}

/// No correction: the residual is the turbulence (commands are ignored). The error budget's
/// fitting term is the residual of this corrector on the uncontrollable band of the turbulence.
pub struct NoCorrector;

impl Corrector for NoCorrector {
    fn n_commands(&self) -> usize {
        0
    }
    fn increment<'e>(&'e mut self, _: &'e mut Estimate<'_>) -> &'e [f64] {
        &[]
    }
    fn residual(&mut self, _: &[f64], turbulence_m: &Array2<f64>, residual_m: &mut Array2<f64>) {
        residual_m.assign(turbulence_m);
    }
}

/// `λ/2π`: metres of OPD per radian at `wavelength_m`.
pub fn opd_per_rad_m(wavelength_m: f64) -> f64 {
    1.0 / (2.0 * PI / wavelength_m)
}
