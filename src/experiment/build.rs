//! Builds the parts of one sweep point's optical path from its validated configuration: pupil and
//! lenslets, sensor, reconstructor, corrector, atmosphere and science path. One match arm per
//! sensor, reconstructor and corrector kind.

use super::plan::Point;
use super::spec::{CorrectorSpec, ReconKind, SensorKind};
use crate::atmosphere::FrozenFlow;
use crate::control::{Controller, Lane, SciencePath};
use crate::correct::{Corrector, IdealCorrector, NoCorrector};
use crate::metrics::PsdEstimator;
use crate::random::SimRng;
use crate::reconstruct::mvm::{MvmReconstructor, MvmStage, PhasePoints};
use crate::reconstruct::{FourierReconstructor, FourierStage, Mmse, Reconstructor};
use crate::science::ScienceCamera;
use crate::wfs::{DiffractiveSh, GeometricSh, LensletGeometry, ShackHartmann, WaveFrontSensor};
use ndarray::Array2;
use std::sync::Arc;

/// Pupil transmission on the `nL·P` grid and the lenslets over it.
pub fn pupil_and_lenslets(p: &Point) -> anyhow::Result<(Array2<f64>, LensletGeometry)> {
    let c = &p.config;
    let pupil = c.telescope.pupil.transmission(p.resolved.pupil_px);
    let lenslets = LensletGeometry::new(&pupil, c.wfs.n_lenslets, c.wfs.min_illumination)?;
    Ok((pupil, lenslets))
}

/// The wave-front sensor of a point.
pub fn build_sensor(
    p: &Point,
    pupil: &Array2<f64>,
    lenslets: &LensletGeometry,
) -> anyhow::Result<Box<dyn WaveFrontSensor>> {
    let lambda = p.resolved.wfs_wavelength_m();
    Ok(match p.config.wfs.kind {
        SensorKind::Diffractive => Box::new(ShackHartmann::new(
            DiffractiveSh::new(pupil, lenslets, p.resolved.sh)?,
            lambda,
        )),
        SensorKind::Geometric => Box::new(GeometricSh::new(pupil, lenslets, lambda, 0.0)),
        SensorKind::GeometricNoisy => {
            let diffractive =
                ShackHartmann::new(DiffractiveSh::new(pupil, lenslets, p.resolved.sh)?, lambda);
            let noise_rad = diffractive.slope_noise_var_rad2().sqrt();
            Box::new(GeometricSh::new(pupil, lenslets, lambda, noise_rad))
        }
    })
}

/// The science path (K-band camera, PSD estimator, the pupil as the residual's mask).
pub fn build_science(p: &Point, pupil: &Array2<f64>) -> SciencePath {
    let r = &p.resolved;
    SciencePath {
        camera: Some(ScienceCamera::new(
            pupil,
            r.science_wavelength_m(),
            p.config.science.psf_pad,
        )),
        psd: PsdEstimator::new(pupil.nrows(), r.pixel_m),
        mask: pupil.clone(),
        wfs_wavelength_m: r.wfs_wavelength_m(),
    }
}

/// The Fourier reconstructor of a point for a sensor of forward model `sensor_model` and slope
/// noise `noise_var_rad2` (the MMSE term).
pub fn build_fourier(
    p: &Point,
    sensor: &dyn WaveFrontSensor,
) -> anyhow::Result<FourierReconstructor> {
    let r = &p.resolved;
    let mut config = r.fourier.clone();
    if let Some(m) = &mut config.mmse {
        *m = Mmse {
            noise_var_rad2: sensor.slope_noise_var_rad2(),
            ..*m
        };
    }
    let model = p.config.reconstructor.filter.model(sensor.forward_model());
    Ok(FourierReconstructor::new(
        &r.grid,
        &sensor.geometry().valid,
        model.as_ref(),
        &config,
    )?)
}

/// The loop's reconstructor of a point: the Fourier reconstructor, or the dense MVM on the same
/// slope model (a pseudo-inverse on the corners of the valid lenslets).
pub fn build_reconstructor(
    p: &Point,
    sensor: &dyn WaveFrontSensor,
) -> anyhow::Result<Box<dyn Reconstructor>> {
    let r = &p.resolved;
    let valid = &sensor.geometry().valid;
    Ok(match p.config.reconstructor.kind {
        ReconKind::Fourier => Box::new(FourierStage::new(Arc::new(build_fourier(p, sensor)?))),
        ReconKind::Mvm => {
            let model = p.config.reconstructor.filter.model(sensor.forward_model());
            let mvm = MvmReconstructor::new(
                model.as_ref(),
                &r.grid,
                valid,
                PhasePoints::PupilCorners,
                1e-3,
            )?;
            Box::new(MvmStage::new(
                Arc::new(mvm),
                &r.grid,
                valid,
                r.fourier.pupil_samples_per_lenslet,
            ))
        }
    })
}

/// The corrector of a point.
pub fn build_corrector(p: &Point) -> Box<dyn Corrector> {
    match p.config.corrector {
        CorrectorSpec::Ideal => Box::new(IdealCorrector::new(p.resolved.pupil_px)),
        CorrectorSpec::None => Box::new(NoCorrector),
    }
}

/// One lane of a point's loop.
pub fn build_lane(p: &Point, sensor: &dyn WaveFrontSensor) -> anyhow::Result<Lane> {
    Ok(Lane::new(
        build_reconstructor(p, sensor)?,
        build_corrector(p),
        Controller::for_loop(&p.config.loop_),
        p.resolved.pupil_px,
    ))
}

/// The frozen-flow atmosphere of a run of `steps` atmosphere frames.
pub fn build_atmosphere(p: &Point, steps: usize, rng: &mut SimRng) -> FrozenFlow {
    FrozenFlow::new(
        &p.config.atmosphere,
        p.resolved.pupil_px,
        p.resolved.pixel_m,
        p.config.loop_.frame_s(),
        steps,
        p.resolved.pitch_m,
        rng,
    )
}
