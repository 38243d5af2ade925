//! Frozen-flow multi-layer atmosphere: one von Kármán screen per layer with fractional r0, each
//! translated by `v·T` per frame with bicubic sub-pixel interpolation. Screens are sized so the
//! longest run never wraps around (no re-used turbulence). On-axis guide star: layers add.

use super::screen::{PhaseScreen, SpatialBand};
use crate::param::ParamError;
use ndarray::Array2;
use rand::Rng;
use std::f64::consts::PI;

/// One turbulent layer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LayerSpec {
    /// Fraction of the turbulence (`r0_l = r0·fraction^{−3/5}`).
    pub fraction: f64,
    /// Height above the telescope, m.
    pub altitude_m: f64,
    /// Wind speed, m/s (frozen flow).
    pub wind_speed_m_per_s: f64,
    /// Direction the layer moves towards, degrees from +x towards +y.
    pub wind_direction_deg: f64,
    /// A step in the layer's wind mid-run (non-stationary turbulence; none by default).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub wind_change: Option<WindChange>,
}

/// The wind a layer takes from `at_s` seconds after the run's first frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct WindChange {
    /// When the wind changes, s from frame 0 (warm-up included).
    pub at_s: f64,
    /// The new wind speed, m/s.
    pub wind_speed_m_per_s: f64,
    /// The new direction, degrees from +x towards +y.
    pub wind_direction_deg: f64,
}

impl LayerSpec {
    /// The wind velocity before any change, m/s.
    pub fn velocity_m_per_s(&self) -> (f64, f64) {
        polar(self.wind_speed_m_per_s, self.wind_direction_deg)
    }
}

impl WindChange {
    /// The wind velocity after the change, m/s.
    pub fn velocity_m_per_s(&self) -> (f64, f64) {
        polar(self.wind_speed_m_per_s, self.wind_direction_deg)
    }
}

/// `(v cos θ, v sin θ)` for a speed and a direction in degrees.
fn polar(speed: f64, direction_deg: f64) -> (f64, f64) {
    let t = direction_deg.to_radians();
    (speed * t.cos(), speed * t.sin())
}

/// Turbulence statistics shared by all layers.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AtmosphereSpec {
    /// Fried parameter at `r0_wavelength_m`, metres.
    pub r0_m: f64,
    /// Wavelength `r0_m` is given at, m (r0 scales as λ^{6/5}).
    pub r0_wavelength_m: f64,
    /// Von Kármán outer scale `L0`, m.
    pub outer_scale_m: f64,
    /// The layers; their fractions sum to 1.
    pub layers: Vec<LayerSpec>,
    /// Add Johansson–Gavel sub-harmonics to each screen.
    pub subharmonics: bool,
    /// The part of the spectrum kept (error-budget switch; default `"full"`).
    #[cfg_attr(
        feature = "serde",
        serde(skip_serializing_if = "TurbulenceBand::is_full")
    )]
    pub band: TurbulenceBand,
    /// Multiplies every layer's wind speed (error-budget switch: 0 freezes the turbulence at the
    /// moving run's first frame, on the same screens; default 1).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "is_one"))]
    pub wind_scale: f64,
    /// Share of the turbulence that boils instead of flowing (0 to 1; default 0): below twice the
    /// lenslets' Nyquist frequency every frozen layer keeps `1 − β` of its power and a static
    /// screen of power `β` evolves as a first-order autoregression per Fourier mode
    /// (fourier-control.md §6 E3); above, the layers keep all of it (fitting-error scales).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "is_zero"))]
    pub boiling_fraction: f64,
    /// Correlation time of the boiling part, s: each mode keeps `a = exp(−T/τ)` of its value per
    /// frame (default 0.2 s: `a` = 0.995 at 1 kHz, fourier-control.md §3).
    #[cfg_attr(
        feature = "serde",
        serde(skip_serializing_if = "is_default_boiling_time")
    )]
    pub boiling_time_s: f64,
}

/// The default correlation time of the boiling part, s.
pub const DEFAULT_BOILING_TIME_S: f64 = 0.2;

#[cfg(feature = "serde")]
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[cfg(feature = "serde")]
fn is_default_boiling_time(v: &f64) -> bool {
    *v == DEFAULT_BOILING_TIME_S
}

