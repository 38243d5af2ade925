//! What the controller studies share: a case swept over one quantity `x` (the wind, the guide
//! star's magnitude), the integrator's case also over a gain scan; the best point of a case at
//! each `x` (the scan's best gain, or a controller's only point), its curves and table rows.

use super::common::{paired_difference, strehl_by_seed};
use super::plot::Curve;
use crate::results::{ExperimentResult, PointSummary, Stat};

/// The point's (first layer's) wind speed, m/s, `wind_scale` applied.
pub fn wind_speed(s: &PointSummary) -> f64 {
    let a = &s.first.config.atmosphere;
    a.layers[0].wind_speed_m_per_s * a.wind_scale
}

/// The distinct values of `x` over the points of `case`, ascending.
pub fn values(r: &ExperimentResult, case: &str, x: impl Fn(&PointSummary) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = r.summary.iter().filter(|s| s.case == case).map(x).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The point of `case` at `x = v` with the highest mean K Strehl.
pub fn best_at<'a>(
    r: &'a ExperimentResult,
    case: &str,
    x: impl Fn(&PointSummary) -> f64,
    v: f64,
) -> Option<&'a PointSummary> {
    r.summary
        .iter()
        .filter(|s| s.case == case && (x(s) - v).abs() < 1e-9)
        .max_by(|a, b| a.long_strehl.mean.total_cmp(&b.long_strehl.mean))
}

/// `y` of the best point of `case` at each of its `x`, with its 95 % band.
pub fn best_curve(
    r: &ExperimentResult,
    label: &str,
    color: plotters::style::RGBColor,
    case: &str,
    x: impl Fn(&PointSummary) -> f64 + Copy,
    y: impl Fn(&PointSummary) -> Stat,
) -> Curve {
    let mut c = Curve::new(label, color);
    for v in values(r, case, x) {
        if let Some(s) = best_at(r, case, x, v) {
            let st = y(s);
            c.points.push((v, st.mean));
            c.band.push((v, st.lo(), st.hi()));
        }
    }
    c
}

/// The points of `case` by `x`, then loop gain.
pub fn sorted_points<'a>(
    r: &'a ExperimentResult,
    case: &str,
    x: impl Fn(&PointSummary) -> f64,
) -> Vec<&'a PointSummary> {
    let mut pts: Vec<_> = r.summary.iter().filter(|s| s.case == case).collect();
    pts.sort_by(|a, b| {
        (x(a), a.first.config.loop_.gain)
            .partial_cmp(&(x(b), b.first.config.loop_.gain))
            .expect("finite")
    });
    pts
}

/// The gain column of a table row: the loop gain of a scanned integrator, else "per mode".
pub fn gain_cell(p: &PointSummary, scanned: bool) -> String {
    if scanned {
        format!("{:.2}", p.first.config.loop_.gain)
    } else {
        "per mode".into()
    }
}

/// `a − b` in K-Strehl points, paired by seed.
pub fn gap(r: &ExperimentResult, a: &PointSummary, b: &PointSummary) -> Option<Stat> {
    paired_difference(&strehl_by_seed(r, a), &strehl_by_seed(r, b))
}

/// The best-of-scan curves of the three controllers' cases `[integrator, OFC, PFC]` against `x`
/// (the integrator dashed), `y` the long-exposure K Strehl.
pub fn controller_curves(
    r: &ExperimentResult,
    cases: [&str; 3],
    x: impl Fn(&PointSummary) -> f64 + Copy,
) -> Vec<Curve> {
    ["integrator, best gain of the scan", "OFC", "PFC"]
        .into_iter()
        .zip(cases)
        .enumerate()
        .map(|(k, (label, case))| {
            let mut c = best_curve(r, label, super::plot::PALETTE[k], case, x, |s| {
                s.long_strehl
            });
            c.dashed = k == 0;
            c
        })
        .collect()
}
