//! One sweep point's configuration → validated, derived numbers ([`Resolved`]), by the numerics'
//! own validators (the constructors call the same checks), each error mapped back to the field of
//! the file it came from. Derived numbers (pitch, grid, wavelengths, photons, r0 at the WFS
//! wavelength) are computed here once; the builders only read them. The pupil's transmission map
//! is rasterised here too (the lenslet count needs it), memoised for the builders.

use super::spec::{PointConfig, ReconKind, SensorKind, TelescopeSpec};
use crate::experiment::spec::dm::check_lattice;
use crate::optics::PupilShape;
use crate::optics::photometry::{Band, band_named, checked_photons_per_frame};
use crate::param::ParamError;
use crate::reconstruct::{FilterKind, FourierConfig, Mmse, ModeRemoval, ReconError, ReconGrid};
use crate::wfs::{LensletGeometry, ShSettings, diffractive::check_samples};
use ndarray::Array2;
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

/// A bad field of a point: its dotted name in the file and why.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub field: String,
    pub message: String,
}

impl FieldError {
    fn param(section: &str, e: ParamError) -> Self {
        Self {
            field: format!("{section}.{}", e.field),
            message: e.message,
        }
    }

    fn recon(e: ReconError) -> Self {
        let field = match e.parameter() {
            "n_lenslets" | "pixels_per_lenslet" => format!("wfs.{}", e.parameter()),
            "pitch_m" => "telescope.diameter_m".into(),
            other => format!("reconstructor.{other}"),
        };
        Self {
            field,
            message: e.to_string(),
        }
    }

    fn new(field: &str, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// What a point derives from its configuration, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// Pupil grid side `nL·P`.
    pub pupil_px: usize,
    /// Lenslet pitch `d = D/nL`.
    pub pitch_m: f64,
    /// Pupil pixel `d/P`.
    pub pixel_m: f64,
    pub grid: ReconGrid,
    pub wfs_band: Band,
    pub science_band: Band,
    /// Photons per fully illuminated lenslet per frame.
    pub photons_per_lenslet: f64,
    /// Fried parameter at the WFS wavelength.
    pub r0_wfs_m: f64,
    /// SH detector settings.
    pub sh: ShSettings,
    /// The Fourier reconstructor's configuration; its MMSE noise variance is the sensor's and is
    /// filled in when the sensor is built.
    pub fourier: FourierConfig,
}

impl Resolved {
    /// WFS wavelength, metres.
    pub fn wfs_wavelength_m(&self) -> f64 {
        self.wfs_band.wavelength_m
    }

