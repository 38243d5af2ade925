//! Rerun recordings: one `.rrd` per run ([`job`]), one comparison recording per experiment
//! ([`summary`]), each with the default layout of [`layout`] holding exactly the views of what it
//! logs; [`inspect`] reads a recording back (entities, snapshot steps, views) for the tests and
//! for a developer's checks.
//!
//! Maps are single-channel float images in the map's own unit (nm, rad, log10 of the DL peak),
//! named with the unit in the entity path and the view title: the viewer's readout under the
//! cursor is then that value (a depth image would report it as a distance in metres). Files are
//! written under a temporary name and renamed once the stream is closed (footer written), so an
//! interrupted run never leaves a truncated `.rrd`. Recording ids are deterministic; there is no
//! wall-clock timeline.

pub mod inspect;
pub mod job;
pub mod layout;
pub mod probe;
pub mod summary;

pub use job::{JobMeta, JobRecorder, snapshot_steps};
pub use layout::JobContents;
pub use probe::write_probe;
pub use summary::write_summary;

use ndarray::Array2;
use rerun::blueprint::{Blueprint, BlueprintActivation};
use rerun::log::LogMsg;
use rerun::{
    ApplicationId, BarChart, Color, ColorModel, Image, RecordingStream, RecordingStreamBuilder,
    Scalars, SeriesLines, TimeColumn,
};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A recording being written to `tmp`, renamed to `path` when [`close`](Self::close)d.
struct FileStream {
    rec: RecordingStream,
    tmp: PathBuf,
    path: PathBuf,
}

impl FileStream {
    /// A stream to `path` (written as `.<file>.<pid>.0.tmp` beside it) with the layout
    /// `blueprint` builds and its name, and nothing of the wall clock (no `log_time` timeline, no
    /// start time: the viewer then titles the recording by its name).
    fn open(
        path: &Path,
        app_id: &str,
        recording_id: &str,
        name: &str,
        blueprint: impl FnOnce() -> Blueprint,
        shared_as: Option<&str>,
    ) -> anyhow::Result<Self> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        // The temporary-file pattern of `io::write_atomic`, so a killed run's recordings are
        // removed by `io::remove_stale_temporaries` at the next run.
        let name_of = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let tmp = path.with_file_name(format!(
            ".{}.{}.0.tmp",
            name_of.unwrap_or_default(),
            std::process::id()
        ));
        let app = application_id(app_id);
        let layout = blueprint_msgs(&app, blueprint, shared_as)?;
        let rec = RecordingStreamBuilder::new(app)
            .recording_id(recording_id)
            .send_properties(false)
            .save(&tmp)?;
        // the layout right after the store's info, as `with_blueprint` would send it
        for msg in layout.iter() {
            rec.record_msg(msg.clone());
        }
        rec.set_log_time_enabled(false);
        rec.send_recording_name(name)?;
        Ok(Self {
            rec,
            tmp,
            path: path.to_path_buf(),
        })
    }

    /// Flushes, closes the stream (the sink writes the footer when its last clone drops) and
    /// renames the file into place.
    fn close(self) -> anyhow::Result<PathBuf> {
        self.rec.flush_blocking()?;
        let Self { rec, tmp, path } = self;
        drop(rec);
        std::fs::rename(&tmp, &path)?;
        Ok(path)
    }
}

/// The messages of the layout `blueprint` builds for application `app`; a layout `shared_as` a
/// kind is built once per application and kind in a process and sent again into every recording
/// of that kind.
/// rerun 0.36.3 builds a blueprint's messages in a memory recording whose sink holds a handle to
/// that same recording, so it is never dropped and its two threads run until the process ends.
/// One layout per recording (`with_blueprint`) would keep two threads per recorded run — 6 000
/// a third of the way through a cold `reproduce all`, waking on their flush ticks, under a limit
/// of 32 768 processes and threads; one per kind keeps two per job layout and two per layout of
/// its own (one per experiment: the comparison, the probe maps).
fn blueprint_msgs(
    app: &ApplicationId,
    blueprint: impl FnOnce() -> Blueprint,
    shared_as: Option<&str>,
) -> anyhow::Result<Arc<Vec<LogMsg>>> {
    static SHARED: Mutex<Vec<(String, Arc<Vec<LogMsg>>)>> = Mutex::new(Vec::new());
    let key = shared_as.map(|kind| format!("{app:?} {kind}"));
    let mut shared = SHARED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, msgs)) = shared.iter().find(|(k, _)| Some(k) == key.as_ref()) {
        return Ok(msgs.clone());
    }
    let (capture, storage) = RecordingStreamBuilder::new(app.clone())
        .send_properties(false)
        .memory()?;
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    blueprint().send(&capture, activation)?;
    let own = capture.store_info().map(|info| info.store_id);
    let msgs: Vec<LogMsg> = storage
        .take()
        .into_iter()
        .filter(|m| Some(m.store_id()) != own.as_ref())
        .collect();
    // the memory sink holds a handle to `capture`: swapping it out lets both drop
    capture.disconnect();
    let msgs = Arc::new(msgs);
    if let Some(key) = key {
        shared.push((key, msgs.clone()));
    }
    Ok(msgs)
}

