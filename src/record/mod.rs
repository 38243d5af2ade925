//! Rerun recordings (one `.rrd` per run, timeline `step`): Strehl and residual rms series,
//! turbulent / reconstructed / residual phase and measured / extended slope images every
//! `log_every` frames, long-exposure PSF (log10) and residual PSD at the end, with a default
//! blueprint. Deterministic recording ids; no wall-clock timeline. The file is written under a
//! temporary name and renamed once the stream is closed (footer written), so an interrupted run
//! never leaves a truncated `.rrd`.

use crate::control::{FrameObserver, FrameView, RunOutput};
use ndarray::Array2;
use rerun::blueprint::{
    BarChartView, Blueprint, Horizontal, Spatial2DView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::components::Colormap;
use rerun::{
    BarChart, DepthImage, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TimeColumn,
};
use std::path::{Path, PathBuf};

/// Application id shared by every recording (blueprints match on it).
pub const APP_ID: &str = "fourier-ao";

/// The default viewer layout.
pub fn blueprint() -> Blueprint {
    Blueprint::new(
        Vertical::new([
            Horizontal::new([
                TimeSeriesView::new("K-band Strehl")
                    .with_origin("/strehl")
                    .into(),
                TimeSeriesView::new("Residual rms [nm]")
                    .with_origin("/residual_rms_nm")
                    .into(),
            ])
            .into(),
            Horizontal::new([
                Spatial2DView::new("Turbulence [nm]")
                    .with_origin("/phase/turbulence_nm")
                    .into(),
                Spatial2DView::new("Reconstruction [nm]")
                    .with_origin("/phase/reconstruction_nm")
                    .into(),
                Spatial2DView::new("Residual [nm]")
                    .with_origin("/phase/residual_nm")
                    .into(),
            ])
            .into(),
            Horizontal::new([
                Spatial2DView::new("x slopes [rad]")
                    .with_origin("/slopes/x")
                    .into(),
                Spatial2DView::new("y slopes [rad]")
                    .with_origin("/slopes/y")
                    .into(),
                Spatial2DView::new("x slopes extended")
                    .with_origin("/slopes/x_extended")
                    .into(),
                Spatial2DView::new("y slopes extended")
                    .with_origin("/slopes/y_extended")
                    .into(),
            ])
            .into(),
            Horizontal::new([
                Spatial2DView::new("Long-exposure PSF (log10)")
                    .with_origin("/psf")
                    .into(),
                BarChartView::new("Residual PSD (log10 rad² m²) vs f bin")
                    .with_origin("/psd")
                    .into(),
            ])
            .into(),
        ])
        .with_row_shares([1.0, 1.5, 1.5, 1.5]),
    )
    .with_time_panel(TimePanel::new().with_timeline("step"))
}

/// Records one run; also the run's [`FrameObserver`].
pub struct JobRecorder {
    rec: RecordingStream,
    tmp: PathBuf,
    path: PathBuf,
    log_every: usize,
    grid_n: usize,
    pub error: Option<String>,
}

fn image(a: &Array2<f64>, scale: f64) -> DepthImage {
    let (h, w) = a.dim();
    let data: Vec<f32> = a.iter().map(|v| (v * scale) as f32).collect();
    let lo = data.iter().copied().fold(f32::INFINITY, f32::min) as f64;
    let hi = data.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
    let arr = Array2::from_shape_vec((h, w), data).expect("shape");
    DepthImage::try_from(arr)
        .expect("2-D f32 image")
        .with_colormap(Colormap::Viridis)
        .with_depth_range([lo, hi.max(lo + 1e-12)])
}

impl JobRecorder {
    /// Opens `path` (written as `path.tmp` until [`finish`](Self::finish)).
    pub fn create(
        path: &Path,
        recording_id: &str,
        name: &str,
        log_every: usize,
        grid_n: usize,
    ) -> anyhow::Result<Self> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        let tmp = path.with_extension("rrd.tmp");
        let rec = RecordingStreamBuilder::new(APP_ID)
            .recording_id(recording_id)
            .send_properties(true) // recording_id() switches it off
            .recording_name(name)
            .with_blueprint(blueprint())
            .save(&tmp)?;
        rec.set_log_time_enabled(false);
        rec.log_static(
            "strehl",
            &SeriesLines::new().with_names(["K-band Strehl (on-axis)"]),
        )?;
        rec.log_static(
            "residual_rms_nm",
            &SeriesLines::new().with_names(["residual rms [nm]"]),
        )?;
        Ok(Self {
            rec,
            tmp,
            path: path.to_path_buf(),
            log_every: log_every.max(1),
            grid_n,
            error: None,
        })
    }

    fn log_frame(&self, v: &FrameView<'_>) -> anyhow::Result<()> {
        let rec = &self.rec;
        rec.set_time_sequence("step", v.step as i64);
        rec.log("phase/turbulence_nm", &image(v.turbulence_m, 1e9))?;
        rec.log("phase/reconstruction_nm", &image(v.reconstruction_m, 1e9))?;
        rec.log("phase/residual_nm", &image(v.residual_m, 1e9))?;
        rec.log("slopes/x", &image(v.slopes_x_rad, 1.0))?;
        rec.log("slopes/y", &image(v.slopes_y_rad, 1.0))?;
        let n = self.grid_n;
        let ex = Array2::from_shape_vec((n, n), v.extended_x_rad.to_vec())?;
        let ey = Array2::from_shape_vec((n, n), v.extended_y_rad.to_vec())?;
        rec.log("slopes/x_extended", &image(&ex, 1.0))?;
        rec.log("slopes/y_extended", &image(&ey, 1.0))?;
        Ok(())
    }

    /// Logs the series, PSF and PSD, closes the stream (footer) and renames the file into place.
    pub fn finish(self, out: &RunOutput, psf: Option<&Array2<f64>>) -> anyhow::Result<PathBuf> {
        if let Some(e) = &self.error {
            anyhow::bail!("recording {}: {e}", self.path.display());
        }
        let steps = TimeColumn::new_sequence("step", 0..out.strehl.len() as i64);
        self.rec.send_columns(
            "strehl",
            [steps.clone()],
            Scalars::new(out.strehl.iter().copied()).columns_of_unit_batches()?,
        )?;
        self.rec.send_columns(
            "residual_rms_nm",
            [steps],
            Scalars::new(out.residual_rms_nm.iter().copied()).columns_of_unit_batches()?,
        )?;
        let last = out.strehl.len().saturating_sub(1) as i64;
        self.rec.set_time_sequence("step", last);
        if let Some(psf) = psf {
            let log = psf.mapv(|v| v.max(1e-9).log10());
            self.rec.log("psf/log10", &image(&log, 1.0))?;
        }
        if !out.psd_residual.is_empty() {
            let r: Vec<f64> = out
                .psd_residual
                .iter()
                .map(|(_, w)| w.max(1e-30).log10())
                .collect();
            let t: Vec<f64> = out
                .psd_turbulence
                .iter()
                .map(|(_, w)| w.max(1e-30).log10())
                .collect();
            self.rec.log("psd/residual_log10", &BarChart::new(r))?;
            self.rec.log("psd/turbulence_log10", &BarChart::new(t))?;
        }
        self.rec.flush_blocking()?;
        let Self { rec, tmp, path, .. } = self;
        drop(rec); // last clone: the sink writes the footer and closes the file
        std::fs::rename(&tmp, &path)?;
        Ok(path)
    }
}

impl FrameObserver for JobRecorder {
    fn wants(&self, step: usize) -> bool {
        step.is_multiple_of(self.log_every)
    }
    fn frame(&mut self, view: &FrameView<'_>) {
        if self.error.is_none()
            && let Err(e) = self.log_frame(view)
        {
            self.error = Some(e.to_string());
        }
    }
}
