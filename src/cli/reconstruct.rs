//! `fourier-ao reconstruct`: the Fourier reconstructor on user data.

use super::input_error;
use anyhow::Context;
use clap::{Args, ValueEnum};
use fourier_ao::experiment::schema::help as field_help;
use fourier_ao::fft::{Real, real};
use fourier_ao::io::{npy, write_atomic};
use fourier_ao::reconstruct::gerchberg::Stop;
use fourier_ao::reconstruct::limits;
use fourier_ao::reconstruct::{
    Extension, FilterKind, ForwardModel, FourierConfig, FourierReconstructor, GerchbergIterate,
    Mmse, ModeRemoval, PyramidModel, PyramidResponse, ReconGrid, ShackHartmannModel,
};
use ndarray::Array2;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PrecisionArg {
    F64,
    F32,
}

/// Defaults for one use of the reconstructor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// One frame on its own (the default): the periodic condition, Gerchberg iterated to
    /// convergence, tip/tilt from the mean slopes added back.
    SingleFrame,
    /// The paper's closed-loop settings (what every experiment of the project runs): Gerchberg
    /// 2 iterations, no periodic condition, tip/tilt reconstructed like any mode.
    ClosedLoop,
}

/// `--iterations`: a count, or `auto` (until the extension converges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Iterations {
    Count(usize),
    Auto,
}

/// `--window`: a count, or `auto` (the window in [3, 10] whose grid transforms fastest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Window {
    Count(usize),
    Auto,
}

fn parse_window(s: &str) -> Result<Window, String> {
    if s == "auto" {
        return Ok(Window::Auto);
    }
    s.parse::<usize>()
        .map(Window::Count)
        .map_err(|_| format!("'{s}' is neither a count nor 'auto'"))
}

fn parse_iterations(s: &str) -> Result<Iterations, String> {
    if s == "auto" {
        return Ok(Iterations::Auto);
    }
    s.parse::<usize>()
        .map(Iterations::Count)
        .map_err(|_| format!("'{s}' is neither a count nor 'auto'"))
}

/// The pyramid's response models ([`PyramidResponse`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PyramidModelArg {
    ClosedForm,
    #[value(name = "oomao-1d")]
    Oomao1d,
    Gradient,
}

