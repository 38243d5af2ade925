//! The configuration of a `FourierReconstructor` from its Python keyword arguments: the CLI's
//! presets, the core crate's size limits, a memory estimate against this machine's, and the
//! reconstructor built in the precision asked for.

use crate::arrays::{count, machine_bytes, memory_error, parse_mask, value_error};
use crate::frame::{Engine, Settings, State};
use fourier_ao_core::reconstruct::gerchberg::Stop;
use fourier_ao_core::reconstruct::limits::{self, MAX_ITERATIONS};
use fourier_ao_core::reconstruct::model::{PyramidModel, PyramidResponse};
use fourier_ao_core::reconstruct::{
    Extension, FilterKind, ForwardModel, FourierConfig, FourierReconstructor, GerchbergIterate,
    Mmse, ModeRemoval, ReconGrid, ShackHartmannModel,
};
use pyo3::prelude::*;
use std::sync::Arc;

/// Frames costing more than this (units of `N² log₂ N`, about 2·10⁷: tens of milliseconds) run
/// on a worker thread so that Ctrl-C interrupts the call.
const INTERRUPTIBLE_COST: f64 = 2e7;

/// The constructor's keyword arguments, as Python passed them.
pub struct Options<'a, 'py> {
    pub valid: &'a Bound<'py, PyAny>,
    pub pitch_m: f64,
    pub window: Option<&'a Bound<'py, PyAny>>,
    pub extension: &'a str,
    pub iterations: Option<&'a Bound<'py, PyAny>>,
    pub iterate: &'a str,
    pub periodic: Option<bool>,
    pub filter: &'a str,
    pub pixels_per_lenslet: Option<&'a Bound<'py, PyAny>>,
    pub waffle_filter: bool,
    pub precision: &'a str,
    pub gamma: Option<f64>,
    pub noise_var: Option<f64>,
    pub r0_m: Option<f64>,
    pub outer_scale_m: f64,
    pub preset: &'a str,
    pub tip_tilt: Option<bool>,
    pub tolerance: f64,
    pub max_iterations: Option<&'a Bound<'py, PyAny>>,
    /// Pyramid slopes-maps: `(modulation radius λ/D, η, model)`.
    pub pyramid: Option<(f64, f64, &'a str)>,
}

/// A configured reconstructor.
pub struct Built {
    pub engine: Engine,
    pub settings: Settings,
    pub precision: &'static str,
    pub extension: &'static str,
}

/// The pyramid's forward model for slopes-maps of a pyramid of radius `r` λ/D (the radius its
/// optics realise) and light ratio `eta`; its own model, so only the default SH filter is accepted.
fn pyramid_model(
    r: f64,
    eta: f64,
    name: &str,
    n_sub: usize,
    filter: FilterKind,
) -> PyResult<Arc<dyn ForwardModel>> {
    if !(r >= 0.0 && r.is_finite() && eta > 0.0 && eta.is_finite()) {
        return Err(value_error(format!(
            "pyramid_modulation must be ≥ 0 and pyramid_eta > 0, got {r} and {eta}"
        )));
    }
    if filter != FilterKind::Rigaut {
        return Err(value_error(format!(
            "filter: '{}' is a Shack–Hartmann filter; pyramid signals use pyramid_model",
            filter.name()
        )));
    }
    let response = match name {
        "closed-form" => PyramidResponse::ClosedForm,
        "oomao-1d" => PyramidResponse::Oomao1d,
        "gradient" => PyramidResponse::Gradient,
        _ => {
            return Err(value_error(format!(
                "pyramid_model: '{name}' is not one of closed-form, oomao-1d, gradient"
            )));
        }
    };
    Ok(Arc::new(PyramidModel {
        response,
        n_sub,
        modulation_lambda_over_d: r,
        eta,
    }))
}

/// `window`: an integer, or "auto" for the fastest grid ([`limits::fast_window`]).
fn parse_window(window: &Bound<'_, PyAny>, n_lenslets: usize) -> PyResult<usize> {
    if window.extract::<String>().is_ok_and(|s| s == "auto") {
        return Ok(limits::fast_window(n_lenslets));
    }
    count("window", window, limits::MAX_WINDOW).map_err(|_| {
        value_error(format!(
            "window: expected 'auto' or an integer in 0..={}, got {window}",
            limits::MAX_WINDOW
        ))
    })
}

/// `iterations`: None (the preset's), "auto" (until converged) or a count.
fn parse_iterations(
    iterations: Option<&Bound<'_, PyAny>>,
    single_frame: bool,
) -> PyResult<Option<usize>> {
    match iterations {
        None if single_frame => Ok(None),
        None => Ok(Some(2)),
        Some(v) if v.extract::<String>().is_ok_and(|s| s == "auto") => Ok(None),
        Some(v) => count("iterations", v, MAX_ITERATIONS)
            .map(Some)
            .map_err(|_| {
                value_error(format!(
                    "iterations: expected 'auto' or an integer in 0..={MAX_ITERATIONS}, got {v}"
                ))
            }),
    }
}

/// The reconstructor of `o`, or the ValueError / MemoryError naming the parameter at fault.
pub fn build(py: Python<'_>, o: Options<'_, '_>) -> PyResult<Built> {
    let Options {
        valid,
        pitch_m,
        window,
        extension,
        iterations,
        iterate,
        periodic,
        filter,
        pixels_per_lenslet,
        waffle_filter,
        precision,
        gamma,
        noise_var,
        r0_m,
        outer_scale_m,
        preset,
        tip_tilt,
        tolerance,
        max_iterations,
        pyramid,
    } = o;
    if pyramid.is_some() && tip_tilt == Some(true) {
        return Err(value_error(
            "tip_tilt: the mean-slope tip/tilt step assumes gradient slopes; not with pyramid signals",
        ));
    }
    let single = match preset {
        "single-frame" => true,
        "closed-loop" => false,
        other => {
            return Err(value_error(format!(
                "preset: '{other}' is not 'closed-loop' or 'single-frame'"
            )));
        }
    };
    let valid = parse_mask(valid)?;
    let nl = valid.nrows();
    let p = match pixels_per_lenslet {
        Some(v) => count("pixels_per_lenslet", v, limits::MAX_SAMPLES_PER_LENSLET)?,
        None => 6,
    };
    let window = match window {
        Some(w) => parse_window(w, nl)?,
        None => limits::fast_window(nl),
    };
    let max_iterations = match max_iterations {
        Some(v) => count("max_iterations", v, MAX_ITERATIONS)?,
        None => 100,
    };
    let fixed = parse_iterations(iterations, single)?;
    if !(tolerance > 0.0 && tolerance.is_finite()) || max_iterations == 0 {
        return Err(value_error(format!(
            "tolerance must be > 0 and max_iterations ≥ 1, got {tolerance} and {max_iterations}"
        )));
    }
    limits::check_size(nl, window, p, fixed.unwrap_or(max_iterations))
        .map_err(|e| value_error(format!("{}: {}", e.field, e.message)))?;
    let iterate = match iterate {
        "complex" => GerchbergIterate::Complex,
        "real" => GerchbergIterate::Real,
        other => {
            return Err(value_error(format!(
                "iterate: '{other}' is not 'complex' or 'real'"
            )));
        }
    };
    let cap = fixed.unwrap_or(max_iterations);
    let extension = match Extension::from_name(extension) {
        Some(Extension::Gerchberg { .. }) => Extension::Gerchberg {
            iterations: cap,
            iterate,
        },
        Some(e) => e,
        None => {
            return Err(value_error(format!(
                "extension: '{extension}' is not one of none, hudgin, edge, gerchberg"
            )));
        }
    };
    let gerchberg = matches!(extension, Extension::Gerchberg { .. });
    let stop = match fixed {
        Some(n) => Stop::After(n),
        None => Stop::Converged {
            tolerance,
            max_iterations,
        },
    };
    let filter = FilterKind::ALL
        .into_iter()
        .find(|f| f.name() == filter)
        .ok_or_else(|| {
            value_error(format!(
                "filter: '{filter}' is not one of rigaut, hudgin, modified-hudgin, fried, antialias"
            ))
        })?;
    let mmse = match (gamma, noise_var, r0_m) {
        (None, _, _) if !filter.antialias() => None,
        (gamma, Some(noise_var_rad2), Some(r0_m)) => Some(Mmse {
            gamma: gamma.unwrap_or(0.0),
            noise_var_rad2,
            r0_m,
            outer_scale_m,
        }),
        _ => {
            return Err(value_error(
                "gamma and filter='antialias' need noise_var and r0_m",
            ));
        }
    };
    let grid = ReconGrid::new(nl, window, pitch_m).map_err(|e| {
        value_error(format!(
            "{}: {e}",
            e.parameter().replace("n_lenslets", "valid")
        ))
    })?;
    let (n, side) = (grid.n(), nl * p);
    check_memory(py, n, side, p, window, nl)?;
    let config = FourierConfig {
        extension,
        periodic: periodic.unwrap_or(single),
        modes: ModeRemoval {
            global_waffle: waffle_filter,
            local_waffle: waffle_filter,
            piston: false,
        },
        mmse,
        antialias: filter.antialias().then_some(1.0),
        pupil_samples_per_lenslet: p,
    };
    let model: Arc<dyn ForwardModel> = match pyramid {
        Some((r, eta, name)) => pyramid_model(r, eta, name, nl, filter)?,
        None => filter.model(Arc::new(ShackHartmannModel {
            samples_per_lenslet: p,
        })),
    };
    let settings = Settings {
        n_lenslets: nl,
        n_valid: valid.iter().filter(|&&v| v).count(),
        grid_n: n,
        window,
        pupil_side: side,
        stop,
        fixed_iterations: if gerchberg { cap } else { 0 },
        tip_tilt: tip_tilt.unwrap_or(single && pyramid.is_none()),
        interruptible: limits::frame_cost(n, if gerchberg { cap } else { 0 }) > INTERRUPTIBLE_COST,
        valid_lenslets: valid
            .indexed_iter()
            .filter(|(_, v)| **v)
            .map(|(k, _)| k)
            .collect(),
        preset: if single {
            "single-frame"
        } else {
            "closed-loop"
        },
    };
    let build_error = |e: fourier_ao_core::reconstruct::ReconError| {
        value_error(format!("{}: {e}", e.parameter()))
    };
    let engine = match precision {
        "f64" => Engine::F64(State::new(
            FourierReconstructor::new(&grid, &valid, model.as_ref(), &config)
                .map_err(build_error)?,
            &settings,
        )),
        "f32" => Engine::F32(State::new(
            FourierReconstructor::new(&grid, &valid, model.as_ref(), &config)
                .map_err(build_error)?,
            &settings,
        )),
        other => {
            return Err(value_error(format!(
                "precision: '{other}' is not 'f64' or 'f32'"
            )));
        }
    };
    Ok(Built {
        engine,
        settings,
        precision: if precision == "f64" { "f64" } else { "f32" },
        extension: extension.name(),
    })
}

/// The estimated memory against the machine's: at most half of it, else a MemoryError naming
/// the parameter behind the larger term.
fn check_memory(
    py: Python<'_>,
    grid_n: usize,
    pupil_side: usize,
    p: usize,
    window: usize,
    nl: usize,
) -> PyResult<()> {
    let grid = limits::reconstructor_bytes(grid_n, pupil_side, p);
    let pupil = 4.0 * 8.0 * (pupil_side * pupil_side) as f64;
    let (bytes, machine) = (grid + pupil, machine_bytes(py));
    if bytes <= 0.5 * machine {
        return Ok(());
    }
    let parameter = if grid > pupil {
        if window >= nl { "window" } else { "valid" }
    } else if p > 16 {
        "pixels_per_lenslet"
    } else {
        "valid"
    };
    Err(memory_error(format!(
        "{parameter}: this reconstructor needs about {:.1} GB (grid N = {grid_n}, pupil grid {pupil_side}²), more than half of this machine's {:.1} GB",
        bytes / 1e9,
        machine / 1e9
    )))
}
