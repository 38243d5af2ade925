//! The DM as the loop's corrector: commands, the surface they make, and the residual.

use super::mirror::Mirror;
use super::*;

/// The DM as the loop's corrector: the commands are the `n_side²` actuator strokes (metres of
/// OPD, row-major, zero at invalid actuators); an increment is the frame's estimate projected on
/// the actuators ([`DmProjection`]); the residual is `turbulence − Σ aᵢ IFᵢ`.
pub struct DmCorrector {
    surface: DmSurface,
    fit: Option<(DmFit, FitWork)>,
    fourier: Option<FourierProjector>,
    increment: Vec<f64>,
}

/// A DM and the buffers of its surface: the residual `turbulence − Σ aᵢ IFᵢ` of commands, shared
/// by every corrector that drives a DM.
pub struct DmSurface<M: Mirror = Dm> {
    /// The mirror.
    pub dm: M,
    /// The DM's surface on the pupil grid, m.
    pub scratch: Array2<f64>,
    surface_m: Array2<f64>,
}

impl<M: Mirror> DmSurface<M> {
    /// The corrector of `dm`.
    pub fn new(dm: M) -> Self {
        let n = dm.pupil_px();
        Self {
            scratch: dm.make_scratch(),
            surface_m: Array2::zeros((n, n)),
            dm,
        }
    }

    /// `residual = turbulence − OPD_dm(commands)` (commands row-major `n_side²`, metres).
    pub fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        self.dm
            .surface_m(commands, &mut self.scratch, &mut self.surface_m);
        ndarray::Zip::from(residual_m)
            .and(turbulence_m)
            .and(&self.surface_m)
            .for_each(|r, &t, &s| *r = t - s);
    }
}

impl DmCorrector {
    /// The corrector of `dm` fitting over the pupil transmission `pupil` (least squares), or
    /// projecting on the reconstructor's grid of `grid_n` points and window `window` (Fourier).
    pub fn new(
        dm: Dm,
        pupil: &Array2<f64>,
        projection: DmProjection,
        grid_n: usize,
        window: usize,
    ) -> Result<Self, ParamError> {
        let (fit, fourier) = match projection {
            DmProjection::LeastSquares => {
                let fit = DmFit::new(&dm, pupil, 1e-6)?;
                let work = fit.make_work(&dm);
                (Some((fit, work)), None)
            }
            DmProjection::CalibratedMvm => {
                return Err(ParamError {
                    field: "projection",
                    message: "the calibrated MVM is built by correct::calibration".into(),
                });
            }
            _ => {
                require(grid_n >= dm.n_side + window, "projection", || {
                    format!("the reconstruction grid ({grid_n}) does not hold the actuators")
                })?;
                (
                    None,
                    Some(FourierProjector::new(
                        grid_n,
                        window,
                        dm.coupling,
                        projection,
                    )),
                )
            }
        };
        Ok(Self {
            increment: vec![0.0; dm.n_side * dm.n_side],
            surface: DmSurface::new(dm),
            fit,
            fourier,
        })
    }

    /// The mirror.
    pub fn dm(&self) -> &Dm {
        &self.surface.dm
    }
}

impl Corrector for DmCorrector {
    fn n_commands(&self) -> usize {
        self.increment.len()
    }

    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64] {
        let s = &mut self.surface;
        if let Some(f) = &mut self.fourier {
            let scale = estimate.opd_per_rad_m();
            f.commands(
                estimate.reconstructor().spectrum(),
                &s.dm.valid,
                scale,
                &mut self.increment,
            );
        } else if let Some((fit, work)) = &mut self.fit {
            let opd = estimate.pupil_opd_m();
            fit.fit_into(&s.dm, opd, &mut s.scratch, work, &mut self.increment);
        }
        &self.increment
    }

    fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        self.surface.residual(commands, turbulence_m, residual_m);
    }
}
