//! Builds the parts of one sweep point's optical path from its validated configuration: pupil and
//! lenslets, sensor, reconstructor, corrector, atmosphere and science path. One match arm per
//! sensor, reconstructor and corrector kind.

use super::calibrate::command_matrix;
use super::plan::Point;
use super::resolve::pupil_transmission;
use super::spec::{
    CorrectorSpec, DEFAULT_STROKE_M, DmValidRule, ReconKind, SensorKind, svd_truncation,
};
use crate::atmosphere::{FrozenFlow, Turbulence, WithStaticOpd};
use crate::control::spectral::pol::PolPath;
use crate::control::{Controller, FourierController, Lane, SciencePath};
use crate::correct::calibration::MvmDmCorrector;
use crate::correct::dm::{
    Dm, DmCorrector, DmProjection, LatticeCorrector, LatticeDm, Mirror, ValidActuators,
};
use crate::correct::{Corrector, IdealCorrector, NoCorrector};
use crate::experiment::spec::dm::lattice_spec;
use crate::metrics::{PetalMetric, PsdEstimator};
use crate::optics::PupilSectors;
use crate::random::SimRng;
use crate::reconstruct::mvm::{MvmReconstructor, MvmStage, PhasePoints};
use crate::reconstruct::{ForwardModel, FourierReconstructor, FourierStage, Mmse, Reconstructor};
use crate::science::ScienceCamera;
use crate::wfs::lenslets::valid_by_light_ratio;
use crate::wfs::{
    DiffractiveSh, GeometricSh, LensletGeometry, Pyramid, PyramidWfs, ShSettings, ShackHartmann,
    WaveFrontSensor,
};
use ndarray::Array2;
use std::path::Path;
use std::sync::Arc;

/// Pupil transmission on the `nL·P` grid and the lenslets over it.
pub fn pupil_and_lenslets(p: &Point) -> anyhow::Result<(Array2<f64>, LensletGeometry)> {
    let c = &p.config;
    let pupil = pupil_transmission(&c.telescope, p.resolved.pupil_px);
    let lenslets = LensletGeometry::new(&pupil, c.wfs.n_lenslets, c.wfs.min_illumination)?;
    Ok((pupil, lenslets))
}

/// The wave-front sensor of a point.
pub fn build_sensor(
    p: &Point,
    pupil: &Array2<f64>,
    lenslets: &LensletGeometry,
) -> anyhow::Result<Box<dyn WaveFrontSensor>> {
    sensor_with(p, pupil, lenslets, p.resolved.sh)
}

/// The sensor of a point with its noise off (what the calibrated MVM is calibrated on).
pub fn noise_free_sensor(p: &Point) -> anyhow::Result<Box<dyn WaveFrontSensor>> {
    let (pupil, lenslets) = pupil_and_lenslets(p)?;
    let sh = ShSettings {
        noise: false,
        ..p.resolved.sh
    };
    sensor_with(p, &pupil, &lenslets, sh)
}

/// The sensor of `p`'s kind with the detector settings `sh` (the geometric SH with white noise
/// takes the diffractive SH's analytic slope noise under `sh`: none without noise).
fn sensor_with(
    p: &Point,
    pupil: &Array2<f64>,
    lenslets: &LensletGeometry,
    sh: ShSettings,
) -> anyhow::Result<Box<dyn WaveFrontSensor>> {
    let lambda = p.resolved.wfs_wavelength_m();
    Ok(match p.config.wfs.kind {
        SensorKind::Diffractive => Box::new(ShackHartmann::new(
            DiffractiveSh::new(pupil, lenslets, sh)?,
            lambda,
        )),
        SensorKind::Geometric => Box::new(GeometricSh::new(pupil, lenslets, lambda, 0.0)),
        SensorKind::GeometricNoisy => {
            let diffractive = ShackHartmann::new(DiffractiveSh::new(pupil, lenslets, sh)?, lambda);
            let noise_rad = diffractive.slope_noise_var_rad2().sqrt();
            Box::new(GeometricSh::new(pupil, lenslets, lambda, noise_rad))
        }
        SensorKind::Pyramid => {
            let w = &p.config.wfs;
            let settings = w
                .pyramid
                .settings(w, p.resolved.photons_per_lenslet, sh.noise);
            let sensor = PyramidWfs::new(memo_pyramid(pupil, w.n_lenslets, settings)?, lambda);
            Box::new(match w.pyramid.tracking() {
                Some(cadence) => sensor.with_optical_gain_tracking(cadence),
                None => sensor,
            })
        }
    })
}

