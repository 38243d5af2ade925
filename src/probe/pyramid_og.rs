//! `experiments/ext-pyramid-og.toml` (issue 35, item 4): the pyramid's optical gains. Around
//! residual phases — von Kármán outside the control band (the fitting error) plus, for some, an
//! in-band part — the transfer function is measured by push–pull pokes and divided by its
//! flat-wavefront value, `OG(ν) = |TF_sky(ν)| / |TF_calib(ν)|`; beside it the convolutive
//! prediction from the modulation camera, `W_sky/W_calib` (reference `pyramid.md` §4).

use super::{ProbeResult, circle_pyramid, field_error, parse_file, require_field, scaled_to_rms};
use crate::atmosphere::PhaseScreen;
use crate::atmosphere::screen::SpatialBand;
use crate::optics::aperture::circular_pupil;
use crate::random::stream_rng;
use crate::results::Stat;
use crate::wfs::pyramid::{convolutive_w, measure_transfer};

use ndarray::{Array2, s};
use rayon::prelude::*;
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OgSpec {
    name: String,
    #[allow(dead_code)]
    description: String,
    n_lenslets: usize,
    pixels_per_lenslet: usize,
    modulation_lambda_over_d: f64,
    amplitude_rad: f64,
    interior: f64,
    screens: u64,
    /// Outer scale of the residual screens, pupil diameters.
    outer_scale_diameters: f64,
    /// `[ν_x, ν_y]`, cycles per pupil.
    frequencies: Vec<[f64; 2]>,
    #[serde(rename = "residual")]
    residuals: Vec<Residual>,
    /// Residuals of the closed loop itself: these cases of `ext-pyramid-og-loop` at
    /// `closed_loop_gain`, its seed 0, at `closed_loop_frames` (loop steps).
    #[serde(default)]
    closed_loop_cases: Vec<String>,
    #[serde(default)]
    closed_loop_gain: f64,
    #[serde(default)]
    closed_loop_frames: Vec<usize>,
    #[serde(default)]
    quick: OgQuick,
}

/// How the rows around the closed loop's residuals are labelled (their label's start).
pub const CLOSED_LOOP_LABEL: &str = "closed loop";

/// The loop whose residuals the closed-loop rows measure around.
const CLOSED_LOOP: (&str, &str) = crate::experiment_file!("ext-pyramid-og-loop");

/// One working residual: the fitting error's rms and an in-band part's, radians over the pupil.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Residual {
    fit_rad: f64,
    #[serde(default)]
    in_band_rad: f64,
    #[serde(default)]
    in_band_spectrum: InBand,
}

/// The in-band part's spectrum: the turbulence's own (dominated by its lowest orders, tip and tilt
/// above all) or white in `|f| < nL/2` per pupil (a noise-like loop residual).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum InBand {
    #[default]
    VonKarman,
    White,
}

impl Residual {
    fn label(&self) -> String {
        match (self.in_band_rad > 0.0, self.in_band_spectrum) {
            (false, _) => format!("{} fit", self.fit_rad),
            (true, InBand::VonKarman) => {
                format!("{} fit + {} in-band", self.fit_rad, self.in_band_rad)
            }
            (true, InBand::White) => {
                format!("{} fit + {} white in-band", self.fit_rad, self.in_band_rad)
            }
        }
    }

