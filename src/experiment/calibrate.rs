//! The calibrated MVM's matrices for a sweep point (issue 12): the push–pull interaction matrix
//! on the point's sensor with its noise off, cached on disk under a hash of everything it
//! depends on (`<out>/cache/calibration/<hash>.im.npy`: pupil, sensor, photometry, DM, stroke,
//! model version), and its truncated-SVD command matrix, computed once per process for each
//! (matrix, truncation) and shared by the seeds that run in parallel. A cached matrix that does
//! not parse, has the wrong shape or holds a non-finite value is recomputed (with a warning on
//! stderr) and rewritten, never used.

use super::cache::interaction_key;
use super::plan::Point;
use crate::correct::calibration::{CommandMatrix, InteractionMatrix, SvdTruncation};
use crate::correct::dm::Mirror;
use crate::io::{npy, write_atomic};
use crate::param::ParamError;
use crate::wfs::WaveFrontSensor;
use ndarray::Array2;
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// How long the last calibration of this process took (for `bench`): interaction matrix
/// (0 when loaded from the disk cache) and SVD, seconds.
#[derive(Debug, Clone, Copy, Default)]
pub struct CalibrationTimes {
    pub interaction_s: f64,
    pub svd_s: f64,
    pub loaded: bool,
    /// Modes the truncated SVD kept, of how many.
    pub kept: usize,
    pub modes: usize,
}

static LAST_TIMES: Mutex<Option<CalibrationTimes>> = Mutex::new(None);

/// The times of the last calibration this process computed or loaded.
pub fn last_times() -> Option<CalibrationTimes> {
    LAST_TIMES.lock().ok().and_then(|t| *t)
}

type Memo = Mutex<HashMap<String, Arc<OnceLock<Result<Arc<CommandMatrix>, String>>>>>;

/// The command matrix of point `p`'s DM for its sensor's valid lenslets `valid`, measured on a
/// noise-free copy of the sensor (`sensor`, built only when the disk cache in `dir` has no sound
/// matrix).
pub fn command_matrix(
    p: &Point,
    dm: &dyn Mirror,
    valid: &Array2<bool>,
    sensor: &dyn Fn() -> anyhow::Result<Box<dyn WaveFrontSensor>>,
    stroke_m: f64,
    truncation: SvdTruncation,
    dir: Option<&Path>,
) -> anyhow::Result<Arc<CommandMatrix>> {
    static MEMO: OnceLock<Memo> = OnceLock::new();
    let im_key = interaction_key(p, stroke_m);
    let key = format!("{im_key}|{truncation:?}");
    let cell = {
        let mut memo = MEMO
            .get_or_init(Default::default)
            .lock()
            .map_err(|_| anyhow::anyhow!("calibration memo poisoned"))?;
        if memo.len() >= 8 {
            memo.retain(|_, v| v.get().is_none());
        }
        memo.entry(key).or_default().clone()
    };
    let made = cell.get_or_init(|| {
        let path = dir.map(|d| d.join(format!("{im_key}.im.npy")));
        let t = Instant::now();
        let (im, loaded) = interaction_matrix(dm, valid, sensor, stroke_m, path.as_deref())
            .map_err(|e| format!("{e:#}"))?;
        let interaction_s = if loaded {
            0.0
        } else {
            t.elapsed().as_secs_f64()
        };
        let t = Instant::now();
        let cm = CommandMatrix::truncated_svd(&im, truncation).map_err(field_error)?;
        let times = CalibrationTimes {
            interaction_s,
            svd_s: t.elapsed().as_secs_f64(),
            loaded,
            kept: cm.kept,
            modes: cm.singular_values.len(),
        };
        if let Ok(mut last) = LAST_TIMES.lock() {
            *last = Some(times);
        }
        Ok(Arc::new(cm))
    });
    made.clone().map_err(|e| anyhow::anyhow!(e))
}

/// A numerics parameter error as the `[corrector]` field it came from.
fn field_error(e: ParamError) -> String {
    format!("corrector.{}: {}", e.field, e.message)
}

/// The interaction matrix from `path` if it is there and sound (then `true`), else measured
/// (and written).
fn interaction_matrix(
    dm: &dyn Mirror,
    valid: &Array2<bool>,
    sensor: &dyn Fn() -> anyhow::Result<Box<dyn WaveFrontSensor>>,
    stroke_m: f64,
    path: Option<&Path>,
) -> anyhow::Result<(InteractionMatrix, bool)> {
    if let Some(path) = path
        && path.exists()
    {
        match load(path, dm, valid) {
            Ok(im) => return Ok((im, true)),
            Err(why) => eprintln!(
                "warning: cached interaction matrix {} is unusable ({why}); recomputing",
                path.display()
            ),
        }
    }
    let im = InteractionMatrix::push_pull(sensor()?.as_mut(), dm, stroke_m)
        .map_err(|e| anyhow::anyhow!(field_error(e)))?;
    if let Some(path) = path {
        store(path, &im)?;
    }
    Ok((im, false))
}

fn load(path: &Path, dm: &dyn Mirror, valid: &Array2<bool>) -> Result<InteractionMatrix, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let a = npy::parse(&bytes).map_err(|e| e.to_string())?.data;
    let matrix = faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]]);
    InteractionMatrix::from_matrix(matrix, dm, valid).map_err(|e| e.message)
}

fn store(path: &Path, im: &InteractionMatrix) -> anyhow::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let m = &im.matrix;
    let a = Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]);
    write_atomic(path, &npy::to_bytes(&a))
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))
}