/// Arguments of `reconstruct` (units and layout: see the subcommand's long help).
#[derive(Args, Debug)]
pub struct ReconstructArgs {
    /// x slopes, nL×nL .npy (radians of phase difference across d)
    #[arg(long, value_name = "SX.npy")]
    pub slopes_x: PathBuf,
    /// y slopes, nL×nL .npy (radians of phase difference across d)
    #[arg(long, value_name = "SY.npy")]
    pub slopes_y: PathBuf,
    /// valid-lenslet mask, nL×nL .npy (bool, uint8 or float; non-zero = valid)
    #[arg(long, value_name = "MASK.npy")]
    pub valid: PathBuf,
    /// defaults for a single frame (periodic condition, Gerchberg to convergence, tip/tilt added
    /// back) or the paper's closed loop (2 iterations, no periodic condition, no tip/tilt step)
    #[arg(long, value_enum, default_value = "single-frame")]
    pub preset: Preset,
    /// slope extension outside the pupil
    #[arg(long, value_enum, default_value = "gerchberg")]
    pub extension: Extension,
    /// Gerchberg iterations (with --extension gerchberg): a count, or `auto` to iterate until the
    /// extrapolated slopes move by less than --tolerance per iteration [preset: auto | 2]
    #[arg(long, value_parser = parse_iterations)]
    pub iterations: Option<Iterations>,
    /// convergence tolerance of --iterations auto: the rms change of the extrapolated slopes per
    /// iteration, relative to the rms of the measured slopes
    #[arg(long, default_value_t = 1e-2)]
    pub tolerance: f64,
    /// cap of --iterations auto
    #[arg(long, default_value_t = 100)]
    pub max_iterations: usize,
    /// Gerchberg iterate: complex (the authors' code) or real (packed, half the FFTs)
    #[arg(long, value_enum, default_value = "complex")]
    pub gerchberg_iterate: GerchbergIterate,
    /// arithmetic precision of the reconstruction (f32: the real-time path; output is f64 .npy)
    #[arg(long, value_enum, default_value = "f64")]
    pub precision: PrecisionArg,
    /// extension window n: grid points added on each side (N = nL + 2n must be even), or `auto`
    /// for the n in [3, 10] whose N has the smallest prime factors (the fastest transforms)
    #[arg(long, value_parser = parse_window, default_value = "3")]
    pub window: Window,
    // The experiment file's meaning of the fields these options share (`fourier-ao schema`).
    #[arg(long, overrides_with = "no_periodic",
          help = format!("{} [preset: on | off]", field_help("reconstructor.periodic")))]
    pub periodic: bool,
    /// do not apply the periodic condition
    #[arg(long)]
    pub no_periodic: bool,
    /// estimate tip/tilt from the mean slopes, reconstruct without it and add the plane back
    /// [preset: on | off]
    #[arg(long, overrides_with = "no_tip_tilt")]
    pub tip_tilt: bool,
    /// reconstruct tip/tilt like any other mode
    #[arg(long)]
    pub no_tip_tilt: bool,
    #[arg(long, value_enum, default_value = "rigaut", help = field_help("reconstructor.filter"))]
    pub filter: FilterKind,
    /// the slopes are a modulated pyramid's slopes-maps (the harness's sign, OOPAO's negated;
    /// OOPAO's normalisations), reconstructed with its 2-D model: the modulation radius it
    /// realises, λ/D (OOPAO: R·N/(N−1)); tip/tilt is then reconstructed like any mode
    #[arg(long, value_name = "R")]
    pub pyramid_modulation: Option<f64>,
    /// the pyramid's η: valid-pixel light per incident subaperture flux (scales the phase)
    #[arg(long, default_value_t = 1.0)]
    pub pyramid_eta: f64,
    /// the pyramid's response model
    #[arg(long, value_enum, default_value = "closed-form")]
    pub pyramid_model: PyramidModelArg,
    /// WFS pixels (and output samples) per lenslet, P
    #[arg(long, default_value_t = 6)]
    pub pixels_per_lenslet: usize,
    /// lenslet pitch d in metres: sets the spatial frequencies of the MMSE (--gamma) and
    /// anti-alias filters; a least-squares reconstruction (the default) does not depend on it
    #[arg(long, default_value_t = 0.2)]
    pub pitch_m: f64,
    #[arg(long, help = format!("{} Needs --noise-var and --r0-m.", field_help("reconstructor.gamma")))]
    pub gamma: Option<f64>,
    /// slope-noise variance, rad² of phase difference across d
    #[arg(long)]
    pub noise_var: Option<f64>,
    /// Fried parameter at the WFS wavelength, metres
    #[arg(long)]
    pub r0_m: Option<f64>,
    #[arg(long, default_value_t = 30.0, help = format!("{} Metres.", field_help("atmosphere.outer_scale_m")))]
    pub outer_scale_m: f64,
    /// remove global and local waffle from the reconstruction
    #[arg(long)]
    pub waffle_filter: bool,
    /// output phase on the pupil pixel grid, radians (.npy, f64)
    #[arg(long, value_name = "PHASE.npy")]
    pub out: PathBuf,
    /// also write the phase on the N×N reconstruction grid (lenslet corners), radians
    #[arg(long, value_name = "GRID.npy")]
    pub out_grid: Option<PathBuf>,
}

