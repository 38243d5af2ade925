//! Loop health, for an experiment a user wrote: advice before a run (a gain at or beyond the
//! stability limit of the loop's delay, a Shack–Hartmann field of view close to the seeing, a star
//! too faint to close on, read noise under an unthresholded centre of gravity) and a verdict after it (a closed loop whose residual ends above the
//! turbulence it started from, or keeps growing through the exposure), each naming the point and
//! the seed, with the likely causes. Nothing here changes a result; it only says what a table
//! cannot.

use crate::control::LoopMode;
use crate::correct::dm::DmProjection;
use crate::experiment::spec::{CorrectorSpec, DEFAULT_STROKE_M, PointConfig, SensorKind};
use crate::experiment::{JobRecord, Plan, Point};

/// The integrator's stability limit for a loop delay of `delay_frames` frames (the slopes of
/// frame k correct from frame k + d): the characteristic polynomial `z^d − z^{d−1} + g` has its
/// roots inside the unit circle for `g < 2 sin(π / (2(2d − 1)))` — 2, 1 and 0.618 for 1, 2 and
/// 3 frames. The loop without delay (`d = 0`) has the one-frame loop's limit, 2.
pub fn stability_limit(delay_frames: usize) -> f64 {
    let d = delay_frames.max(1) as f64;
    2.0 * (std::f64::consts::PI / (2.0 * (2.0 * d - 1.0))).sin()
}

/// A Shack–Hartmann field of view within this factor of `λ/r0` (at the WFS wavelength) loses
/// the spots of the uncorrected frames off its detector.
pub const FIELD_OF_VIEW_MARGIN: f64 = 1.5;

/// Fewer photons than this per fully lit lenslet and frame leave the slopes mostly noise.
pub const FEW_PHOTONS: f64 = 10.0;

/// An unthresholded centre of gravity loses lock when the faintest valid lenslet's photons are
/// fewer than this many times the read noise summed over its pixels (`read_noise_e ×
/// detector_pixels`): its denominator then swings by tens of per cent and a few frames of
/// outliers throw the loop off the spots. On the paper's 40×40 loop (half-lit lenslets valid,
/// 6 × 6 pixels, 2 e⁻) magnitude 8.5 converges at a ratio of 5.9 and magnitude 9 diverges at 3.8;
/// a 4 e⁻ threshold brings magnitude 9 back to 94.1 % K Strehl.
pub const FEW_PHOTONS_PER_READ_NOISE: f64 = 5.0;

/// A binary spider narrower than this many pupil pixels, under a thresholded centre of gravity,
/// makes a calibrated MVM of a small push–pull stroke lose K Strehl (ext-dm-pupils: 1.2 px on the
/// VLT UT3 loses 2.5 points at 10 nm, 2.4 px nothing).
pub const THIN_SPIDER_PX: f64 = 2.0;
/// Push–pull strokes below this (m) linearise that centre of gravity where no loop runs
/// (ext-dm-pupils: 10 nm loses, 50 nm does not).
pub const SMALL_STROKE_M: f64 = 3e-8;

/// What in a point's configuration can keep its loop from converging, one sentence each.
pub fn causes(point: &Point) -> Vec<String> {
    let c: &PointConfig = &point.config;
    let r = &point.resolved;
    let mut out = Vec::new();
    let l = &c.loop_;
    if l.mode == LoopMode::Closed {
        let limit = stability_limit(l.delay_frames);
        if l.gain >= limit {
            out.push(format!(
                "loop.gain {} is at or above {limit:.3}, the integrator's stability limit with a \
                 {}-frame delay (2 / 1 / 0.618 for 1 / 2 / 3 frames)",
                l.gain, l.delay_frames
            ));
        }
    }
    if c.wfs.kind == SensorKind::Diffractive {
        let fov = c.wfs.detector_pixels as f64 * c.wfs.pixel_scale_lambda_over_d;
        let seeing = r.pitch_m / r.r0_wfs_m; // λ/r0 in units of λ/d
        if fov < FIELD_OF_VIEW_MARGIN * seeing {
            out.push(format!(
                "the Shack–Hartmann field of view, {fov:.2} λ/d (wfs.detector_pixels × \
                 wfs.pixel_scale_lambda_over_d), is within {FIELD_OF_VIEW_MARGIN}× of the seeing \
                 λ/r0 = {seeing:.2} λ/d at the WFS wavelength: the uncorrected spots fall off the \
                 detector; raise wfs.pixel_scale_lambda_over_d (e.g. 1.0) or wfs.detector_pixels"
            ));
        }
        if let Some(cause) = thin_spider_mvm(c, r.pixel_m) {
            out.push(cause);
        }
        if c.wfs.noise && r.photons_per_lenslet < FEW_PHOTONS {
            out.push(format!(
                "{:.2} photons per lenslet and frame (source.magnitude {}): the slopes are mostly \
                 noise",
                r.photons_per_lenslet, c.source.magnitude
            ));
        } else if let Some(cause) = unthresholded_read_noise(c, r.photons_per_lenslet) {
            out.push(cause);
        }
    }
    out
}