    fn sigma_rad(&self) -> f64 {
        self.fit_rad.hypot(self.in_band_rad)
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct OgQuick {
    n_lenslets: Option<usize>,
    pixels_per_lenslet: Option<usize>,
    screens: Option<u64>,
}

fn parse(text: &str, file: &str, quick: bool) -> anyhow::Result<(OgSpec, Vec<String>)> {
    let mut s: OgSpec = parse_file(text, file)?;
    let mut notes = Vec::new();
    if quick {
        let q = s.quick.clone();
        s.n_lenslets = q.n_lenslets.unwrap_or(s.n_lenslets);
        s.pixels_per_lenslet = q.pixels_per_lenslet.unwrap_or(s.pixels_per_lenslet);
        s.screens = q.screens.unwrap_or(s.screens);
        let nyquist = s.n_lenslets as f64 / 2.0;
        s.frequencies.retain(|f| f[0] < nyquist && f[1] < nyquist);
        s.closed_loop_cases.clear();
        notes.push(format!(
            "--quick: {0}×{0} subapertures, p {1}, {2} screens, frequencies below {nyquist} cycles per pupil, no closed-loop residuals",
            s.n_lenslets, s.pixels_per_lenslet, s.screens
        ));
    }
    require_field(
        s.amplitude_rad > 0.0 && s.amplitude_rad <= 0.5,
        file,
        "amplitude_rad",
        s.amplitude_rad,
        "must be in (0, 0.5] radians",
    )?;
    require_field(
        s.screens > 0,
        file,
        "screens",
        s.screens,
        "must be at least 1",
    )?;
    if let Some(r) = s
        .residuals
        .iter()
        .find(|r| !(r.fit_rad >= 0.0 && r.in_band_rad >= 0.0 && r.sigma_rad() <= 3.0))
    {
        return Err(field_error(
            file,
            "residual",
            format!(
                "{{ fit_rad = {}, in_band_rad = {} }}",
                r.fit_rad, r.in_band_rad
            ),
            "each part must be ≥ 0 and the total at most 3 rad",
        ));
    }
    let nyquist = s.n_lenslets as f64 / 2.0;
    if let Some(f) = s
        .frequencies
        .iter()
        .find(|f| !(f[0] > 0.0 && f[0] < nyquist && f[1] >= 0.0 && f[1] < nyquist))
    {
        return Err(field_error(
            file,
            "frequencies",
            format!("[{}, {}]", f[0], f[1]),
            &format!("need 0 < ν_x < {nyquist} and 0 ≤ ν_y < {nyquist} cycles per pupil"),
        ));
    }
    Ok((s, notes))
}

/// Screen `k` of a residual: the fitting part (outside `|f_x|, |f_y| < nL/2` per pupil) and the
/// in-band part (of the same von Kármán draw, or white in `|f| < nL/2`), each scaled to its rms
/// over the pupil.
fn residual_phase(s: &OgSpec, r: &Residual, k: u64, lit: &[(usize, usize)]) -> Array2<f64> {
    let n = s.n_lenslets * s.pixels_per_lenslet;
    let fc = s.n_lenslets as f64 / 2.0;
    let part = |band: Option<SpatialBand>, rms: f64| -> Array2<f64> {
        if rms == 0.0 {
            return Array2::zeros((n, n));
        }
        let mut rng = stream_rng(&s.name, "residual", k);
        let (side, dx) = (2 * n, 1.0 / n as f64);
        let screen = match band {
            Some(b) => PhaseScreen::von_karman_band(
                side,
                dx,
                1.0,
                s.outer_scale_diameters,
                false,
                b,
                &mut rng,
            ),
            None => {
                PhaseScreen::from_radial_psd(side, dx, &|f| f64::from(u8::from(f < fc)), &mut rng)
            }
        };
        scaled_to_rms(screen.phase_rad.slice(s![..n, ..n]).to_owned(), lit, rms)
    };
    let in_band = match r.in_band_spectrum {
        InBand::VonKarman => Some(SpatialBand::Below(fc)),
        InBand::White => None,
    };
    part(Some(SpatialBand::Above(fc)), r.fit_rad) + part(in_band, r.in_band_rad)
}

/// A residual's label, its rms over the pupil (rad) and its screens.
type ResidualSet = (String, f64, Vec<Array2<f64>>);

/// The closed loop's residuals: for each of `closed_loop_cases`, its point at `closed_loop_gain`
/// in `ext-pyramid-og-loop`, seed 0, at `closed_loop_frames` (label, rms over the pupil, screens).
fn closed_loop_sets(s: &OgSpec, lit: &[(usize, usize)]) -> anyhow::Result<Vec<ResidualSet>> {
    if s.closed_loop_cases.is_empty() {
        return Ok(Vec::new());
    }
    let plan = crate::experiment::Plan::from_toml(CLOSED_LOOP.1, CLOSED_LOOP.0, false, None)
        .map_err(|e| crate::pipeline::input_error(e.to_string()))?;
    s.closed_loop_cases
        .par_iter()
        .map(|case| {
            let point = plan
                .points
                .iter()
                .position(|p| {
                    p.case == *case && (p.config.loop_.gain - s.closed_loop_gain).abs() < 1e-9
                })
                .ok_or_else(|| {
                    field_error(
                        "ext-pyramid-og.toml",
                        "closed_loop_cases",
                        format!("\"{case}\""),
                        &format!(
                            "{} has no such case at gain {}",
                            CLOSED_LOOP.0, s.closed_loop_gain
                        ),
                    )
                })?;
            let screens =
                crate::experiment::residuals::residuals_at(&plan, point, 0, &s.closed_loop_frames)?;
            let var = screens
                .iter()
                .map(|phi| {
                    let np = lit.len() as f64;
                    let mean = lit.iter().map(|&ij| phi[ij]).sum::<f64>() / np;
                    lit.iter().map(|&ij| (phi[ij] - mean).powi(2)).sum::<f64>() / np
                })
                .sum::<f64>()
                / screens.len().max(1) as f64;
            let label = format!(
                "{CLOSED_LOOP_LABEL}: magnitude {}, g {}",
                plan.points[point].config.source.magnitude, s.closed_loop_gain
            );
            Ok((label, var.sqrt(), screens))
        })
        .collect()
}

/// Runs the probe.
pub fn run(text: &str, file: &str, quick: bool) -> anyhow::Result<ProbeResult> {
    let (s, notes) = parse(text, file, quick)?;
    let n = s.n_lenslets * s.pixels_per_lenslet;
    let pyr = circle_pyramid(
        s.n_lenslets,
        s.pixels_per_lenslet,
        s.modulation_lambda_over_d,
        file,
    )?;
    // The pupil's lit pixels, where each residual part is scaled to its rms.
    let lit: Vec<(usize, usize)> = circular_pupil(n, 0.0)
        .indexed_iter()
        .filter(|(_, t)| **t > 0.0)
        .map(|(ij, _)| ij)
        .collect();
    let nus: Vec<(f64, f64)> = s.frequencies.iter().map(|f| (f[0], f[1])).collect();
    // Screens per residual (label, rms, screens), and the calibration (flat) response.
    let mut sets: Vec<ResidualSet> = s
        .residuals
        .iter()
        .map(|r| {
            let screens = (0..s.screens)
                .map(|k| residual_phase(&s, r, k, &lit))
                .collect();
            (r.label(), r.sigma_rad(), screens)
        })
        .collect();
    sets.extend(closed_loop_sets(&s, &lit)?);
    let screens: Vec<&Vec<Array2<f64>>> = sets.iter().map(|set| &set.2).collect();
    let tf = |base: Option<&Array2<f64>>, nu| {
        let mut p = pyr.clone();
        measure_transfer(&mut p, base, nu, s.amplitude_rad, s.interior)
            .0
            .norm()
    };
    let flat: Vec<f64> = nus.par_iter().map(|&nu| tf(None, nu)).collect();
    let n_nu = nus.len();
    let jobs: Vec<(usize, usize, usize)> = (0..sets.len())
        .flat_map(|l| (0..screens[l].len()).flat_map(move |k| (0..n_nu).map(move |i| (l, k, i))))
        .collect();
    let sky: Vec<f64> = jobs
        .par_iter()
        .map(|&(l, k, i)| tf(Some(&screens[l][k]), nus[i]))
        .collect();
    // The modulation camera: flat, and each residual's mean over its screens.
    let camera = |phase: &Array2<f64>| pyr.clone().modulation_camera(phase);
    let omega_flat = camera(&Array2::zeros((n, n)));
    let omega_sky: Vec<Array2<f64>> = screens
        .par_iter()
        .map(|list| {
            let sum = list
                .iter()
                .map(camera)
                .fold(Array2::zeros(omega_flat.dim()), |a, b| a + b);
            sum / list.len() as f64
        })
        .collect();
    let (apex, px) = pyr.apex_px();
    let w = |omega: &Array2<f64>, nu| convolutive_w(omega, apex, px, nu).abs();
    let mut r = ProbeResult::new(&s.name);
    r.notes = notes;
    // The recording: the modulation camera, flat and around each residual (mean of its screens).
    let title = |what: &str| format!("modulation camera, {what}: log10 [peak]");
    r.map(
        "modulation_camera/flat",
        &title("flat wavefront"),
        super::log10_of_peak(&omega_flat, 5.0),
    );
    for ((label, sigma, _), omega) in sets.iter().zip(&omega_sky) {
        r.map(
            &format!("modulation_camera/{}", super::slug(label)),
            &title(&format!("{label} (σ {sigma:.2} rad)")),
            super::log10_of_peak(omega, 5.0),
        );
    }
    let (mut label, mut sigma, mut nx, mut ny) = (vec![], vec![], vec![], vec![]);
    let (mut og, mut og_sd, mut conv) = (vec![], vec![], vec![]);
    for (l, (res_label, res_sigma, _)) in sets.iter().enumerate() {
        for (i, &nu) in nus.iter().enumerate() {
            let v: Vec<f64> = jobs
                .iter()
                .zip(&sky)
                .filter(|((jl, _, ji), _)| *jl == l && *ji == i)
                .map(|(_, t)| t / flat[i])
                .collect();
            let st = Stat::of(&v);
            let (mean, sd) = (st.mean, st.std);
            let predicted = w(&omega_sky[l], nu) / w(&omega_flat, nu);
            let key = format!("{res_label} | {}, {}", nu.0, nu.1);
            // The closed loop's residuals come out of a loop that rounding moves (its trajectory
            // after tens of frames): 1 % for those rows, 0.1 % for the synthetic screens.
            let tolerance = if res_label.starts_with(CLOSED_LOOP_LABEL) {
                1e-2
            } else {
                1e-3
            };
            r.check(&key, "og_measured", mean, (tolerance * mean).max(1e-4));
            r.check(
                &key,
                "og_convolutive",
                predicted,
                (tolerance * predicted).max(1e-4),
            );
            label.push(res_label.clone());
            sigma.push(*res_sigma);
            nx.push(nu.0);
            ny.push(nu.1);
            og.push(mean);
            og_sd.push(sd);
            conv.push(predicted);
        }
    }
    r.text("residual", label);
    r.number("sigma_rad", sigma.clone());
    r.number("marechal", sigma.iter().map(|s| (-s * s).exp()).collect());
    r.number("nu_x", nx);
    r.number("nu_y", ny);
    r.number("og_measured", og);
    r.number("og_measured_std", og_sd);
    r.number("og_convolutive", conv);
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/ext-pyramid-og.toml"
    ));