/// Reads a 2-D array, naming the file in every error; a mask (`allow_mask_types`) must be
/// finite everywhere, slopes only where the mask is valid ([`finite_inside`]).
fn read_array(path: &Path, what: &str, allow_mask_types: bool) -> anyhow::Result<Array2<f64>> {
    let bytes = std::fs::read(path)
        .map_err(|e| input_error(format!("{} ({what}): cannot read: {e}", path.display())))?;
    let arr =
        npy::parse(&bytes).map_err(|e| input_error(format!("{} ({what}): {e}", path.display())))?;
    let float = matches!(arr.dtype.as_str(), "<f8" | "<f4");
    if !float && !allow_mask_types {
        return Err(input_error(format!(
            "{} ({what}): dtype '{}' is not float64/float32",
            path.display(),
            arr.dtype
        )));
    }
    if let Some(((r, c), v)) = arr
        .data
        .indexed_iter()
        .find(|(_, v)| allow_mask_types && !v.is_finite())
    {
        return Err(input_error(format!(
            "{} ({what}): non-finite value {v} at [row {r}, col {c}]",
            path.display()
        )));
    }
    if arr.data.nrows() != arr.data.ncols() {
        return Err(input_error(format!(
            "{} ({what}): shape {}×{} is not square (nL×nL lenslets)",
            path.display(),
            arr.data.nrows(),
            arr.data.ncols()
        )));
    }
    Ok(arr.data)
}

