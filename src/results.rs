//! What a run produced, as the tables, figures and the report read it: job records aggregated per
//! sweep point ([`PointSummary`], with [`Stat`] means and 95 % confidence intervals), an
//! experiment's result ([`ExperimentResult`]) and the benchmark rows. Data and its reductions
//! only; nothing here runs a simulation or writes a file.

use crate::control::LoopMode;
use crate::experiment::{JobRecord, Plan};
use crate::metrics::budget::Budget;
use ndarray::Array2;

/// Mean, sample standard deviation and 95 % CI half-width (Student t) of a sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stat {
    pub mean: f64,
    pub std: f64,
    pub ci95: f64,
    pub n: usize,
}

/// Two-sided 97.5 % Student-t quantile for `dof` degrees of freedom.
pub fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    if dof == 0 {
        f64::NAN
    } else if dof <= 30 {
        T[dof - 1]
    } else {
        1.96
    }
}

impl Stat {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n.max(1) as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let ci95 = if n > 1 {
            t975(n - 1) * std / (n as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, std, ci95, n }
    }

    /// A single exact value (no spread).
    pub fn exact(value: f64) -> Self {
        Self {
            mean: value,
            std: 0.0,
            ci95: 0.0,
            n: 1,
        }
    }

    pub fn lo(&self) -> f64 {
        self.mean - self.ci95
    }

    pub fn hi(&self) -> f64 {
        self.mean + self.ci95
    }

    /// Standard error of the mean.
    pub fn sem(&self) -> f64 {
        self.std / (self.n.max(1) as f64).sqrt()
    }
}

/// One sweep point aggregated over its seeds.
#[derive(Debug, Clone)]
pub struct PointSummary {
    pub experiment: String,
    pub point: usize,
    pub case: String,
    pub label: String,
    pub first: JobRecord,
    pub long_strehl: Stat,
    pub marechal: Stat,
    pub residual_rms_nm: Stat,
    pub eta: Option<f64>,
    pub eta_loop: Option<Stat>,
    pub long_strehl_peak: Option<Stat>,
    /// OOMAO's `Σ|OTF|` estimator on the long-exposure PSF (when accumulated).
    pub long_strehl_otf: Option<Stat>,
    /// Mean over the exposure of the residual's petal-piston rms, nm (pupils with spiders).
    pub petal_rms_nm: Option<Stat>,
    /// The analytic error budget of the point's system (from its first job).
    pub budget: Option<Budget>,
    /// Closed-loop runs of the point that diverged or were still diverging
    /// ([`crate::health::health`]).
    pub unconverged: usize,
}

impl PointSummary {
    /// The point's Gerchberg iterations (0 for the other extensions).
    pub fn iterations(&self) -> usize {
        self.first.config.reconstructor.extension.iterations()
    }

    pub fn window(&self) -> usize {
        self.first.config.reconstructor.window
    }

    pub fn periodic(&self) -> bool {
        self.first.config.reconstructor.periodic
    }
}

