//! `experiments/ext-pyramid-ol.toml` (issue 35, P3; paper §5): the Fourier reconstructor's
//! open-loop error on pyramid signals — test phases white in bands of spatial frequency (and von
//! Kármán), sensed noise-free and linear (push–pull), reconstructed with each response model and
//! each extension — to test the paper's claim that Gerchberg carries over to the pyramid, whose
//! signals are not gradients.

use super::{ProbeResult, circle_pyramid, field_error, require_field, scaled_to_rms};
use crate::atmosphere::PhaseScreen;
use crate::atmosphere::psd::von_karman_psd;
use crate::pipeline::input_error;
use crate::random::stream_rng;
use crate::reconstruct::model::{ForwardModel, PyramidModel, PyramidResponse};
use crate::reconstruct::{Extension, FourierConfig, FourierReconstructor, ModeRemoval, ReconGrid};
use crate::results::Stat;
use crate::wfs::pyramid::MeasuredPyramidModel;
use crate::wfs::{Pyramid, Slopes};
use ndarray::Array2;
use rayon::prelude::*;
use serde::Deserialize;

mod maps;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OlSpec {
    name: String,
    #[allow(dead_code)]
    description: String,
    n_lenslets: usize,
    pixels_per_lenslet: usize,
    modulations_lambda_over_d: Vec<f64>,
    /// Test phases' rms over the valid pixels, radians (the linear regime).
    phase_rms_rad: f64,
    /// Screens per band.
    screens: u64,
    /// Interior of the error map, fraction of the pupil radius.
    interior: f64,
    /// White bands `[lo, hi)` of `|ν|`, cycles per pupil.
    bands: Vec<[f64; 2]>,
    /// A von Kármán band too (all frequencies the screen holds), of this outer scale in pupil
    /// diameters.
    von_karman_outer_scale_diameters: Option<f64>,
    models: Vec<PyramidResponse>,
    /// The `"measured"` model (pokes at every frequency of the grid) only up to this modulation,
    /// where the closed form fails.
    #[serde(default = "default_measured_up_to")]
    measured_up_to_lambda_over_d: f64,
    #[serde(rename = "variant")]
    variants: Vec<Variant>,
    #[serde(default)]
    quick: OlQuick,
}

fn default_measured_up_to() -> f64 {
    1.0
}

impl OlSpec {
    /// The models run at modulation `r`.
    fn models_at(&self, r: f64) -> Vec<PyramidResponse> {
        self.models
            .iter()
            .copied()
            .filter(|&m| m != PyramidResponse::Measured || r <= self.measured_up_to_lambda_over_d)
            .collect()
    }
}

/// One extension set-up.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Variant {
    label: String,
    extension: Extension,
    window: usize,
    periodic: bool,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct OlQuick {
    n_lenslets: Option<usize>,
    pixels_per_lenslet: Option<usize>,
    modulations_lambda_over_d: Option<Vec<f64>>,
    screens: Option<u64>,
}

/// A test phase's spectrum: a white band or von Kármán.
#[derive(Debug, Clone, Copy)]
enum Band {
    White(f64, f64),
    VonKarman(f64),
}

impl Band {
    fn label(&self) -> String {
        match self {
            Band::White(lo, hi) => format!("{lo}–{hi}"),
            Band::VonKarman(_) => "von Kármán".into(),
        }
    }

    /// PSD at `ν` cycles per pupil (arbitrary scale).
    fn psd(&self, nu: f64) -> f64 {
        match *self {
            Band::White(lo, hi) => f64::from(u8::from(nu >= lo && nu < hi)),
            Band::VonKarman(l0) => von_karman_psd(nu, 1.0, l0),
        }
    }
}