pub fn run(a: &ReconstructArgs) -> anyhow::Result<()> {
    let sx = read_array(&a.slopes_x, "x slopes", false)?;
    let sy = read_array(&a.slopes_y, "y slopes", false)?;
    let mask = read_array(&a.valid, "valid mask", true)?;
    let nl = sx.nrows();
    for (arr, path, what) in [
        (&sy, &a.slopes_y, "y slopes"),
        (&mask, &a.valid, "valid mask"),
    ] {
        if arr.dim() != sx.dim() {
            return Err(input_error(format!(
                "{} ({what}): shape {}×{} differs from the x slopes' {nl}×{nl} ({})",
                path.display(),
                arr.nrows(),
                arr.ncols(),
                a.slopes_x.display()
            )));
        }
    }
    let valid = mask.mapv(|v| v != 0.0);
    let sx = finite_inside(sx, &valid, &a.slopes_x, "x slopes")?;
    let sy = finite_inside(sy, &valid, &a.slopes_y, "y slopes")?;
    let window = match a.window {
        Window::Count(n) => n,
        Window::Auto => limits::fast_window(nl),
    };
    let cap = match a.iterations {
        Some(Iterations::Count(n)) => n,
        _ => a.max_iterations,
    };
    limits::check_size(nl, window, a.pixels_per_lenslet, cap).map_err(|e| {
        let flag = match e.field {
            "valid" => "--valid".to_string(),
            "iterations" if a.iterations.is_none() || a.iterations == Some(Iterations::Auto) => {
                "--max-iterations".to_string()
            }
            f => format!("--{}", f.replace('_', "-")),
        };
        input_error(format!("{flag}: {}", e.message))
    })?;
    let grid = ReconGrid::new(nl, window, a.pitch_m).map_err(|e| input_error(e.to_string()))?;
    let mmse = match (a.gamma, a.noise_var, a.r0_m) {
        (None, _, _) if !a.filter.antialias() => None,
        (gamma, Some(noise_var_rad2), Some(r0_m)) => Some(Mmse {
            gamma: gamma.unwrap_or(0.0),
            noise_var_rad2,
            r0_m,
            outer_scale_m: a.outer_scale_m,
        }),
        _ => {
            return Err(input_error(
                "--gamma and --filter antialias need --noise-var and --r0-m",
            ));
        }
    };
    let single = a.preset == Preset::SingleFrame;
    let periodic = choose(a.periodic, a.no_periodic, single);
    if let Some(r) = a.pyramid_modulation {
        let eta = a.pyramid_eta;
        if !(r >= 0.0 && r.is_finite() && eta > 0.0 && eta.is_finite()) {
            return Err(input_error(format!(
                "--pyramid-modulation must be ≥ 0 and --pyramid-eta > 0, got {r} and {}",
                a.pyramid_eta
            )));
        }
        if a.filter != FilterKind::Rigaut || a.tip_tilt {
            return Err(input_error(
                "--pyramid-modulation: the pyramid takes its own model (no --filter) and \
                 reconstructs tip/tilt like any mode (no --tip-tilt)",
            ));
        }
    }
    let tip_tilt = choose(a.tip_tilt, a.no_tip_tilt, single) && a.pyramid_modulation.is_none();
    let iterations = a.iterations.unwrap_or(if single {
        Iterations::Auto
    } else {
        Iterations::Count(2)
    });
    if matches!(a.extension, Extension::Hudgin | Extension::Edge) && !periodic {
        eprintln!(
            "warning: --extension {} without the periodic condition loses much of a frame's low-order \
             phase (tilt above all); add --periodic",
            a.extension.name()
        );
    }
    if !(a.tolerance > 0.0 && a.tolerance.is_finite()) || a.max_iterations == 0 {
        return Err(input_error(format!(
            "--tolerance must be > 0 and --max-iterations ≥ 1, got {} and {}",
            a.tolerance, a.max_iterations
        )));
    }
    let stop = match iterations {
        Iterations::Auto => Stop::Converged {
            tolerance: a.tolerance,
            max_iterations: a.max_iterations,
        },
        Iterations::Count(n) => Stop::After(n),
    };
    let extension = match a.extension {
        Extension::Gerchberg { .. } => Extension::Gerchberg {
            iterations: match iterations {
                Iterations::Count(n) => n,
                Iterations::Auto => a.max_iterations,
            },
            iterate: a.gerchberg_iterate,
        },
        other => other,
    };
    let config = FourierConfig {
        extension,
        periodic,
        modes: ModeRemoval {
            global_waffle: a.waffle_filter,
            local_waffle: a.waffle_filter,
            piston: false,
        },
        mmse,
        antialias: a.filter.antialias().then_some(1.0),
        pupil_samples_per_lenslet: a.pixels_per_lenslet,
    };
    let model: Arc<dyn ForwardModel> = match a.pyramid_modulation {
        Some(r) => Arc::new(PyramidModel {
            response: match a.pyramid_model {
                PyramidModelArg::ClosedForm => PyramidResponse::ClosedForm,
                PyramidModelArg::Oomao1d => PyramidResponse::Oomao1d,
                PyramidModelArg::Gradient => PyramidResponse::Gradient,
            },
            n_sub: nl,
            modulation_lambda_over_d: r,
            eta: a.pyramid_eta,
        }),
        None => a.filter.model(Arc::new(ShackHartmannModel {
            samples_per_lenslet: a.pixels_per_lenslet,
        })),
    };
    let frame = Frame {
        sx: &sx,
        sy: &sy,
        stop,
        tip_tilt,
        with_grid: a.out_grid.is_some(),
    };
    let out = match a.precision {
        PrecisionArg::F64 => solve::<f64>(&grid, &valid, &*model, &config, &frame)?,
        PrecisionArg::F32 => solve::<f32>(&grid, &valid, &*model, &config, &frame)?,
    };
    write_atomic(&a.out, &npy::to_bytes(&out.pupil))
        .with_context(|| format!("writing {}", a.out.display()))?;
    if let (Some(path), Some(g)) = (&a.out_grid, &out.grid) {
        write_atomic(path, &npy::to_bytes(g))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let side = out.pupil.nrows();
    let gerchberg = match (a.extension, iterations) {
        (Extension::Gerchberg { .. }, Iterations::Auto) if out.iterations < a.max_iterations => {
            format!(
                ", Gerchberg converged after {} iterations (tolerance {})",
                out.iterations, a.tolerance
            )
        }
        (Extension::Gerchberg { .. }, Iterations::Auto) => format!(
            ", Gerchberg stopped at the cap of {} iterations without converging (tolerance {})",
            a.max_iterations, a.tolerance
        ),
        (Extension::Gerchberg { .. }, Iterations::Count(n)) => {
            format!(", Gerchberg {n} iterations")
        }
        _ => String::new(),
    };
    eprintln!(
        "reconstructed {nl}×{nl} slopes ({} valid) on a {}×{} grid{gerchberg}{}{} → {} ({side}×{side} px)",
        out.n_valid,
        grid.n(),
        grid.n(),
        if periodic { ", periodic condition" } else { "" },
        if tip_tilt {
            ", tip/tilt added back"
        } else {
            ""
        },
        a.out.display()
    );
    Ok(())
}

/// Slopes finite at every valid lenslet (an error naming the file and the lenslet otherwise),
/// with whatever stands outside the mask — NaN included, as MATLAB data often has — set to 0.
fn finite_inside(
    mut a: Array2<f64>,
    valid: &Array2<bool>,
    path: &Path,
    what: &str,
) -> anyhow::Result<Array2<f64>> {
    for ((r, c), v) in a.indexed_iter_mut() {
        if !v.is_finite() {
            if valid[[r, c]] {
                return Err(input_error(format!(
                    "{} ({what}): non-finite value {v} at the valid lenslet [row {r}, col {c}]",
                    path.display()
                )));
            }
            *v = 0.0;
        }
    }
    Ok(a)
}

/// A flag pair (`--x` / `--no-x`) over the preset's default.
fn choose(on: bool, off: bool, preset: bool) -> bool {
    if on {
        true
    } else if off {
        false
    } else {
        preset
    }
}

/// One frame to reconstruct and how.
struct Frame<'a> {
    sx: &'a Array2<f64>,
    sy: &'a Array2<f64>,
    stop: Stop,
    tip_tilt: bool,
    with_grid: bool,
}