/// Rms over the exposure frames (after `warmup`) of a per-frame series; `None` when it has none.
fn exposure_rms(series: &[f64], warmup: usize) -> Option<f64> {
    let v = series.get(warmup..).filter(|v| !v.is_empty())?;
    Some((v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
}

/// Mean residual rms (nm) over a job's exposure frames.
pub fn exposure_rms_nm(r: &JobRecord) -> f64 {
    exposure_rms(&r.output.residual_rms_nm, r.config.loop_.warmup_frames).unwrap_or(0.0)
}

/// Rms over a job's exposure frames of the residual's petal-piston rms, nm (pupils with spiders).
pub fn exposure_petal_rms_nm(r: &JobRecord) -> Option<f64> {
    exposure_rms(&r.output.petal_rms_nm, r.config.loop_.warmup_frames)
}

/// Aggregates records (already in (point, seed) order) per point.
pub fn summarise(records: &[JobRecord]) -> Vec<PointSummary> {
    let mut out: Vec<PointSummary> = Vec::new();
    let mut start = 0;
    while start < records.len() {
        let p = records[start].point;
        let end = start + records[start..].iter().take_while(|r| r.point == p).count();
        let g = &records[start..end];
        let col = |f: &dyn Fn(&JobRecord) -> f64| Stat::of(&g.iter().map(f).collect::<Vec<_>>());
        let peaks: Vec<f64> = g.iter().filter_map(|r| r.output.long_strehl_peak).collect();
        let otfs: Vec<f64> = g.iter().filter_map(|r| r.output.long_strehl_otf).collect();
        let loops: Vec<f64> = g.iter().filter_map(|r| r.eta_loop).collect();
        let petals: Vec<f64> = g.iter().filter_map(exposure_petal_rms_nm).collect();
        out.push(PointSummary {
            experiment: g[0].experiment.clone(),
            point: p,
            case: g[0].case.clone(),
            label: g[0].label.clone(),
            first: g[0].clone(),
            long_strehl: col(&|r| r.output.long_strehl),
            marechal: col(&|r| r.output.marechal),
            residual_rms_nm: col(&|r| exposure_rms_nm(r)),
            eta: g[0].eta,
            eta_loop: (!loops.is_empty()).then(|| Stat::of(&loops)),
            long_strehl_peak: (!peaks.is_empty()).then(|| Stat::of(&peaks)),
            long_strehl_otf: (!otfs.is_empty()).then(|| Stat::of(&otfs)),
            petal_rms_nm: (!petals.is_empty()).then(|| Stat::of(&petals)),
            budget: g[0].budget,
            unconverged: g
                .iter()
                .filter(|r| crate::health::health(r) != crate::health::Health::Converged)
                .count(),
        });
        start = end;
    }
    out
}

/// An experiment's results as the figures see them.
pub struct ExperimentResult {
    pub plan: Plan,
    pub records: Vec<JobRecord>,
    pub summary: Vec<PointSummary>,
}

impl ExperimentResult {
    /// Summaries of `case` (and window / periodic where given), sorted by iterations.
    pub fn select(
        &self,
        case: &str,
        window: Option<usize>,
        periodic: Option<bool>,
    ) -> Vec<&PointSummary> {
        let mut v: Vec<&PointSummary> = self
            .summary
            .iter()
            .filter(|s| s.case == case)
            .filter(|s| window.is_none_or(|w| s.window() == w))
            .filter(|s| periodic.is_none_or(|p| s.periodic() == p))
            .collect();
        v.sort_by_key(|s| s.iterations());
        v
    }

    /// The point of `case` at the given window, periodic condition and iterations (each `None`
    /// matches any).
    pub fn pick(
        &self,
        case: &str,
        window: Option<usize>,
        periodic: Option<bool>,
        iterations: Option<usize>,
    ) -> Option<&PointSummary> {
        self.select(case, window, periodic)
            .into_iter()
            .find(|s| iterations.is_none_or(|i| s.iterations() == i))
    }

    /// Records of one point.
    pub fn records_of(&self, point: usize) -> Vec<&JobRecord> {
        self.records.iter().filter(|r| r.point == point).collect()
    }

    /// Number of seeds.
    pub fn n_seeds(&self) -> usize {
        self.plan.seeds.len()
    }

    /// Whether the experiment runs the closed loop.
    pub fn closed_loop(&self) -> bool {
        self.records
            .first()
            .is_some_and(|r| r.config.loop_.mode == LoopMode::Closed)
    }

    /// Mean long-exposure PSF of a point over its seeds.
    pub fn mean_psf(&self, point: usize) -> Option<Array2<f64>> {
        let recs = self.records_of(point);
        let mut acc: Option<Array2<f64>> = None;
        for x in &recs {
            let psf = x.psf.as_ref()?;
            match &mut acc {
                Some(a) => *a += psf,
                None => acc = Some(psf.clone()),
            }
        }
        acc.map(|a| a / recs.len() as f64)
    }

    /// Azimuthal contrast profile of a point's mean PSF (λ/D, intensity / diffraction-limited
    /// peak), rings of ¼ λ/D out to `max_lambda_over_d`.
    pub fn contrast_profile(
        &self,
        point: usize,
        max_lambda_over_d: f64,
    ) -> Option<Vec<(f64, f64)>> {
        let pad = self.records.first()?.config.science.psf_pad;
        Some(crate::science::contrast_profile(
            &self.mean_psf(point)?,
            pad,
            max_lambda_over_d,
        ))
    }

    /// Per-seed contrast profiles of a point.
    pub fn contrast_profiles(&self, point: usize, max_lambda_over_d: f64) -> Vec<Vec<(f64, f64)>> {
        self.records_of(point)
            .iter()
            .filter_map(|x| {
                let pad = x.config.science.psf_pad;
                x.psf
                    .as_ref()
                    .map(|p| crate::science::contrast_profile(p, pad, max_lambda_over_d))
            })
            .collect()
    }
}

/// One cell of a plain table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    U(u64),
    F(f64),
    OptF(Option<f64>),
    S(String),
    B(bool),
}

/// A row type written as a table: its column names and the cells of one row, in order.
pub trait Tabular {
    const COLUMNS: &'static [&'static str];
    fn cells(&self) -> Vec<Cell>;
}

/// One row of `bench.csv`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BenchRow {
    pub n_lenslets: usize,
    pub reconstructor: String,
    pub iterations: usize,
    pub precision: String,
    pub us_per_frame: f64,
    /// Of `us_per_frame`, the transforms alone (row FFTs and the transposes between them, timed on
    /// their own with the same plans and buffers); NaN for the MVM.
    pub transform_us: f64,
    /// Gerchberg iterate (`complex`: the reference code, `real`: packed); empty for the others.
    pub iterate: String,
    /// Extension window `n` of the Fourier grid `N = nL + 2n` (0 for the MVM).
    pub window: usize,
    /// Grid points N² (Fourier) or phase unknowns (MVM).
    pub n_modes: usize,
    pub n_slopes: usize,
    /// `true` where the MVM matrix is the real least-squares one, `false` where it only has its shape.
    pub exact_matrix: bool,
}