fn parse(text: &str, file: &str, quick: bool) -> anyhow::Result<(OlSpec, Vec<String>)> {
    let mut s: OlSpec = super::parse_file(text, file)?;
    let mut notes = Vec::new();
    if quick {
        let q = s.quick.clone();
        s.n_lenslets = q.n_lenslets.unwrap_or(s.n_lenslets);
        s.pixels_per_lenslet = q.pixels_per_lenslet.unwrap_or(s.pixels_per_lenslet);
        s.modulations_lambda_over_d = q
            .modulations_lambda_over_d
            .unwrap_or(s.modulations_lambda_over_d);
        s.screens = q.screens.unwrap_or(s.screens);
        let nyquist = s.n_lenslets as f64 / 2.0;
        s.bands.retain(|b| b[1] <= nyquist);
        notes.push(format!(
            "--quick: {0}×{0} subapertures, p {1}, R {2:?}, {3} screens, bands below {nyquist} cycles per pupil",
            s.n_lenslets, s.pixels_per_lenslet, s.modulations_lambda_over_d, s.screens
        ));
    }
    require_field(
        s.phase_rms_rad > 0.0 && s.phase_rms_rad <= 0.5,
        file,
        "phase_rms_rad",
        s.phase_rms_rad,
        "must be in (0, 0.5] radians (the linear regime)",
    )?;
    require_field(
        s.screens > 0,
        file,
        "screens",
        s.screens,
        "must be at least 1",
    )?;
    require_field(
        s.interior > 0.0 && s.interior <= 1.0,
        file,
        "interior",
        s.interior,
        "must be in (0, 1]",
    )?;
    let nyquist = s.n_lenslets as f64 / 2.0;
    if let Some(b) = s
        .bands
        .iter()
        .find(|b| !(b[0] >= 0.0 && b[0] < b[1] && b[1] <= nyquist))
    {
        return Err(field_error(
            file,
            "bands",
            format!("[{}, {}]", b[0], b[1]),
            &format!("need 0 ≤ lo < hi ≤ {nyquist} cycles per pupil"),
        ));
    }
    Ok((s, notes))
}

/// Pixels of the valid subapertures, and whether each is in the interior.
fn error_pixels(pyr: &Pyramid, n: usize, interior: f64) -> Vec<(usize, usize, bool)> {
    let p = pyr.geometry().samples_per_lenslet;
    let c = n as f64 / 2.0;
    (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| pyr.geometry().valid[[i / p, j / p]])
        .map(|(i, j)| {
            let r = (i as f64 + 0.5 - c).hypot(j as f64 + 0.5 - c);
            (i, j, r < interior * c)
        })
        .collect()
}

/// Relative rms of `est − truth` over `pixels` (piston removed from both).
fn relative_error(est: &Array2<f64>, truth: &Array2<f64>, pixels: &[(usize, usize)]) -> f64 {
    let n = pixels.len() as f64;
    let mean = |a: &Array2<f64>| pixels.iter().map(|&ij| a[ij]).sum::<f64>() / n;
    let (me, mt) = (mean(est), mean(truth));
    let ss =
        |f: &dyn Fn((usize, usize)) -> f64| pixels.iter().map(|&ij| f(ij).powi(2)).sum::<f64>();
    (ss(&|ij| est[ij] - me - truth[ij] + mt) / ss(&|ij| truth[ij] - mt)).sqrt()
}

/// The test phase of `band`, screen `k`, scaled to `rms` over `pixels`.
fn test_phase(s: &OlSpec, band: Band, k: u64, pixels: &[(usize, usize)]) -> Array2<f64> {
    let n = s.n_lenslets * s.pixels_per_lenslet;
    // A screen twice the pupil, so the band holds frequencies every half cycle per pupil.
    let mut rng = stream_rng(&s.name, &band.label(), k);
    let screen = PhaseScreen::from_radial_psd(2 * n, 1.0 / n as f64, &|f| band.psd(f), &mut rng);
    let phi = screen.phase_rad.slice(ndarray::s![..n, ..n]).to_owned();
    scaled_to_rms(phi, pixels, s.phase_rms_rad)
}

/// Push–pull slopes: the linear response.
fn linear_slopes(pyr: &mut Pyramid, phi: &Array2<f64>) -> Slopes {
    let n_sub = pyr.geometry().n_lenslets;
    let mut rng = stream_rng("noise-free", "", 0);
    let (mut a, mut b) = (Slopes::zeros(n_sub), Slopes::zeros(n_sub));
    pyr.measure(phi, &mut rng, &mut a);
    pyr.measure(&phi.mapv(|v| -v), &mut rng, &mut b);
    Slopes {
        x: (&a.x - &b.x) * 0.5,
        y: (&a.y - &b.y) * 0.5,
    }
}

fn grid_of(s: &OlSpec, file: &str, v: &Variant) -> anyhow::Result<ReconGrid> {
    ReconGrid::new(s.n_lenslets, v.window, 1.0)
        .map_err(|e| input_error(format!("{file}: variant '{}': {e}", v.label)))
}