#[cfg(feature = "serde")]
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

/// Which spatial frequencies of the turbulence a run keeps, relative to the square band
/// `|fx|, |fy| < 1/(2d)` a corrector of the lenslet pitch `d` can represent. The screens are drawn
/// from the same random numbers whatever the choice, so `controllable + uncontrollable = full`
/// frame by frame (common random numbers across the error budget's runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum TurbulenceBand {
    #[default]
    /// Every spatial frequency (the default).
    Full,
    /// Inside the band: no fitting error and no aliasing (sub-harmonics included).
    Controllable,
    /// Outside the band: the fitting error alone.
    Uncontrollable,
}

impl TurbulenceBand {
    /// Whether this is the full spectrum (the default, left out of serialised files).
    pub fn is_full(&self) -> bool {
        *self == TurbulenceBand::Full
    }

    /// The band for a corrector of pitch `pitch_m` (cutoff `1/(2d)`).
    pub fn at(self, pitch_m: f64) -> SpatialBand {
        let fc = 0.5 / pitch_m;
        match self {
            TurbulenceBand::Full => SpatialBand::Full,
            TurbulenceBand::Controllable => SpatialBand::Below(fc),
            TurbulenceBand::Uncontrollable => SpatialBand::Above(fc),
        }
    }
}

impl Default for AtmosphereSpec {
    /// The paper's (OOMAO tutorial) atmosphere: r0 = 15 cm at 550 nm, L0 = 30 m, three layers.
    fn default() -> Self {
        let layer = |fraction, altitude_m, wind_speed_m_per_s, wind_direction_deg| LayerSpec {
            fraction,
            altitude_m,
            wind_speed_m_per_s,
            wind_direction_deg,
            wind_change: None,
        };
        Self {
            r0_m: 0.15,
            r0_wavelength_m: 0.55e-6,
            outer_scale_m: 30.0,
            layers: vec![
                layer(0.7, 0.0, 5.0, 0.0),
                layer(0.25, 4000.0, 10.0, 45.0),
                layer(0.05, 10000.0, 20.0, 180.0),
            ],
            subharmonics: true,
            band: TurbulenceBand::Full,
            wind_scale: 1.0,
            boiling_fraction: 0.0,
            boiling_time_s: DEFAULT_BOILING_TIME_S,
        }
    }
}

impl AtmosphereSpec {
    /// Checks the statistics and every layer. Comparisons are written `!(x > 0)` so NaN fails.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |field, message| Err(ParamError { field, message });
        if !(self.r0_m > 0.0 && self.r0_m.is_finite()) {
            return err("r0_m", format!("must be > 0, got {}", self.r0_m));
        }
        if !(self.outer_scale_m > 0.0) {
            return err(
                "outer_scale_m",
                format!("must be > 0, got {}", self.outer_scale_m),
            );
        }
        if !(self.r0_wavelength_m > 0.0 && self.r0_wavelength_m.is_finite()) {
            return err(
                "r0_wavelength_m",
                format!("must be > 0, got {}", self.r0_wavelength_m),
            );
        }
        if !(self.wind_scale >= 0.0 && self.wind_scale.is_finite()) {
            return err(
                "wind_scale",
                format!("must be ≥ 0 and finite, got {}", self.wind_scale),
            );
        }
        if !(0.0..=1.0).contains(&self.boiling_fraction) {
            return err(
                "boiling_fraction",
                format!("must be in [0, 1], got {}", self.boiling_fraction),
            );
        }
        if !(self.boiling_time_s > 0.0 && self.boiling_time_s.is_finite()) {
            return err(
                "boiling_time_s",
                format!("must be > 0, got {}", self.boiling_time_s),
            );
        }
        if self.layers.is_empty() {
            return err("layers", "need at least one layer".into());
        }
        for l in &self.layers {
            let finite = [
                l.fraction,
                l.altitude_m,
                l.wind_speed_m_per_s,
                l.wind_direction_deg,
            ]
            .iter()
            .all(|v| v.is_finite());
            if !(l.fraction > 0.0) || !(l.wind_speed_m_per_s >= 0.0) || !finite {
                return err(
                    "layers",
                    format!(
                        "fractions must be > 0, wind speeds ≥ 0 and every value finite, got {l:?}"
                    ),
                );
            }
            if let Some(c) = l.wind_change {
                let ok = c.at_s >= 0.0
                    && c.at_s.is_finite()
                    && c.wind_speed_m_per_s >= 0.0
                    && c.wind_speed_m_per_s.is_finite()
                    && c.wind_direction_deg.is_finite();
                if !ok {
                    return err(
                        "layers.wind_change",
                        format!("needs at_s ≥ 0, a wind speed ≥ 0, finite values; got {c:?}"),
                    );
                }
            }
        }
        Ok(())
    }

    /// Fried parameter at `wavelength_m` (`r0 ∝ λ^{6/5}`).
    pub fn r0_at(&self, wavelength_m: f64) -> f64 {
        super::psd::r0_at_wavelength(self.r0_m, self.r0_wavelength_m, wavelength_m)
    }
}

