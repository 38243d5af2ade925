//! The comparison recording of an experiment (`recordings/<experiment>/summary.rrd`): per sweep
//! point, the seed-mean Strehl and rms series on one `step` timeline (one entity per point, named
//! by its label), its seed-mean long-exposure PSF and residual PSD — what a user opens first to
//! compare methods. Written from the job records, so it is rebuilt from the cache too.

use super::layout::{
    PSD_TURBULENCE, RMS_NM, STREHL, SummaryEntry, summary_blueprint, summary_path,
};
use super::{BarSlot, FileStream, log_series, log10_psd_bars, log10_psf_map};
use crate::results::ExperimentResult;
use ndarray::Array2;
use std::path::{Path, PathBuf};

/// Colours of the compared points (cycled), so the overlaid series and bars stay apart.
const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

/// Seed means of one point.
struct PointMeans {
    entry: SummaryEntry,
    seeds: usize,
    strehl: Vec<f64>,
    rms_nm: Vec<f64>,
    warmup_frames: usize,
    psf: Option<Array2<f64>>,
    psd_residual: Vec<(f64, f64)>,
    psd_turbulence: Vec<(f64, f64)>,
}

/// Element-wise mean of equally long series.
fn mean_series<'a>(series: impl Iterator<Item = &'a [f64]>) -> Vec<f64> {
    let mut sum: Vec<f64> = Vec::new();
    let mut n = 0usize;
    for s in series {
        if sum.is_empty() {
            sum = vec![0.0; s.len()];
        }
        for (a, b) in sum.iter_mut().zip(s) {
            *a += b;
        }
        n += 1;
    }
    sum.iter().map(|v| v / n.max(1) as f64).collect()
}

/// Mean of `(f, W)` profiles on the same bins.
fn mean_profile<'a>(profiles: impl Iterator<Item = &'a [(f64, f64)]> + Clone) -> Vec<(f64, f64)> {
    let Some(first) = profiles.clone().next() else {
        return Vec::new();
    };
    let w: Vec<Vec<f64>> = profiles
        .map(|p| p.iter().map(|(_, w)| *w).collect())
        .collect();
    let mean = mean_series(w.iter().map(|v| v.as_slice()));
    first.iter().zip(mean).map(|((f, _), w)| (*f, w)).collect()
}

/// Unique entity keys: the label's slug, with the point index where two slugs collide.
fn keys(labels: &[(usize, String)]) -> Vec<String> {
    let slugs: Vec<String> = labels
        .iter()
        .map(|(_, l)| crate::experiment::limits::slug(l))
        .collect();
    slugs
        .iter()
        .zip(labels)
        .map(|(s, (i, _))| {
            if s.is_empty() || slugs.iter().filter(|t| *t == s).count() > 1 {
                format!("p{i:03}_{s}")
            } else {
                s.clone()
            }
        })
        .collect()
}

fn point_means(r: &ExperimentResult) -> Vec<PointMeans> {
    let plan = &r.plan;
    let points: Vec<(usize, String)> = plan
        .points
        .iter()
        .filter(|p| p.config.outputs.rerun && r.records.iter().any(|x| x.point == p.index))
        .map(|p| (p.index, plan.short_label(p.index)))
        .collect();
    points
        .iter()
        .zip(keys(&points))
        .map(|((index, label), key)| {
            let recs = r.records_of(*index);
            let psf = r.mean_psf(*index);
            let psd_residual = mean_profile(recs.iter().map(|x| x.output.psd_residual.as_slice()));
            let psd_turbulence =
                mean_profile(recs.iter().map(|x| x.output.psd_turbulence.as_slice()));
            PointMeans {
                entry: SummaryEntry {
                    label: label.clone(),
                    key,
                    psf: psf.is_some(),
                    psd: !psd_residual.is_empty(),
                },
                seeds: recs.len(),
                strehl: mean_series(recs.iter().map(|x| x.output.strehl.as_slice())),
                rms_nm: mean_series(recs.iter().map(|x| x.output.residual_rms_nm.as_slice())),
                warmup_frames: plan.points[*index].config.loop_.warmup_frames,
                psf,
                psd_residual,
                psd_turbulence,
            }
        })
        .collect()
}

/// Writes `recordings/<experiment>/summary.rrd` under `out` (nothing if no point records);
/// returns its path.
pub fn write_summary(out: &Path, result: &ExperimentResult) -> anyhow::Result<Option<PathBuf>> {
    let plan = &result.plan;
    let means = point_means(result);
    if means.is_empty() {
        return Ok(None);
    }
    let path = out.join("recordings").join(&plan.name).join("summary.rrd");
    anyhow::ensure!(
        crate::experiment::limits::contained(out, &path),
        "recording {} is not under the output folder",
        path.display()
    );
    let entries: Vec<SummaryEntry> = means.iter().map(|m| m.entry.clone()).collect();
    let seeds = means.iter().map(|m| m.seeds).max().unwrap_or(0);
    let stream = FileStream::open(
        &path,
        &format!("{}-summary", plan.name),
        &format!("{}-summary", plan.name),
        &format!("{} · mean of {seeds} seeds", plan.name),
        || summary_blueprint(&entries),
        None,
    )?;
    let rec = &stream.rec;
    // One bar slot per point with a PSD, and one for the turbulence.
    let slots = means.len() + 1;
    for (k, m) in means.iter().enumerate() {
        let e = &m.entry;
        let rgb = PALETTE[k % PALETTE.len()];
        let color = rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2]);
        let w = m.warmup_frames.min(m.rms_nm.len());
        let strehl = summary_path(STREHL, &e.key);
        let rms = summary_path(RMS_NM, &e.key);
        log_series(rec, &strehl, &e.label, Some(color), 0, &m.strehl)?;
        log_series(rec, &rms, &e.label, Some(color), w, &m.rms_nm[w..])?;
        if let Some(psf) = &m.psf {
            rec.log_static(summary_path("psf", &e.key).as_str(), &log10_psf_map(psf))?;
        }
        if e.psd {
            rec.log_static(
                summary_path("psd", &e.key).as_str(),
                &log10_psd_bars(
                    &m.psd_residual,
                    BarSlot {
                        slot: k,
                        slots,
                        rgb,
                    },
                ),
            )?;
        }
    }
    // Common random numbers: every point of an experiment sees the same turbulence.
    if let Some(m) = means.iter().find(|m| !m.psd_turbulence.is_empty()) {
        rec.log_static(
            PSD_TURBULENCE,
            &log10_psd_bars(
                &m.psd_turbulence,
                BarSlot {
                    slot: slots - 1,
                    slots,
                    rgb: [120, 120, 120],
                },
            ),
        )?;
    }
    stream.close().map(Some)
}