/// The measured model of `pyr` on each window of the variants (when `"measured"` runs at its
/// modulation `r`).
fn measured_models(
    s: &OlSpec,
    file: &str,
    pyr: &Pyramid,
    r: f64,
) -> anyhow::Result<Vec<(usize, MeasuredPyramidModel)>> {
    if !s.models_at(r).contains(&PyramidResponse::Measured) {
        return Ok(Vec::new());
    }
    let mut windows: Vec<&Variant> = Vec::new();
    for v in &s.variants {
        if !windows.iter().any(|w| w.window == v.window) {
            windows.push(v);
        }
    }
    windows
        .par_iter()
        .map(|v| {
            let grid = grid_of(s, file, v)?;
            Ok((
                v.window,
                MeasuredPyramidModel::measure(&mut pyr.clone(), &grid),
            ))
        })
        .collect()
}

fn reconstructor(
    s: &OlSpec,
    file: &str,
    pyr: &Pyramid,
    model: PyramidResponse,
    v: &Variant,
    measured: &[(usize, MeasuredPyramidModel)],
) -> anyhow::Result<FourierReconstructor<f64>> {
    let grid = grid_of(s, file, v)?;
    let model: Box<dyn ForwardModel> = match model {
        PyramidResponse::Measured => Box::new(
            measured
                .iter()
                .find(|(w, _)| *w == v.window)
                .map(|(_, m)| m.clone())
                .expect("measured on every variant's window"),
        ),
        response => Box::new(PyramidModel {
            response,
            n_sub: s.n_lenslets,
            modulation_lambda_over_d: pyr.realised_modulation(),
            eta: pyr.eta(),
        }),
    };
    let config = FourierConfig {
        extension: v.extension,
        periodic: v.periodic,
        modes: ModeRemoval::default(),
        mmse: None,
        antialias: None,
        pupil_samples_per_lenslet: s.pixels_per_lenslet,
    };
    FourierReconstructor::new(&grid, &pyr.geometry().valid, model.as_ref(), &config)
        .map_err(|e| input_error(format!("{file}: variant '{}': {e}", v.label)))
}

/// Runs the probe.
pub fn run(text: &str, file: &str, quick: bool) -> anyhow::Result<ProbeResult> {
    let (s, notes) = parse(text, file, quick)?;
    let n = s.n_lenslets * s.pixels_per_lenslet;
    let mut bands: Vec<Band> = s.bands.iter().map(|b| Band::White(b[0], b[1])).collect();
    if let Some(l0) = s.von_karman_outer_scale_diameters {
        bands.push(Band::VonKarman(l0));
    }
    let pyramids: Vec<Pyramid> = s
        .modulations_lambda_over_d
        .par_iter()
        .map(|&r| circle_pyramid(s.n_lenslets, s.pixels_per_lenslet, r, file))
        .collect::<anyhow::Result<_>>()?;
    // Reconstructors per R, (model, variant) in order; each measured model pokes its grid.
    let recs: Vec<Vec<FourierReconstructor<f64>>> = pyramids
        .iter()
        .zip(&s.modulations_lambda_over_d)
        .map(|(pyr, &r)| {
            let measured = measured_models(&s, file, pyr, r)?;
            let cases: Vec<(PyramidResponse, &Variant)> = s
                .models_at(r)
                .into_iter()
                .flat_map(|m| s.variants.iter().map(move |v| (m, v)))
                .collect();
            cases
                .par_iter()
                .map(|&(m, v)| reconstructor(&s, file, pyr, m, v, &measured))
                .collect::<anyhow::Result<Vec<_>>>()
        })
        .collect::<anyhow::Result<_>>()?;
    let pixels = error_pixels(&pyramids[0], n, s.interior);
    let all: Vec<(usize, usize)> = pixels.iter().map(|&(i, j, _)| (i, j)).collect();
    let inner: Vec<(usize, usize)> = pixels
        .iter()
        .filter(|p| p.2)
        .map(|&(i, j, _)| (i, j))
        .collect();
    // Jobs (R, band, screen): sense once, reconstruct with every (model, variant).
    let jobs: Vec<(usize, usize, u64)> = (0..pyramids.len())
        .flat_map(|k| (0..bands.len()).flat_map(move |b| (0..s.screens).map(move |i| (k, b, i))))
        .collect();
    let errors: Vec<Vec<(f64, f64)>> = jobs
        .par_iter()
        .map(|&(k, b, i)| {
            let mut pyr = pyramids[k].clone();
            let phi = test_phase(&s, bands[b], i, &all);
            let sl = linear_slopes(&mut pyr, &phi);
            recs[k]
                .iter()
                .map(|r| {
                    let est = r.reconstruct_pupil(&sl.x, &sl.y);
                    (
                        relative_error(&est, &phi, &all),
                        relative_error(&est, &phi, &inner),
                    )
                })
                .collect()
        })
        .collect();
    let mut r = tabulate(&s, &bands, &jobs, &errors, notes)?;
    maps::record_maps(&mut r, &s, &pyramids, &recs, &bands, &all);
    Ok(r)
}