/// Phases of one reconstruction, in f64 whatever the precision it ran in.
struct Solved {
    pupil: Array2<f64>,
    /// The `N × N` grid phase, when asked for.
    grid: Option<Array2<f64>>,
    n_valid: usize,
    /// Gerchberg iterations done.
    iterations: usize,
}

/// Builds the reconstructor in precision `T` and reconstructs one frame (tip/tilt taken out and
/// added back when asked), and the grid phase if asked.
fn solve<T: Real>(
    grid: &ReconGrid,
    valid: &Array2<bool>,
    model: &dyn fourier_ao::reconstruct::ForwardModel,
    config: &FourierConfig,
    f: &Frame<'_>,
) -> anyhow::Result<Solved> {
    let r = FourierReconstructor::<T>::new(grid, valid, model, config)
        .map_err(|e| input_error(e.to_string()))?;
    let mut s = r.make_scratch();
    let to_t = |a: &Array2<f64>| -> Vec<T> { a.iter().map(|&v| real(v)).collect() };
    let (mut sx, mut sy) = (to_t(f.sx), to_t(f.sy));
    let (mx, my) = if f.tip_tilt {
        r.mean_slopes(&sx, &sy)
    } else {
        (T::zero(), T::zero())
    };
    sx.iter_mut().for_each(|v| *v = *v - mx);
    sy.iter_mut().for_each(|v| *v = *v - my);
    let iterations = r.reconstruct_until(&sx, &sy, &mut s, f.stop);
    let to_f64 =
        |v: &[T]| -> Vec<f64> { v.iter().map(|x| x.to_f64().unwrap_or(f64::NAN)).collect() };
    let side = r.pupil_side();
    let mut phase = vec![T::zero(); side * side];
    r.phase_pupil(&mut s, &mut phase);
    r.add_tip_tilt_pupil(&mut phase, mx, my);
    let grid_phase = f.with_grid.then(|| {
        let n = grid.n();
        let mut g = vec![T::zero(); n * n];
        r.phase_grid(&mut s, &mut g);
        r.add_tip_tilt_grid(&mut g, mx, my);
        Array2::from_shape_vec((n, n), to_f64(&g)).expect("N²")
    });
    Ok(Solved {
        pupil: Array2::from_shape_vec((side, side), to_f64(&phase)).expect("side²"),
        grid: grid_phase,
        n_valid: r.n_valid(),
        iterations,
    })
}