/// Pyramids built in this process, by pupil and settings: a pyramid's construction images the
/// pupil at the calibration modulation (hundreds of transforms), the same for every seed of a
/// point. A clone is the pyramid `Pyramid::new` would build (every frame overwrites its work
/// space). The last few are kept (tens of MB each at 40 × 40).
static PYRAMIDS: std::sync::Mutex<Vec<(u64, Pyramid)>> = std::sync::Mutex::new(Vec::new());
const PYRAMIDS_KEPT: usize = 6;

fn memo_pyramid(
    pupil: &Array2<f64>,
    n_sub: usize,
    settings: crate::wfs::PyramidSettings,
) -> Result<Pyramid, crate::param::ParamError> {
    let bits: Vec<u8> = pupil.iter().flat_map(|v| v.to_le_bytes()).collect();
    let key = crate::random::fnv1a(&[
        &bits,
        &n_sub.to_le_bytes(),
        format!("{settings:?}").as_bytes(),
    ]);
    memoised(&PYRAMIDS, key, || Pyramid::new(pupil, n_sub, settings))
}

/// The value of `key` in `store`, else `make()`'s, kept (the oldest dropped past
/// [`PYRAMIDS_KEPT`]); a poisoned lock only skips the memo.
fn memoised<T: Clone, E>(
    store: &std::sync::Mutex<Vec<(u64, T)>>,
    key: u64,
    make: impl FnOnce() -> Result<T, E>,
) -> Result<T, E> {
    let hit = store
        .lock()
        .ok()
        .and_then(|m| m.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone()));
    if let Some(v) = hit {
        return Ok(v);
    }
    let v = make()?;
    if let Ok(mut m) = store.lock() {
        if m.len() >= PYRAMIDS_KEPT {
            m.remove(0);
        }
        m.push((key, v.clone()));
    }
    Ok(v)
}