/// One row per (R, band, model, variant): the mean over screens.
fn tabulate(
    s: &OlSpec,
    bands: &[Band],
    jobs: &[(usize, usize, u64)],
    errors: &[Vec<(f64, f64)>],
    notes: Vec<String>,
) -> anyhow::Result<ProbeResult> {
    let mut r = ProbeResult::new(&s.name);
    r.notes = notes;
    let (mut rr, mut band, mut model, mut variant) = (vec![], vec![], vec![], vec![]);
    let (mut err, mut spread, mut inner) = (vec![], vec![], vec![]);
    for (k, &radius) in s.modulations_lambda_over_d.iter().enumerate() {
        for (b, bd) in bands.iter().enumerate() {
            for (mi, m) in s.models_at(radius).iter().enumerate() {
                for (vi, v) in s.variants.iter().enumerate() {
                    let col = mi * s.variants.len() + vi;
                    let e: Vec<(f64, f64)> = jobs
                        .iter()
                        .zip(errors)
                        .filter(|((jk, jb, _), _)| *jk == k && *jb == b)
                        .map(|(_, e)| e[col])
                        .collect();
                    let all = Stat::of(&e.iter().map(|x| x.0).collect::<Vec<_>>());
                    let mean = all.mean;
                    let label = format!(
                        "R {radius} | {} | {} | {}",
                        bd.label(),
                        model_name(*m),
                        v.label
                    );
                    r.check(&label, "relative_error", mean, (1e-3 * mean).max(1e-4));
                    rr.push(radius);
                    band.push(bd.label());
                    model.push(model_name(*m).to_string());
                    variant.push(v.label.clone());
                    err.push(mean);
                    spread.push(all.std);
                    inner.push(Stat::of(&e.iter().map(|x| x.1).collect::<Vec<_>>()).mean);
                }
            }
        }
    }
    r.number("modulation_lambda_over_d", rr);
    r.text("band", band);
    r.text("model", model);
    r.text("variant", variant);
    r.number("relative_error", err);
    r.number("relative_error_std", spread);
    r.number("interior_relative_error", inner);
    Ok(r)
}

/// The model's name in files and tables.
pub fn model_name(m: PyramidResponse) -> &'static str {
    match m {
        PyramidResponse::ClosedForm => "closed-form",
        PyramidResponse::Oomao1d => "oomao-1d",
        PyramidResponse::Gradient => "gradient",
        PyramidResponse::Measured => "measured",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/ext-pyramid-ol.toml"
    ));

    fn error(r: &ProbeResult, band: &str, model: &str, variant: &str) -> f64 {
        let (b, m, v) = (
            r.texts("band").unwrap(),
            r.texts("model").unwrap(),
            r.texts("variant").unwrap(),
        );
        let i = (0..r.len())
            .find(|&i| b[i] == band && m[i] == model && v[i] == variant)
            .unwrap();
        r.numbers("relative_error").unwrap()[i]
    }

    #[test]
    fn above_the_modulation_the_closed_form_and_gerchberg_win() {
        // The quick set-up (20 × 20, R 3, one screen per band).
        let r = run(FILE, "ext-pyramid-ol.toml", true).unwrap();
        let g = "gerchberg 10 + PC";
        let closed = error(&r, "4–8", "closed-form", g);
        assert!(closed < 0.5 * error(&r, "4–8", "gradient", g), "{closed}");
        assert!(closed < error(&r, "4–8", "closed-form", "hudgin + PC"));
        assert!(closed < error(&r, "4–8", "closed-form", "none"));
    }

    #[test]
    fn bad_values_are_one_line_errors_naming_the_file_and_field() {
        crate::probe::assert_one_line_errors(
            run,
            FILE,
            false,
            &[
                ("screens = 3", "screens = 0", "screens = 0"),
                (
                    "phase_rms_rad = 0.05",
                    "phase_rms_rad = 2.0",
                    "phase_rms_rad = 2",
                ),
                ("[13.0, 19.0]", "[13.0, 40.0]", "bands = [13, 40]"),
                ("\"measured\"]", "\"sinc\"]", "sinc"),
            ],
        );
    }
}
