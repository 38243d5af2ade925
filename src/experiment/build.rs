//! Builds the numerics of one sweep point from its resolved configuration.

use super::spec::{ExtensionName, PointConfig, ReconKind, WfsKind};
use crate::atmosphere::FrozenFlow;
use crate::control::{AoSystem, Wfs};
use crate::metrics::PsdEstimator;
use crate::optics::circular_pupil;
use crate::optics::photometry::{band_by_name, photons_per_frame};
use crate::reconstruct::grid::valid_from_pupil;
use crate::reconstruct::mvm::{MvmReconstructor, PhasePoints};
use crate::reconstruct::{
    Extension, FourierConfig, FourierReconstructor, Mmse, ModeRemoval, ReconGrid,
};
use crate::science::ScienceCamera;
use crate::wfs::{DiffractiveSh, ShSettings};
use ndarray::Array2;
use rand::Rng;

/// Pupil transmission on the `nL·P` grid and the valid lenslets.
pub fn pupil_and_valid(c: &PointConfig) -> (Array2<f64>, Array2<bool>) {
    let s = &c.system;
    let pupil = circular_pupil(s.n_lenslets * s.pixels_per_lenslet, s.obstruction);
    let valid = valid_from_pupil(&pupil, s.n_lenslets, s.min_illumination);
    (pupil, valid)
}

pub fn pitch_m(c: &PointConfig) -> f64 {
    c.system.diameter_m / c.system.n_lenslets as f64
}

pub fn wfs_wavelength_m(c: &PointConfig) -> f64 {
    band_by_name(&c.system.wfs_band)
        .expect("validated")
        .wavelength_m
}

/// Photons per fully illuminated lenslet per frame.
pub fn photons_per_lenslet(c: &PointConfig) -> f64 {
    let s = &c.system;
    let band = band_by_name(&s.wfs_band).expect("validated");
    photons_per_frame(
        &band,
        s.magnitude,
        pitch_m(c).powi(2),
        1.0 / s.frame_rate_hz,
        s.throughput,
    )
}

/// The AO system (pupil, WFS, camera) of a point.
pub fn build_system(c: &PointConfig) -> AoSystem {
    let s = &c.system;
    let (pupil, valid) = pupil_and_valid(c);
    let wfs = match s.wfs {
        WfsKind::Diffractive => Wfs::Diffractive(Box::new(DiffractiveSh::new(
            &pupil,
            &valid,
            s.n_lenslets,
            ShSettings {
                detector_pixels: s.detector_pixels,
                photons_per_lenslet: photons_per_lenslet(c),
                read_noise_e: s.read_noise_e,
                noise: s.noise,
                threshold_e: s.threshold_e,
            },
        ))),
        WfsKind::Geometric => Wfs::Geometric { noise_rad: 0.0 },
    };
    let sci = band_by_name(&s.science_band)
        .expect("validated")
        .wavelength_m;
    let dx = pitch_m(c) / s.pixels_per_lenslet as f64;
    AoSystem {
        camera: ScienceCamera::new(&pupil, sci, s.psf_pad),
        psd: PsdEstimator::new(pupil.nrows(), dx),
        pupil,
        n_lenslets: s.n_lenslets,
        wfs_wavelength_m: wfs_wavelength_m(c),
        wfs,
    }
}

/// Slope-noise variance of the point's WFS (rad²), for the MMSE term.
pub fn slope_noise_var(c: &PointConfig, system: &AoSystem) -> f64 {
    match &system.wfs {
        Wfs::Diffractive(sh) if c.system.noise => sh.analytic_noise_var_rad2(),
        _ => 0.0,
    }
}

/// The Fourier reconstructor of a point.
pub fn build_reconstructor(c: &PointConfig, noise_var_rad2: f64) -> FourierReconstructor {
    let r = &c.reconstructor;
    let grid = ReconGrid::new(
        c.system.n_lenslets,
        r.window,
        pitch_m(c),
        c.system.pixels_per_lenslet,
    )
    .expect("validated");
    let (_, valid) = pupil_and_valid(c);
    // r0 scales as λ^{6/5}: the filter works in radians at the WFS wavelength.
    let r0_wfs = c.atmosphere.r0_m * (wfs_wavelength_m(c) / c.atmosphere.r0_wavelength_m).powf(1.2);
    let mmse =
        (r.gamma > 0.0 || r.filter == crate::reconstruct::FilterKind::Antialias).then_some(Mmse {
            gamma: r.gamma,
            noise_var_rad2,
            r0_m: r0_wfs,
            outer_scale_m: c.atmosphere.outer_scale_m,
        });
    let config = FourierConfig {
        filter: r.filter,
        extension: match r.extension {
            ExtensionName::None => Extension::None,
            ExtensionName::Hudgin => Extension::Hudgin,
            ExtensionName::Edge => Extension::Edge,
            ExtensionName::Gerchberg => Extension::Gerchberg {
                iterations: r.iterations,
            },
        },
        periodic: r.periodic,
        modes: ModeRemoval {
            global_waffle: r.global_waffle,
            local_waffle: r.local_waffle,
            piston: false,
        },
        mmse,
        aliasing_gain: r.aliasing_gain,
        gerchberg_iterate: r.gerchberg_iterate,
    };
    let r = FourierReconstructor::new(&grid, &valid, &config).expect("validated");
    match c.reconstructor.kind {
        ReconKind::Fourier => r,
        ReconKind::Mvm => {
            let mvm = MvmReconstructor::new(
                c.reconstructor.filter,
                &grid,
                &valid,
                PhasePoints::PupilCorners,
                1e-3,
            )
            .expect("validated");
            r.with_mvm(mvm)
        }
    }
}

/// The frozen-flow atmosphere of a run of `steps` atmosphere frames.
pub fn build_atmosphere(c: &PointConfig, steps: usize, rng: &mut impl Rng) -> FrozenFlow {
    let s = &c.system;
    let dx = pitch_m(c) / s.pixels_per_lenslet as f64;
    FrozenFlow::new(
        &c.atmosphere,
        s.n_lenslets * s.pixels_per_lenslet,
        dx,
        1.0 / s.frame_rate_hz,
        steps,
        rng,
    )
}

/// Atmosphere frames a run advances through.
pub fn atmosphere_steps(c: &PointConfig) -> usize {
    let l = &c.loop_;
    let stride = if l.mode == crate::control::LoopMode::Open {
        l.frame_stride.max(1)
    } else {
        1
    };
    (l.warmup_frames + l.exposure_frames) * stride + 1
}
