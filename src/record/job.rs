//! The recording of one run (one `.rrd` per job, timeline `step`): the Strehl series of every
//! frame, the residual rms of the exposure, phase and slope maps at the snapshot steps, and the
//! long-exposure PSF and PSDs (static), with the layout of [`job_blueprint`].

use super::layout::{
    EXTENDED_X_RAD, EXTENDED_Y_RAD, JobContents, PETAL_RMS_NM, PSD_RESIDUAL, PSD_TURBULENCE,
    PSF_LOG10, RECONSTRUCTION_NM, RESIDUAL_NM, RMS_NM, SLOPES_X_RAD, SLOPES_Y_RAD, STREHL,
    TURBULENCE_NM, job_blueprint,
};
use super::{BarSlot, FileStream, log_series, log10_psd_bars, log10_psf_map, scalar_map};
use crate::control::{FrameObserver, FrameView, LoopMode, LoopParams, RunOutput};
use ndarray::Array2;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Frames whose phase and slope maps are logged: the first corrected frame (closed loop: the
/// first the loop's delay lets a measurement act on; open loop: frame 0), the first exposure
/// frame (after convergence), the last frame of the exposure, and every `log_every`-th frame.
pub fn snapshot_steps(params: &LoopParams, log_every: usize) -> BTreeSet<usize> {
    let total = params.warmup_frames + params.exposure_frames;
    let first_corrected = match params.mode {
        LoopMode::Closed => params.delay_frames,
        LoopMode::Open => 0,
    };
    let mut steps: BTreeSet<usize> = (0..total).step_by(log_every.max(1)).collect();
    steps.extend(
        [
            first_corrected,
            params.warmup_frames,
            total.saturating_sub(1),
        ]
        .into_iter()
        .filter(|&s| s < total),
    );
    steps
}

/// Records one run; also the run's [`FrameObserver`].
pub struct JobRecorder {
    stream: FileStream,
    snapshots: BTreeSet<usize>,
    warmup_frames: usize,
    grid_n: usize,
    pub error: Option<String>,
}

/// What [`JobRecorder::create`] needs besides the path.
#[derive(Debug, Clone)]
pub struct JobMeta<'a> {
    /// Application id: the experiment (the viewer groups recordings by it).
    pub app_id: &'a str,
    pub recording_id: &'a str,
    /// Name the viewer lists: experiment / point label / seed.
    pub name: &'a str,
    pub loop_params: &'a LoopParams,
    pub log_every: usize,
    /// Side of the extended-slope grid.
    pub grid_n: usize,
    pub contents: JobContents,
}

impl JobRecorder {
    /// Opens `path` (written as a temporary file beside it until [`finish`](Self::finish)).
    pub fn create(path: &Path, meta: &JobMeta<'_>) -> anyhow::Result<Self> {
        let stream = FileStream::open(
            path,
            meta.app_id,
            meta.recording_id,
            meta.name,
            || job_blueprint(meta.contents),
            Some(&format!("job {:?}", meta.contents)),
        )?;
        Ok(Self {
            stream,
            snapshots: snapshot_steps(meta.loop_params, meta.log_every),
            warmup_frames: meta.loop_params.warmup_frames,
            grid_n: meta.grid_n,
            error: None,
        })
    }

    fn log_frame(&self, v: &FrameView<'_>) -> anyhow::Result<()> {
        let rec = &self.stream.rec;
        rec.set_time_sequence("step", v.step as i64);
        rec.log(TURBULENCE_NM, &scalar_map(v.turbulence_m, 1e9))?;
        rec.log(RECONSTRUCTION_NM, &scalar_map(v.reconstruction_m, 1e9))?;
        rec.log(RESIDUAL_NM, &scalar_map(v.residual_m, 1e9))?;
        rec.log(SLOPES_X_RAD, &scalar_map(v.slopes_x_rad, 1.0))?;
        rec.log(SLOPES_Y_RAD, &scalar_map(v.slopes_y_rad, 1.0))?;
        let n = self.grid_n;
        let ex = Array2::from_shape_vec((n, n), v.extended_x_rad.to_vec())?;
        let ey = Array2::from_shape_vec((n, n), v.extended_y_rad.to_vec())?;
        rec.log(EXTENDED_X_RAD, &scalar_map(&ex, 1.0))?;
        rec.log(EXTENDED_Y_RAD, &scalar_map(&ey, 1.0))?;
        Ok(())
    }

    /// Logs the series, PSF and PSDs, closes the stream (footer) and renames the file into place.
    pub fn finish(self, out: &RunOutput, psf: Option<&Array2<f64>>) -> anyhow::Result<PathBuf> {
        if let Some(e) = &self.error {
            anyhow::bail!("recording {}: {e}", self.stream.path.display());
        }
        let w = self.warmup_frames.min(out.residual_rms_nm.len());
        let rec = &self.stream.rec;
        log_series(rec, STREHL, "K-band Strehl (on-axis)", None, 0, &out.strehl)?;
        let rms = &out.residual_rms_nm[w..];
        log_series(rec, RMS_NM, "residual rms, exposure [nm]", None, w, rms)?;
        if let Some(petal) = out.petal_rms_nm.get(w..).filter(|p| !p.is_empty()) {
            let name = "petal piston rms, exposure [nm]";
            log_series(rec, PETAL_RMS_NM, name, None, w, petal)?;
        }
        if let Some(psf) = psf {
            rec.log_static(PSF_LOG10, &log10_psf_map(psf))?;
        }
        if !out.psd_residual.is_empty() {
            rec.log_static(
                PSD_RESIDUAL,
                &log10_psd_bars(
                    &out.psd_residual,
                    BarSlot {
                        slot: 0,
                        slots: 2,
                        rgb: [230, 120, 40],
                    },
                ),
            )?;
            rec.log_static(
                PSD_TURBULENCE,
                &log10_psd_bars(
                    &out.psd_turbulence,
                    BarSlot {
                        slot: 1,
                        slots: 2,
                        rgb: [120, 120, 120],
                    },
                ),
            )?;
        }
        self.stream.close()
    }
}

impl FrameObserver for JobRecorder {
    fn wants(&self, step: usize) -> bool {
        self.snapshots.contains(&step)
    }
    fn frame(&mut self, view: &FrameView<'_>) {
        if self.error.is_none()
            && let Err(e) = self.log_frame(view)
        {
            self.error = Some(e.to_string());
        }
    }
}