/// Read noise under a centre of gravity without a threshold, at a flux too low for it
/// ([`FEW_PHOTONS_PER_READ_NOISE`]).
fn unthresholded_read_noise(c: &PointConfig, photons_per_lenslet: f64) -> Option<String> {
    let w = &c.wfs;
    let faintest = photons_per_lenslet * w.min_illumination;
    let summed_read_noise = w.read_noise_e * w.detector_pixels as f64;
    let unthresholded = w.threshold_e == 0.0 && w.threshold_relative == 0.0;
    (w.noise && unthresholded && faintest < FEW_PHOTONS_PER_READ_NOISE * summed_read_noise).then(
        || {
            format!(
                "the faintest valid lenslet gets {faintest:.0} photons per frame against \
                 {summed_read_noise:.0} e⁻ of read noise over its pixels (source.magnitude {}, \
                 wfs.read_noise_e {}), and the centre of gravity has no threshold: set \
                 wfs.threshold_e (e.g. 2 × read noise) or a brighter source",
                c.source.magnitude, w.read_noise_e
            )
        },
    )
}

/// A calibrated MVM of a small stroke on thin binary spiders (pupil pixels of `pixel_m`) under a
/// thresholded centre of gravity (the diffractive SH's).
fn thin_spider_mvm(c: &PointConfig, pixel_m: f64) -> Option<String> {
    let CorrectorSpec::Dm {
        projection: DmProjection::CalibratedMvm,
        stroke_m,
        ..
    } = &c.corrector
    else {
        return None;
    };
    let stroke = stroke_m.unwrap_or(DEFAULT_STROKE_M);
    let width_m = c.telescope.pupil.binary_spider_width_m()?;
    let thresholded = c.wfs.threshold_relative > 0.0 || c.wfs.threshold_e > 0.0;
    (thresholded && stroke < SMALL_STROKE_M && width_m / pixel_m < THIN_SPIDER_PX).then(|| {
        format!(
            "corrector.stroke_m {stroke:e} calibrates the MVM on a binary pupil whose {width_m} m \
             spiders are {:.1} pixels wide, under a thresholded centre of gravity: the lenslets \
             they cut are linearised where no loop runs (ext-dm-pupils: the VLT UT3 loses 2.5 \
             K-Strehl points at 10 nm, OOPAO alike); corrector.stroke_m = 5e-8 keeps them there, \
             as do the grey pupil (supersample > 1) and no threshold",
            width_m / pixel_m
        )
    })
}

/// Advice printed before a plan runs: each point's causes, once per distinct message.
pub fn advice(plan: &Plan) -> Vec<String> {
    let mut seen: Vec<(String, Vec<String>)> = Vec::new();
    for p in &plan.points {
        for cause in causes(p) {
            match seen.iter_mut().find(|(c, _)| *c == cause) {
                Some((_, labels)) => labels.push(p.label()),
                None => seen.push((cause, vec![p.label()])),
            }
        }
    }
    seen.into_iter()
        .map(|(cause, labels)| {
            let which = if labels.len() == plan.points.len() && labels.len() > 1 {
                "every point".to_string()
            } else {
                labels.join(", ")
            };
            format!("{}: {which}: {cause}", plan.name)
        })
        .collect()
}

/// How a closed loop ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Health {
    /// Converged (or an open loop or a loop without a corrector, which have nothing to
    /// converge).
    Converged,
    /// The exposure's mean residual is above the turbulence of the uncorrected first frames.
    Diverged {
        residual_nm: f64,
        turbulence_nm: f64,
    },
    /// The residual of the exposure's last quarter is more than 1.5× that of its first, times
    /// the turbulence's own change between them (`turbulence_ratio`).
    Growing {
        first_nm: f64,
        last_nm: f64,
        turbulence_ratio: f64,
    },
}

impl Health {
    /// The word of the tables and warnings: `converged`, `diverged` or `growing`.
    pub fn word(&self) -> &'static str {
        match self {
            Health::Converged => "converged",
            Health::Diverged { .. } => "diverged",
            Health::Growing { .. } => "growing",
        }
    }
}

/// A quarter of the exposure whose residual has grown by this factor (times the turbulence's own
/// growth over the same frames, where it grew) is still diverging.
pub const GROWTH: f64 = 1.5;