struct Layer {
    screen: PhaseScreen,
    /// Window origin at step 0, pixels.
    x0_px: f64,
    y0_px: f64,
    /// The window's motion, pixels per frame.
    path: Path,
}

/// A layer's displacement over the screen: velocity `v1` until time `change`, then `v2` (pixels
/// per time unit: a frame for the motion, a second for sizing the screen).
#[derive(Clone, Copy)]
struct Path {
    v1: (f64, f64),
    v2: (f64, f64),
    change: f64,
}

impl Path {
    /// The path of `layer` in pixels per `unit_s` seconds, every velocity times `scale`.
    fn of(layer: &LayerSpec, dx_m: f64, unit_s: f64, scale: f64) -> Self {
        let px = |(vx, vy): (f64, f64)| (vx / dx_m * unit_s * scale, vy / dx_m * unit_s * scale);
        let v1 = px(layer.velocity_m_per_s());
        match layer.wind_change {
            Some(c) => Self {
                v1,
                v2: px(c.velocity_m_per_s()),
                change: c.at_s / unit_s,
            },
            None => Self {
                v1,
                v2: v1,
                change: f64::INFINITY,
            },
        }
    }

    /// Displacement after time `t`, pixels: `v1·min(t, t_c) + v2·max(t − t_c, 0)`.
    fn at(&self, t: f64) -> (f64, f64) {
        let (a, b) = (t.min(self.change), (t - self.change).max(0.0));
        (self.v1.0 * a + self.v2.0 * b, self.v1.1 * a + self.v2.1 * b)
    }

    /// The smallest and largest displacement per axis over `0..=t_end` (piecewise linear: the
    /// extremes are at the ends or at the change).
    fn extent(&self, t_end: f64) -> [(f64, f64); 2] {
        let knots = [0.0, self.change.min(t_end), t_end].map(|t| self.at(t));
        let range = |f: fn(&(f64, f64)) -> f64| {
            knots
                .iter()
                .map(f)
                .fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        [range(|d| d.0), range(|d| d.1)]
    }
}

/// A frozen-flow atmosphere over an `n_px × n_px` pupil grid of pitch `dx_m`, with an optional
/// boiling part.
pub struct FrozenFlow {
    layers: Vec<Layer>,
    boiling: Option<super::boiling::Boiling>,
    n_px: usize,
    /// Metres of OPD per radian of screen phase, `λ_r0/2π`.
    opd_per_rad: f64,
    tmp: Vec<f64>,
}

impl FrozenFlow {
    /// Draws the screens for a run of `steps` frames of `frame_s` seconds; `pitch_m` (the lenslet
    /// pitch) places the band edge of [`AtmosphereSpec::band`]. The screens are sized and placed
    /// for the winds times `max(wind_scale, 1)`, so a `wind_scale` below 1 changes neither the
    /// draws nor frame 0 and one above never wraps a screen. The boiling part draws after every
    /// frozen screen, from a seed taken last: the frozen screens do not depend on it.
    pub fn new(
        spec: &AtmosphereSpec,
        n_px: usize,
        dx_m: f64,
        frame_s: f64,
        steps: usize,
        pitch_m: f64,
        rng: &mut impl Rng,
    ) -> Self {
        let t_total = frame_s * steps as f64;
        let beta = spec.boiling_fraction;
        // the boiling part takes β of the power below its band edge; the layers keep the rest
        let frozen_share =
            (beta > 0.0).then(|| (super::boiling::band_edge_per_m(pitch_m), 1.0 - beta));
        let layers = spec
            .layers
            .iter()
            .map(|l| {
                let sized = Path::of(l, dx_m, 1.0, spec.wind_scale.max(1.0));
                let [(x_lo, x_hi), (y_lo, y_hi)] = sized.extent(t_total);
                let travel = ((x_hi - x_lo).max(y_hi - y_lo)).ceil() as usize;
                let n = screen_size(n_px + travel + 8).max(2 * n_px);
                let r0_l = spec.r0_m * l.fraction.powf(-3.0 / 5.0);
                let screen = PhaseScreen::von_karman_weighted(
                    n,
                    dx_m,
                    r0_l,
                    spec.outer_scale_m,
                    spec.subharmonics,
                    spec.band.at(pitch_m),
                    frozen_share,
                    rng,
                );
                // φ(x, t) = φ₀(x − v t): the window moves against the wind over the screen.
                Layer {
                    screen,
                    x0_px: 3.0 + x_hi,
                    y0_px: 3.0 + y_hi,
                    path: Path::of(l, dx_m, frame_s, spec.wind_scale),
                }
            })
            .collect();
        let boiling = (beta > 0.0).then(|| {
            super::boiling::Boiling::new(spec, n_px, dx_m, frame_s, pitch_m, rng.random())
        });
        Self {
            layers,
            boiling,
            n_px,
            opd_per_rad: spec.r0_wavelength_m / (2.0 * PI),
            tmp: Vec::new(),
        }
    }