impl BenchRow {
    /// The share of the frame spent outside its transforms, `1 − transform_us / us_per_frame`
    /// (`None` where the transforms were not timed: the MVM).
    pub fn outside_transforms(&self) -> Option<f64> {
        self.transform_us
            .is_finite()
            .then(|| 1.0 - self.transform_us / self.us_per_frame)
    }
}

impl Tabular for BenchRow {
    const COLUMNS: &'static [&'static str] = &[
        "n_lenslets",
        "reconstructor",
        "iterations",
        "precision",
        "us_per_frame",
        "transform_us",
        "iterate",
        "window",
        "n_modes",
        "n_slopes",
        "exact_matrix",
    ];
    fn cells(&self) -> Vec<Cell> {
        vec![
            Cell::U(self.n_lenslets as u64),
            Cell::S(self.reconstructor.clone()),
            Cell::U(self.iterations as u64),
            Cell::S(self.precision.clone()),
            Cell::F(self.us_per_frame),
            Cell::F(self.transform_us),
            Cell::S(self.iterate.clone()),
            Cell::U(self.window as u64),
            Cell::U(self.n_modes as u64),
            Cell::U(self.n_slopes as u64),
            Cell::B(self.exact_matrix),
        ]
    }
}

/// End-to-end closed-loop frame rate of a configuration and its time split per stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct E2eRow {
    pub config: String,
    pub frames: usize,
    pub frames_per_s: f64,
    pub atmosphere_ms: f64,
    pub wfs_ms: f64,
    pub reconstruction_ms: f64,
    pub science_ms: f64,
    /// The calibrated MVM's push–pull interaction matrix and its SVD, seconds (MVM rows only).
    pub interaction_matrix_s: Option<f64>,
    pub svd_s: Option<f64>,
    /// The loop's reconstructor alone on one of its frames of slopes (median ms over repeated
    /// frames): what the reconstruction stage is compared with (none where the calibrated MVM
    /// maps the slopes to commands itself).
    pub reconstructor_ms: Option<f64>,
    /// Its phase put on the pupil grid alone (the Fourier interpolation and piston), median ms.
    pub pupil_phase_ms: Option<f64>,
}

impl Tabular for E2eRow {
    const COLUMNS: &'static [&'static str] = &[
        "config",
        "frames",
        "frames_per_s",
        "atmosphere_ms",
        "wfs_ms",
        "reconstruction_ms",
        "science_ms",
        "interaction_matrix_s",
        "svd_s",
        "reconstructor_ms",
        "pupil_phase_ms",
    ];
    fn cells(&self) -> Vec<Cell> {
        vec![
            Cell::S(self.config.clone()),
            Cell::U(self.frames as u64),
            Cell::F(self.frames_per_s),
            Cell::F(self.atmosphere_ms),
            Cell::F(self.wfs_ms),
            Cell::F(self.reconstruction_ms),
            Cell::F(self.science_ms),
            Cell::OptF(self.interaction_matrix_s),
            Cell::OptF(self.svd_s),
            Cell::OptF(self.reconstructor_ms),
            Cell::OptF(self.pupil_phase_ms),
        ]
    }
}

/// The parameters of a configuration as the paper's Table 1 lists them: `(parameter, ours,
/// paper)`, derived by the run stage.
pub type ParameterRows = Vec<(String, String, String)>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn student_t_quantiles_and_the_normal_limit() {
        assert!(t975(0).is_nan());
        assert_eq!(t975(1), 12.706);
        assert_eq!(t975(9), 2.262);
        assert_eq!(t975(30), 2.042);
        assert_eq!(t975(31), 1.96);
        // Decreasing towards the normal quantile.
        assert!((1..30).all(|d| t975(d) > t975(d + 1)));
    }

    #[test]
    fn stat_mean_std_and_interval() {
        let s = Stat::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.ci95 - 3.182 * s.std / 2.0).abs() < 1e-15);
        assert!((s.lo() - (2.5 - s.ci95)).abs() < 1e-15 && s.hi() > s.mean);
        assert!((s.sem() - s.std / 2.0).abs() < 1e-15);
        let one = Stat::of(&[7.0]);
        assert_eq!((one.mean, one.std, one.ci95, one.n), (7.0, 0.0, 0.0, 1));
        assert_eq!(Stat::exact(3.0), one_with(3.0));
    }

    fn one_with(v: f64) -> Stat {
        Stat::of(&[v])
    }
}