/// The health of one closed-loop run from its residual series (every frame, nm): the frames
/// before the delay lets the first measurement act see the whole turbulence.
pub fn health(r: &JobRecord) -> Health {
    let l = &r.config.loop_;
    let series = &r.output.residual_rms_nm;
    // Without a corrector (the budget's fitting run) the residual is the turbulence itself.
    let uncorrected = matches!(r.config.corrector, CorrectorSpec::None);
    if l.mode != LoopMode::Closed || uncorrected || series.len() <= l.warmup_frames {
        return Health::Converged;
    }
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len().max(1) as f64;
    let exposure = &series[l.warmup_frames..];
    let residual_nm = mean(exposure);
    if l.delay_frames > 0 {
        let turbulence_nm = mean(&series[..l.delay_frames.min(series.len())]);
        // A NaN residual (a loop that overflowed) counts as diverged too.
        if residual_nm > turbulence_nm || residual_nm.is_nan() {
            return Health::Diverged {
                residual_nm,
                turbulence_nm,
            };
        }
    }
    let q = (exposure.len() / 4).max(1);
    let quarters = |s: &[f64]| (mean(&s[..q]), mean(&s[s.len() - q..]));
    let (first_nm, last_nm) = quarters(exposure);
    // A fast wind carries stronger and weaker turbulence across the pupil within one exposure:
    // the residual is judged against the turbulence of the same frames (records that predate the
    // turbulence series are judged alone).
    let turbulence = &r.output.turbulence_rms_nm;
    let turbulence_ratio = if turbulence.len() == series.len() {
        let (a, b) = quarters(&turbulence[l.warmup_frames..]);
        if a > 0.0 { b / a } else { 1.0 }
    } else {
        1.0
    };
    // Weaker turbulence does not make the test stricter: the residual's fitting and noise floor
    // do not follow the turbulence's rms, which its low orders dominate.
    if last_nm > GROWTH * turbulence_ratio.max(1.0) * first_nm {
        return Health::Growing {
            first_nm,
            last_nm,
            turbulence_ratio,
        };
    }
    Health::Converged
}

/// One warning per closed-loop run that did not converge, naming the point, the seed, what was
/// seen and the likely causes.
pub fn verdicts(plan: &Plan, records: &[JobRecord]) -> Vec<String> {
    let mut out = Vec::new();
    for r in records {
        let seen = match health(r) {
            Health::Converged => continue,
            Health::Diverged {
                residual_nm,
                turbulence_nm,
            } => format!(
                "the closed loop diverged: residual {residual_nm:.0} nm rms over the exposure \
                 against {turbulence_nm:.0} nm of turbulence before the first correction"
            ),
            Health::Growing {
                first_nm,
                last_nm,
                turbulence_ratio,
            } => format!(
                "the closed loop is still diverging: residual {first_nm:.0} nm rms over the \
                 exposure's first quarter, {last_nm:.0} nm over its last (the turbulence × \
                 {turbulence_ratio:.2})"
            ),
        };
        let causes = plan.points.get(r.point).map(causes).unwrap_or_default();
        let why = if causes.is_empty() {
            "no configuration cause found; try a lower loop.gain, the gerchberg extension or a \
             waffle filter"
                .to_string()
        } else {
            causes.join("; ")
        };
        out.push(format!(
            "{}: '{}' seed {}: {seen}. Likely: {why}. Its K Strehl ({:.4}) is not a converged \
             result.",
            plan.name, r.label, r.seed, r.output.long_strehl
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn causes_of(body: &str) -> Vec<String> {
        let text = format!("name = \"h\"\nseeds = 1\n{body}\n");
        let plan = Plan::from_toml(&text, "h.toml", false, None).expect("plan");
        causes(&plan.points[0])
    }

    #[test]
    fn read_noise_without_a_threshold_is_a_cause_at_magnitude_9_only() {
        let read_noise = |c: &[String]| c.iter().any(|s| s.contains("no threshold"));
        assert!(read_noise(&causes_of("[source]\nmagnitude = 9.0")));
        assert!(!read_noise(&causes_of("[source]\nmagnitude = 8.5")));
        assert!(!read_noise(&causes_of(
            "[source]\nmagnitude = 9.0\n[wfs]\nthreshold_e = 4.0"
        )));
        assert!(!read_noise(&causes_of(
            "[source]\nmagnitude = 9.0\n[wfs]\nread_noise_e = 0.0"
        )));
    }

    #[test]
    fn stability_limits_of_the_delays() {
        for (d, limit) in [(0, 2.0), (1, 2.0), (2, 1.0), (3, 0.618_034)] {
            assert!((stability_limit(d) - limit).abs() < 1e-6, "{d}");
        }
    }
}