    /// Turbulent OPD (metres) on the pupil grid at frame `step` (overwrites `out`).
    pub fn opd_m(&mut self, step: usize, out: &mut Array2<f64>) {
        assert_eq!(out.dim(), (self.n_px, self.n_px));
        out.fill(0.0);
        for l in &self.layers {
            let (dx, dy) = l.path.at(step as f64);
            l.screen.add_window(
                l.x0_px - dx,
                l.y0_px - dy,
                self.opd_per_rad,
                out,
                &mut self.tmp,
            );
        }
        if let Some(b) = &mut self.boiling {
            b.add_opd_m(step, self.opd_per_rad, out);
        }
    }
}

/// Smallest `2^a·3^b ≥ n` (fast FFT sizes).
pub fn screen_size(n: usize) -> usize {
    let mut best = usize::MAX;
    let mut p3 = 1;
    while p3 < 2 * n {
        let mut v = p3;
        while v < n {
            v *= 2;
        }
        best = best.min(v);
        p3 *= 3;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A layer that turns back at `t_c` retraces its path: frame `t_c + k` equals `t_c − k`.
    #[test]
    fn a_wind_change_turns_the_layer_at_its_time() {
        let (n, dx, frame_s) = (16, 0.05, 1e-3);
        let spec = AtmosphereSpec {
            layers: vec![LayerSpec {
                fraction: 1.0,
                altitude_m: 0.0,
                wind_speed_m_per_s: 10.0,
                wind_direction_deg: 30.0,
                wind_change: Some(WindChange {
                    at_s: 0.02,
                    wind_speed_m_per_s: 10.0,
                    wind_direction_deg: 210.0,
                }),
            }],
            ..AtmosphereSpec::default()
        };
        let mut rng = crate::random::SimRng::seed_from_u64(1);
        let mut flow = FrozenFlow::new(&spec, n, dx, frame_s, 40, 0.2, &mut rng);
        let frame = |flow: &mut FrozenFlow, t| {
            let mut o = Array2::zeros((n, n));
            flow.opd_m(t, &mut o);
            o
        };
        let scale = frame(&mut flow, 0).mapv(f64::abs).sum();
        for k in [3, 7, 15] {
            let d = &frame(&mut flow, 20 + k) - &frame(&mut flow, 20 - k);
            assert!(d.mapv(f64::abs).sum() < 1e-9 * scale, "k = {k}");
        }
        let moved = &frame(&mut flow, 5) - &frame(&mut flow, 0);
        assert!(moved.mapv(f64::abs).sum() > 1e-3 * scale);
    }
}