/// The science path (K-band camera, PSD estimator, the pupil as the residual's mask).
pub fn build_science(p: &Point, pupil: &Array2<f64>) -> SciencePath {
    let r = &p.resolved;
    SciencePath {
        camera: Some(
            ScienceCamera::new(pupil, r.science_wavelength_m(), p.config.science.psf_pad)
                .with_coronagraph(p.config.science.coronagraph),
        ),
        psd: PsdEstimator::new(pupil.nrows(), r.pixel_m),
        mask: pupil.clone(),
        petals: petal_sectors(p).map(|s| PetalMetric::new(pupil, &s)),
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
    let model = p.config.reconstructor.filter.model(grid_model(p, sensor));
    let geometry = sensor.geometry();
    let recon = FourierReconstructor::new(&r.grid, &geometry.valid, model.as_ref(), &config)?;
    Ok(match p.config.reconstructor.gerchberg_min_illumination {
        Some(t) => {
            let lit = valid_by_light_ratio(&geometry.illumination, t);
            recon.with_gerchberg_mask(&(&lit & &geometry.valid))?
        }
        None => recon,
    })
}

/// Forward models measured on a grid in this process, by point system: the pyramid's
/// `"measured"` model pokes hundreds of frequencies, the same for every seed of a point.
static MEASURED: std::sync::Mutex<Vec<(u64, Arc<dyn ForwardModel>)>> =
    std::sync::Mutex::new(Vec::new());

/// The sensor's forward model on the point's grid ([`WaveFrontSensor::forward_model_on`]), a
/// measured one kept for the other seeds.
fn grid_model(p: &Point, sensor: &dyn WaveFrontSensor) -> Arc<dyn ForwardModel> {
    let measured = p.config.wfs.kind == SensorKind::Pyramid
        && p.config.wfs.pyramid.model == crate::reconstruct::PyramidResponse::Measured;
    if !measured {
        return sensor.forward_model();
    }
    let key = crate::random::fnv1a(&[
        format!("{:?}", p.config.wfs).as_bytes(),
        format!("{:?}", p.config.telescope).as_bytes(),
        format!("{:?}", p.resolved.grid).as_bytes(),
    ]);
    let Ok(m) = memoised::<_, std::convert::Infallible>(&MEASURED, key, || {
        Ok(sensor.forward_model_on(&p.resolved.grid))
    });
    m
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
            let model = p.config.reconstructor.filter.model(grid_model(p, sensor));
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

/// The corrector of a point; the calibrated MVM's interaction matrix is cached in
/// `calibration_dir` when one is given.
pub fn build_corrector(
    p: &Point,
    sensor: &dyn WaveFrontSensor,
    calibration_dir: Option<&Path>,
) -> anyhow::Result<Box<dyn Corrector>> {
    Ok(match p.config.corrector {
        CorrectorSpec::Ideal => Box::new(IdealCorrector::new(p.resolved.pupil_px)),
        CorrectorSpec::None => Box::new(NoCorrector),
        CorrectorSpec::Dm {
            coupling,
            valid,
            projection,
            stroke_m,
            svd_threshold,
            svd_drop,
            stitch_petals,
            ..
        } => {
            let t = &p.config.telescope;
            let g = sensor.geometry();
            let calibrate = |dm: &dyn Mirror| {
                command_matrix(
                    p,
                    dm,
                    &g.valid,
                    &|| noise_free_sensor(p),
                    stroke_m.unwrap_or(DEFAULT_STROKE_M),
                    svd_truncation(svd_threshold, svd_drop),
                    calibration_dir,
                )
            };
            if let Some(spec) = lattice_spec(&p.config, p.resolved.pitch_m) {
                let pupil = pupil_transmission(t, p.resolved.pupil_px);
                let dm = LatticeDm::new(&spec, &pupil, t.diameter_m)?;
                if projection == DmProjection::CalibratedMvm {
                    let matrix = calibrate(&dm)?;
                    return Ok(Box::new(MvmDmCorrector::new(dm, matrix)?));
                }
                let grid = &p.resolved.grid;
                let corrector = LatticeCorrector::new(dm, &pupil, projection, stitch_petals)?
                    .with_spectrum(grid.n(), grid.window, p.resolved.pitch_m, t.diameter_m);
                return Ok(Box::new(corrector));
            }
            let rule = match valid {
                DmValidRule::Corners => ValidActuators::Corners,
                DmValidRule::Radius => ValidActuators::Radius {
                    obstruction: t.pupil.obstruction_fraction(t.diameter_m),
                },
            };
            let dm = Dm::fried(
                &g.valid,
                g.samples_per_lenslet,
                p.resolved.pitch_m,
                coupling,
                rule,
            )?;
            if projection == DmProjection::CalibratedMvm {
                let matrix = calibrate(&dm)?;
                return Ok(Box::new(MvmDmCorrector::new(dm, matrix)?));
            }
            let pupil = pupil_transmission(&p.config.telescope, p.resolved.pupil_px);
            let grid = &p.resolved.grid;
            Box::new(DmCorrector::new(
                dm,
                &pupil,
                projection,
                grid.n(),
                grid.window,
            )?)
        }
    })
}

/// One lane of a point's loop (`calibration_dir`: see [`build_corrector`]).
pub fn build_lane(
    p: &Point,
    sensor: &dyn WaveFrontSensor,
    calibration_dir: Option<&Path>,
) -> anyhow::Result<Lane> {
    let reconstructor = build_reconstructor(p, sensor)?;
    let controller = build_controller(p, &*reconstructor)?;
    Ok(Lane::new(
        reconstructor,
        build_corrector(p, sensor, calibration_dir)?,
        controller,
        p.resolved.pupil_px,
    ))
}

/// The loop's controller: the paper's integrator, or a controller per Fourier mode on the
/// reconstruction grid (OFC and PFC with their pseudo-open-loop path: a noise-free geometric SH of
/// the loop's lenslets and a copy of its reconstructor).
fn build_controller(p: &Point, reconstructor: &dyn Reconstructor) -> anyhow::Result<Controller> {
    let l = &p.config.loop_;
    let c = &p.config.controller;
    if !c.is_fourier() {
        return Ok(Controller::for_loop(l));
    }
    let law = FourierController::new(c, &p.resolved.grid, l.gain, l.delay_frames, l.frame_s());
    let pol = if law.needs_pol() {
        let (pupil, lenslets) = pupil_and_lenslets(p)?;
        let sensor = GeometricSh::new(&pupil, &lenslets, p.resolved.wfs_wavelength_m(), 0.0);
        Some(PolPath::new(sensor, reconstructor.fresh()))
    } else {
        None
    };
    Ok(Controller::fourier(law, l.delay_frames, pol))
}

/// The petal label of every pupil pixel, for pupils split by spiders.
fn petal_sectors(p: &Point) -> Option<PupilSectors> {
    let t = &p.config.telescope;
    t.pupil.sectors(p.resolved.pupil_px, t.diameter_m)
}

/// The atmosphere of a run of `steps` atmosphere frames: frozen flow, plus the injected petal
/// piston when there is one.
pub fn build_atmosphere(p: &Point, steps: usize, rng: &mut SimRng) -> Box<dyn Turbulence> {
    let flow = frozen_flow(p, steps, rng);
    match (p.config.telescope.petal_piston, petal_sectors(p)) {
        (Some(pp), Some(s)) => Box::new(WithStaticOpd {
            turbulence: flow,
            static_opd_m: s
                .label
                .mapv(|k| if k == pp.sector { pp.opd_m } else { 0.0 }),
        }),
        _ => Box::new(flow),
    }
}

/// The frozen-flow atmosphere of a run of `steps` atmosphere frames.
pub fn frozen_flow(p: &Point, steps: usize, rng: &mut SimRng) -> FrozenFlow {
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