    #[test]
    fn optical_gains_fall_with_the_residual_and_the_model_follows() {
        let r = run(FILE, "ext-pyramid-og.toml", true).unwrap();
        let (og, conv, sigma) = (
            r.numbers("og_measured").unwrap(),
            r.numbers("og_convolutive").unwrap(),
            r.numbers("sigma_rad").unwrap(),
        );
        for i in 0..r.len() {
            assert!(og[i] > 0.2 && og[i] < 1.05, "row {i}: {}", og[i]);
            assert!(
                (conv[i] / og[i] - 1.0).abs() < 0.1,
                "row {i}: {} vs {}",
                conv[i],
                og[i]
            );
        }
        // The largest residual has the smallest gain at the first frequency.
        let (x, y) = (r.numbers("nu_x").unwrap(), r.numbers("nu_y").unwrap());
        let first: Vec<usize> = (0..r.len())
            .filter(|&i| (x[i], y[i]) == (x[0], y[0]))
            .collect();
        let worst = first
            .iter()
            .max_by(|a, b| sigma[**a].total_cmp(&sigma[**b]))
            .unwrap();
        assert!(first.iter().all(|&i| og[*worst] <= og[i]), "{og:?}");
    }

    #[test]
    fn bad_values_are_one_line_errors_naming_the_file_and_field() {
        crate::probe::assert_one_line_errors(
            run,
            FILE,
            true,
            &[
                (
                    "amplitude_rad = 0.02",
                    "amplitude_rad = 3.0",
                    "amplitude_rad = 3",
                ),
                (
                    "fit_rad = 0.3\n",
                    "fit_rad = -0.3\n",
                    "residual = { fit_rad = -0.3",
                ),
                ("[15.0, 0.0]", "[0.0, 0.0]", "frequencies = [0, 0]"),
            ],
        );
    }
}