/// A long-exposure PSF (units of the diffraction-limited peak) as a map of its log10.
fn log10_psf_map(psf: &Array2<f64>) -> Image {
    scalar_map(&psf.mapv(|v| v.max(1e-9).log10()), 1.0)
}

/// An application id from an experiment name: characters rerun would rewrite (`.` among them)
/// become `_`, so the viewer shows the name as given.
fn application_id(name: &str) -> ApplicationId {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    ApplicationId::try_new(clean).unwrap_or_else(|_| "fourier-ao".into())
}

/// A scalar series at steps `first_step …` as one chunk, with its legend name (and colour).
fn log_series(
    rec: &RecordingStream,
    path: &str,
    name: &str,
    color: Option<Color>,
    first_step: usize,
    values: &[f64],
) -> anyhow::Result<()> {
    let mut style = SeriesLines::new().with_names([name]);
    if let Some(c) = color {
        style = style.with_colors([c]);
    }
    rec.log_static(path, &style)?;
    let steps = first_step as i64..(first_step + values.len()) as i64;
    rec.send_columns(
        path,
        [TimeColumn::new_sequence("step", steps)],
        Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// A scalar map as a one-channel f32 image, values multiplied by `scale` (row = y, column = x).
fn scalar_map(a: &Array2<f64>, scale: f64) -> Image {
    let (h, w) = a.dim();
    let data: Vec<f32> = a.iter().map(|v| (v * scale) as f32).collect();
    Image::from_elements(&data, [w as u32, h as u32], ColorModel::L)
}

/// Where one of several PSDs drawn in one bar chart goes: bars of series `slot` of `slots` sit
/// side by side in each frequency bin, so overlaid spectra do not hide one another.
#[derive(Debug, Clone, Copy)]
struct BarSlot {
    slot: usize,
    slots: usize,
    rgb: [u8; 3],
}

/// A radially averaged PSD `(f [m⁻¹], W [rad² m²])` as bars of `log10 W` at `log10 f` (the
/// f = 0 bin left out), each bin split between the series of its chart.
fn log10_psd_bars(psd: &[(f64, f64)], at: BarSlot) -> BarChart {
    let pts: Vec<(f64, f64)> = psd
        .iter()
        .filter(|(f, _)| *f > 0.0)
        .map(|(f, w)| (f.log10(), w.max(1e-30).log10()))
        .collect();
    let step = |i: usize| -> f64 {
        match (
            i.checked_sub(1).map(|k| pts[k].0),
            pts.get(i + 1).map(|p| p.0),
        ) {
            (_, Some(next)) => next - pts[i].0,
            (Some(prev), None) => pts[i].0 - prev,
            (None, None) => 0.1,
        }
    };
    let slots = at.slots.max(1) as f64;
    let (mut x, mut widths) = (Vec::with_capacity(pts.len()), Vec::with_capacity(pts.len()));
    for (i, p) in pts.iter().enumerate() {
        let w = 0.9 * step(i) / slots;
        x.push(p.0 - 0.45 * step(i) + (at.slot as f64 + 0.5) * w);
        widths.push(w as f32);
    }
    BarChart::new(pts.iter().map(|p| p.1).collect::<Vec<f64>>())
        .with_abscissa(x)
        .with_widths(widths)
        .with_color(Color::from_rgb(at.rgb[0], at.rgb[1], at.rgb[2]))
}

#[cfg(test)]
mod tests {
    use super::layout::{JobContents, job_blueprint};
    use super::*;
    use crate::record::inspect::read_rrd;

    /// This process's threads whose name starts with `prefix` (`None` without `/proc`).
    fn threads_named(prefix: &str) -> Option<usize> {
        let tasks = std::fs::read_dir("/proc/self/task").ok()?;
        let named = tasks
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .filter(|name| name.starts_with(prefix))
            .count();
        Some(named)
    }

    #[test]
    fn recordings_of_one_layout_leave_no_threads_behind() {
        // rerun names each stream's forwarding thread `RecordingStream::batcher_to_sink`
        let Some(before) = threads_named("RecordingStream") else {
            return;
        };
        let dir = std::env::temp_dir().join(format!("fourier-ao-threads-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let contents = JobContents {
            psf: true,
            psd: true,
            petals: false,
        };
        for i in 0..40 {
            let path = dir.join(format!("{i}.rrd"));
            let s = FileStream::open(
                &path,
                "ext-threads",
                &format!("r{i}"),
                "run",
                || job_blueprint(contents),
                Some("job"),
            )
            .unwrap();
            s.rec.log("x", &Scalars::new([1.0])).unwrap();
            s.close().unwrap();
        }
        let after = threads_named("RecordingStream").unwrap();
        assert!(
            after < before + 20,
            "{before} → {after} forwarding threads after 40 recordings"
        );
        // the layout is in every file, the last as the first
        for i in [0, 39] {
            let c = read_rrd(&dir.join(format!("{i}.rrd"))).unwrap();
            assert!(!c.views.is_empty(), "recording {i} has no layout");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