    /// Science wavelength, metres.
    pub fn science_wavelength_m(&self) -> f64 {
        self.science_band.wavelength_m
    }
}

/// Hard limits checked before any size is computed (so no estimate overflows).
fn check_limits(c: &PointConfig) -> Result<(), FieldError> {
    use super::limits::{MAX_FRAMES, MAX_LENSLETS, MAX_WINDOW};
    let frames = c
        .loop_
        .warmup_frames
        .saturating_add(c.loop_.exposure_frames);
    let stride = c.loop_.frame_stride;
    for (ok, field, message) in [
        (
            c.wfs.n_lenslets <= MAX_LENSLETS,
            "wfs.n_lenslets",
            format!("must be ≤ {MAX_LENSLETS}, got {}", c.wfs.n_lenslets),
        ),
        (
            c.reconstructor.window <= MAX_WINDOW,
            "reconstructor.window",
            format!("must be ≤ {MAX_WINDOW}, got {}", c.reconstructor.window),
        ),
        (
            frames <= MAX_FRAMES && frames.saturating_mul(stride.max(1)) <= MAX_FRAMES,
            "loop.exposure_frames",
            format!(
                "warm-up + exposure frames (× frame_stride) must be ≤ {MAX_FRAMES}, got {frames} × {stride}"
            ),
        ),
        (
            c.atmosphere.layers.len() <= 64,
            "atmosphere.layers",
            format!("at most 64 layers, got {}", c.atmosphere.layers.len()),
        ),
    ] {
        if !ok {
            return Err(FieldError::new(field, message));
        }
    }
    Ok(())
}

/// The estimated memory of one job against this machine's: at most 40 % of it (two jobs run at
/// once on two cores), else an error naming the field behind the largest term.
fn check_size(
    c: &PointConfig,
    pupil_px: usize,
    grid_n: usize,
    pixel_m: f64,
) -> Result<(), FieldError> {
    let (bytes, driver) = super::limits::job_bytes(c, pupil_px, grid_n, pixel_m);
    let machine = super::limits::machine_bytes();
    // NaN (an estimate of nonsense) fails too.
    if bytes.is_nan() || bytes > 0.4 * machine {
        return Err(FieldError::new(
            driver,
            format!(
                "one job would need about {:.1} GB, more than 40 % of this machine's {:.1} GB (this field drives the largest part)",
                bytes / 1e9,
                machine / 1e9
            ),
        ));
    }
    Ok(())
}

/// Validates and derives one point.
pub fn resolve(c: &PointConfig) -> Result<Resolved, FieldError> {
    let t = &c.telescope;
    t.pupil
        .validate()
        .map_err(|e| FieldError::param("telescope.pupil", e))?;
    let w = &c.wfs;
    let r = &c.reconstructor;
    check_limits(c)?;
    // Before the memory estimate, which divides by the frame rate.
    c.loop_
        .validate()
        .map_err(|e| FieldError::param("loop", e))?;
    c.check_controller()
        .map_err(|(field, why)| FieldError::new(&field, why))?;
    c.science
        .check(c.outputs.psf)
        .and_then(|_| c.outputs.check())
        .map_err(|(field, why)| FieldError::new(&field, why))?;
    let pitch_m = t.diameter_m / w.n_lenslets as f64;
    let grid = ReconGrid::new(w.n_lenslets, r.window, pitch_m).map_err(FieldError::recon)?;
    if w.kind == SensorKind::Diffractive {
        check_samples(w.pixels_per_lenslet).map_err(|e| FieldError::param("wfs", e))?;
    }
    if w.kind == SensorKind::Pyramid && r.filter != FilterKind::Rigaut {
        return Err(FieldError::new(
            "reconstructor.filter",
            format!(
                "\"{}\" is a Shack–Hartmann model; the pyramid's signals are reconstructed with the \
                 sensor's own (\"rigaut\"), chosen by wfs.pyramid.model",
                r.filter.name()
            ),
        ));
    }
    if w.kind == SensorKind::Pyramid {
        crate::wfs::pyramid::OpticalGainTracking {
            camera_every_frames: w.pyramid.og_camera_every_frames,
            update_every_frames: w.pyramid.og_update_every_frames,
        }
        .check()
        .map_err(|e| FieldError::new(&format!("wfs.pyramid.{}", e.field), e.message))?;
    }
    if w.kind == SensorKind::Pyramid && w.pyramid.tracking().is_some() {
        let mvm = matches!(
            c.corrector,
            crate::experiment::spec::CorrectorSpec::Dm {
                projection: crate::correct::dm::DmProjection::CalibratedMvm,
                ..
            }
        );
        if r.kind != crate::experiment::spec::ReconKind::Fourier || mvm {
            return Err(FieldError::new(
                "wfs.pyramid.optical_gains",
                "\"modulation-camera\" divides the Fourier reconstructor's final filter, which this \
                 run does not use: it needs reconstructor.kind = \"fourier\" and a corrector \
                 other than the calibrated MVM",
            ));
        }
    }
    if w.kind == SensorKind::Pyramid {
        w.pyramid
            .settings(w, 1.0, false)
            .check(w.n_lenslets * w.pixels_per_lenslet, w.n_lenslets)
            .map_err(|e| {
                // The sensor's light ratio is the file's wfs.min_illumination.
                let field = match e.field {
                    "light_ratio" => "wfs.min_illumination".into(),
                    "n_lenslets" | "pixels_per_lenslet" => format!("wfs.{}", e.field),
                    other => format!("wfs.pyramid.{other}"),
                };
                FieldError::new(&field, e.message)
            })?;
    }
    let pupil_px = w.n_lenslets * w.pixels_per_lenslet;
    check_size(c, pupil_px, grid.n(), pitch_m / w.pixels_per_lenslet as f64)?;
    if let Some(side) = t.pupil.map_side()
        && side != pupil_px
    {
        return Err(FieldError::new(
            "telescope.pupil.file",
            format!(
                "the mask is {side}×{side} pixels; this sensor's pupil grid is {pupil_px}×{pupil_px} (wfs.n_lenslets × wfs.pixels_per_lenslet)"
            ),
        ));
    }
    let needed_m = t.pupil.outer_diameter_m();
    if t.diameter_m < needed_m - 1e-9 {
        return Err(FieldError::new(
            "telescope.diameter_m",
            format!(
                "the lenslet array spans {} m, smaller than this pupil ({needed_m:.3} m across)",
                t.diameter_m
            ),
        ));
    }
    let pupil = pupil_transmission(t, pupil_px);
    if let Some(pp) = t.petal_piston {
        let n = t.pupil.n_petals();
        if pp.sector >= n {
            return Err(FieldError::new(
                "telescope.petal_piston.sector",
                if n == 0 {
                    format!(
                        "this pupil has no petals ({}): use a pupil with spiders",
                        t.pupil
                    )
                } else {
                    format!(
                        "{} is not a petal of this pupil (petals 0..{n}: {})",
                        pp.sector, t.pupil
                    )
                },
            ));
        }
        if !pp.opd_m.is_finite() || pp.opd_m.abs() > 1e-5 {
            return Err(FieldError::new(
                "telescope.petal_piston.opd_m",
                format!("must be finite and within ±10 µm, got {}", pp.opd_m),
            ));
        }
    }
    LensletGeometry::new(&pupil, w.n_lenslets, w.min_illumination)
        .map_err(|e| FieldError::param("wfs", e))?;
    let wfs_band = band_named(&w.band, "band").map_err(|e| FieldError::param("wfs", e))?;
    let science_band =
        band_named(&c.science.band, "band").map_err(|e| FieldError::param("science", e))?;
    let photons_per_lenslet = checked_photons_per_frame(
        &wfs_band,
        c.source.magnitude,
        pitch_m.powi(2),
        c.loop_.frame_s(),
        w.throughput,
    )
    .map_err(|e| match e.field {
        "magnitude" => FieldError::param("source", e),
        _ => FieldError::param("wfs", e),
    })?;
    let sh = ShSettings {
        detector_pixels: w.detector_pixels,
        photons_per_lenslet,
        read_noise_e: w.read_noise_e,
        noise: w.noise,
        threshold_e: w.threshold_e,
        threshold_relative: w.threshold_relative,
        binning: w.binning().ok_or_else(|| {
            FieldError::new(
                "wfs.pixel_scale_lambda_over_d",
                format!(
                    "must be a multiple of 0.5 λ/d (0.5 = Nyquist) up to 8, got {}",
                    w.pixel_scale_lambda_over_d
                ),
            )
        })?,
    };
    sh.validate().map_err(|e| FieldError::param("wfs", e))?;
    c.atmosphere
        .validate()
        .map_err(|e| FieldError::param("atmosphere", e))?;
    let r0_wfs_m = c.atmosphere.r0_at(wfs_band.wavelength_m);
    if let Some(t) = r.gerchberg_min_illumination
        && !(t > 0.0 && t <= 1.0)
    {
        return Err(FieldError::new(
            "reconstructor.gerchberg_min_illumination",
            format!("must be in (0, 1], got {t}"),
        ));
    }
    if let crate::experiment::spec::CorrectorSpec::Dm {
        coupling,
        projection,
        stroke_m,
        svd_threshold,
        svd_drop,
        ..
    } = c.corrector
    {
        crate::correct::dm::check_coupling(coupling)
            .map_err(|e| FieldError::param("corrector", e))?;
        check_calibration(projection, stroke_m, svd_threshold, svd_drop)?;
        let pupil = || pupil_transmission(&c.telescope, w.n_lenslets * w.pixels_per_lenslet);
        check_lattice(c, pitch_m, &pupil).map_err(|(f, m)| FieldError::new(&f, m))?;
    }
    let noisy = matches!(w.kind, SensorKind::Diffractive | SensorKind::Pyramid) && w.noise;
    if !(r.gamma >= 0.0 && r.gamma.is_finite()) {
        return Err(FieldError::new(
            "reconstructor.gamma",
            format!(
                "must be ≥ 0 and finite (0 = least squares), got {}",
                r.gamma
            ),
        ));
    }
    if r.gamma > 0.0 && !noisy {
        return Err(FieldError::new(
            "reconstructor.gamma",
            "MMSE needs WFS noise (wfs.kind = \"diffractive\" and wfs.noise = true)",
        ));
    }
    let fourier = FourierConfig {
        extension: r.extension,
        periodic: r.periodic,
        modes: ModeRemoval {
            global_waffle: r.global_waffle,
            local_waffle: r.local_waffle,
            piston: false,
        },
        mmse: (r.gamma > 0.0 || r.filter.antialias()).then_some(Mmse {
            gamma: r.gamma,
            noise_var_rad2: 0.0,
            r0_m: r0_wfs_m,
            outer_scale_m: c.atmosphere.outer_scale_m,
        }),
        antialias: r.filter.antialias().then_some(r.aliasing_gain),
        pupil_samples_per_lenslet: w.pixels_per_lenslet,
    };
    let model = r.filter.model(w.kind.forward_model(w));
    fourier
        .validate(&grid, model.as_ref())
        .map_err(FieldError::recon)?;
    if r.kind == ReconKind::Mvm && c.outputs.eta {
        return Err(FieldError::new(
            "outputs.eta",
            "the exact noise propagation is defined for the Fourier reconstructor (reconstructor.kind = \"fourier\")",
        ));
    }
    if c.outputs.log_every < 1 {
        return Err(FieldError::new("outputs.log_every", "must be ≥ 1"));
    }
    Ok(Resolved {
        pupil_px,
        pitch_m,
        pixel_m: pitch_m / w.pixels_per_lenslet as f64,
        grid,
        wfs_band,
        science_band,
        photons_per_lenslet,
        r0_wfs_m,
        sh,
        fourier,
    })
}

/// The calibrated MVM's inputs: only with `projection = "calibrated-mvm"`, one truncation rule,
/// a positive stroke within the sensor's linear range, a threshold in [0, 1).
fn check_calibration(
    projection: crate::correct::dm::DmProjection,
    stroke_m: Option<f64>,
    svd_threshold: Option<f64>,
    svd_drop: Option<usize>,
) -> Result<(), FieldError> {
    let calibrated = projection == crate::correct::dm::DmProjection::CalibratedMvm;
    for (name, set) in [
        ("corrector.stroke_m", stroke_m.is_some()),
        ("corrector.svd_threshold", svd_threshold.is_some()),
        ("corrector.svd_drop", svd_drop.is_some()),
    ] {
        if set && !calibrated {
            return Err(FieldError::new(
                name,
                "only applies to projection = \"calibrated-mvm\"",
            ));
        }
    }
    if svd_threshold.is_some() && svd_drop.is_some() {
        return Err(FieldError::new(
            "corrector.svd_drop",
            "give svd_threshold or svd_drop, not both",
        ));
    }
    if let Some(s) = stroke_m
        && !(s > 0.0 && s <= 1e-6)
    {
        return Err(FieldError::new(
            "corrector.stroke_m",
            format!("must be in (0, 1e-6] m (the sensor's linear range), got {s}"),
        ));
    }
    // The threshold's range; a count to drop is checked against the modes once the DM is built.
    crate::experiment::spec::svd_truncation(svd_threshold, svd_drop)
        .check(usize::MAX)
        .map_err(|e| FieldError::param("corrector", e))
}

/// Largest pupil mask file read, bytes (a 4096² float64 map is 128 MiB).
const MAX_MASK_BYTES: u64 = 1 << 27;

/// Reads the `.npy` map of a `shape = "mask"` pupil (the path relative to the experiment file's
/// folder) into the configuration, with a digest of its bytes.
pub fn load_pupil_map(config: &mut PointConfig, experiment_file: &str) -> Result<(), String> {
    let PupilShape::Mask { file, .. } = &config.telescope.pupil else {
        return Ok(());
    };
    let base = Path::new(experiment_file).parent().unwrap_or(Path::new(""));
    let path = base.join(file);
    let shown = path.display();
    let meta = std::fs::metadata(&path).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    if !meta.is_file() || meta.len() > MAX_MASK_BYTES {
        return Err(format!(
            "{shown}: not a regular file of at most {MAX_MASK_BYTES} bytes"
        ));
    }
    let bytes = std::fs::read(&path).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    let arr = crate::io::npy::parse(&bytes).map_err(|e| format!("{shown}: {e}"))?;
    // 64 bits: enough to tell a changed file from the one a cached job used.
    let digest = crate::random::fnv1a(&[&bytes]);
    config.telescope.pupil = config
        .telescope
        .pupil
        .clone()
        .with_map(arr.data, format!("{digest:016x}"));
    config
        .telescope
        .pupil
        .validate()
        .map_err(|e| format!("{shown}: {e}"))
}

/// The telescope's pupil transmission on an `n_px` grid, rasterised once per process for each
/// shape and grid (plans resolve and build many points of one pupil; the large segmented ones
/// take a good part of a second).
pub fn pupil_transmission(t: &TelescopeSpec, n_px: usize) -> Array2<f64> {
    static MEMO: OnceLock<Mutex<HashMap<String, Arc<Array2<f64>>>>> = OnceLock::new();
    if matches!(t.pupil, crate::optics::PupilShape::Circle { .. }) {
        return t.pupil.transmission(n_px, t.diameter_m);
    }
    let key = format!(
        "{}|{n_px}|{}",
        serde_json::to_string(&t.pupil).unwrap_or_default(),
        t.diameter_m.to_bits()
    );
    let memo = MEMO.get_or_init(Default::default);
    if let Some(m) = memo.lock().ok().and_then(|m| m.get(&key).cloned()) {
        return (*m).clone();
    }
    let map = Arc::new(t.pupil.transmission(n_px, t.diameter_m));
    if let Ok(mut m) = memo.lock() {
        if m.len() >= 16 {
            m.clear();
        }
        m.insert(key, map.clone());
    }
    (*map).clone()
}
