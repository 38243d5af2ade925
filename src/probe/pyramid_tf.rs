//! `experiments/ext-pyramid-tf.toml` (issue 35, P2): the pyramid's transfer function measured by
//! push–pull pokes of Fourier modes on three lines of the frequency plane (the x axis, the
//! diagonal, `ν_y` fixed), for several modulation radii, beside the three response models the
//! reconstructor can use (the 2-D closed form, OOMAO's separable filter, the gradient).

use super::{ProbeResult, circle_pyramid, require_field};
use crate::pipeline::input_error;
use crate::reconstruct::model::{ForwardModel, PyramidModel, PyramidResponse};
use crate::wfs::Pyramid;
use crate::wfs::pyramid::measure_transfer;
use rayon::prelude::*;
use serde::Deserialize;

/// The probe's file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TfSpec {
    name: String,
    #[allow(dead_code)]
    description: String,
    n_lenslets: usize,
    pixels_per_lenslet: usize,
    /// Nominal radii, λ/D (OOPAO's; the optics realise `R·N/(N − 1)`).
    modulations_lambda_over_d: Vec<f64>,
    /// Poke amplitude, radians.
    amplitude_rad: f64,
    /// Demodulation over valid pixels within this fraction of the pupil radius.
    interior: f64,
    /// `ν_x` on the axis (`ν_y = 0`), cycles per pupil.
    axis: Vec<f64>,
    /// `ν_x = ν_y` on the diagonal.
    diagonal: Vec<f64>,
    /// `ν_x` on the line `ν_y = cross_nu_y`.
    cross: Vec<f64>,
    cross_nu_y: f64,
    #[serde(default)]
    quick: TfQuick,
}

/// What `--quick` reduces.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TfQuick {
    n_lenslets: Option<usize>,
    pixels_per_lenslet: Option<usize>,
    modulations_lambda_over_d: Option<Vec<f64>>,
}

/// The lines of the frequency plane, `(name, ν)`.
fn frequencies(s: &TfSpec) -> Vec<(&'static str, (f64, f64))> {
    let mut v: Vec<(&'static str, (f64, f64))> = Vec::new();
    v.extend(s.axis.iter().map(|&n| ("axis", (n, 0.0))));
    v.extend(s.diagonal.iter().map(|&n| ("diagonal", (n, n))));
    v.extend(s.cross.iter().map(|&n| ("cross", (n, s.cross_nu_y))));
    v
}

fn parse(text: &str, file: &str, quick: bool) -> anyhow::Result<(TfSpec, Vec<String>)> {
    let mut s: TfSpec = super::parse_file(text, file)?;
    let mut notes = Vec::new();
    if quick {
        let q = s.quick.clone();
        if let Some(n) = q.n_lenslets {
            s.n_lenslets = n;
        }
        if let Some(p) = q.pixels_per_lenslet {
            s.pixels_per_lenslet = p;
        }
        if let Some(r) = q.modulations_lambda_over_d {
            s.modulations_lambda_over_d = r;
        }
        let nyquist = s.n_lenslets as f64 / 2.0;
        let below = |v: &mut Vec<f64>| v.retain(|nu| *nu < nyquist);
        below(&mut s.axis);
        below(&mut s.diagonal);
        below(&mut s.cross);
        notes.push(format!(
            "--quick: {0}×{0} subapertures, p {1}, R {2:?}, frequencies below {nyquist} cycles per pupil",
            s.n_lenslets, s.pixels_per_lenslet, s.modulations_lambda_over_d
        ));
    }
    require_field(
        s.amplitude_rad > 0.0 && s.amplitude_rad <= 0.5,
        file,
        "amplitude_rad",
        s.amplitude_rad,
        "must be in (0, 0.5] radians (the linear regime)",
    )?;
    require_field(
        s.interior > 0.0 && s.interior <= 1.0,
        file,
        "interior",
        s.interior,
        "must be in (0, 1] of the pupil radius",
    )?;
    let nyquist = s.n_lenslets as f64 / 2.0;
    if let Some((line, nu)) = frequencies(&s)
        .into_iter()
        .find(|(_, (x, y))| !(x.abs() < nyquist && y.abs() < nyquist && *x > 0.0))
    {
        return Err(input_error(format!(
            "{file}: {line} frequency ({}, {}) cycles per pupil: ν_x must be in (0, {nyquist}) and |ν_y| below it",
            nu.0, nu.1
        )));
    }
    Ok((s, notes))
}

/// `|G_x|` and `|G_y|` of a model at `ν` cycles per pupil (pixel sinc included).
fn model(response: PyramidResponse, pyr: &Pyramid, n_sub: usize, nu: (f64, f64)) -> (f64, f64) {
    let m = PyramidModel {
        response,
        n_sub,
        modulation_lambda_over_d: pyr.realised_modulation(),
        eta: pyr.eta(),
    };
    // Pitch 1: ν cycles per pupil are ν/nL cycles per pitch.
    let (gx, gy) = m.response(1.0, nu.0 / n_sub as f64, nu.1 / n_sub as f64);
    (gx.norm(), gy.norm())
}

/// Runs the probe.
pub fn run(text: &str, file: &str, quick: bool) -> anyhow::Result<ProbeResult> {
    let (s, notes) = parse(text, file, quick)?;
    let pyramids: Vec<Pyramid> = s
        .modulations_lambda_over_d
        .par_iter()
        .map(|&r| circle_pyramid(s.n_lenslets, s.pixels_per_lenslet, r, file))
        .collect::<anyhow::Result<_>>()?;
    let nus = frequencies(&s);
    let jobs: Vec<(usize, usize)> = (0..pyramids.len())
        .flat_map(|k| (0..nus.len()).map(move |i| (k, i)))
        .collect();
    let measured: Vec<_> = jobs
        .par_iter()
        .map(|&(k, i)| {
            let mut pyr = pyramids[k].clone();
            measure_transfer(&mut pyr, None, nus[i].1, s.amplitude_rad, s.interior)
        })
        .collect();
    let mut r = ProbeResult::new(&s.name);
    r.notes = notes;
    let col = |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
        jobs.iter().map(|&(k, i)| f(k, i)).collect()
    };
    let m = |resp: PyramidResponse, y: bool| {
        col(&|k, i| {
            let (gx, gy) = model(resp, &pyramids[k], s.n_lenslets, nus[i].1);
            if y { gy } else { gx }
        })
    };
    r.number(
        "modulation_lambda_over_d",
        col(&|k, _| s.modulations_lambda_over_d[k]),
    );
    r.number("r_eff", col(&|k, _| pyramids[k].realised_modulation()));
    r.number("eta", col(&|k, _| pyramids[k].eta()));
    r.text("line", jobs.iter().map(|&(_, i)| nus[i].0.into()).collect());
    r.number("nu_x", col(&|_, i| nus[i].1.0));
    r.number("nu_y", col(&|_, i| nus[i].1.1));
    r.number("tf_x", measured.iter().map(|t| t.0.norm()).collect());
    r.number("tf_y", measured.iter().map(|t| t.1.norm()).collect());
    r.number(
        "phase_x_deg",
        measured.iter().map(|t| t.0.arg().to_degrees()).collect(),
    );
    r.number("closed_form_x", m(PyramidResponse::ClosedForm, false));
    r.number("closed_form_y", m(PyramidResponse::ClosedForm, true));
    r.number("oomao_1d_x", m(PyramidResponse::Oomao1d, false));
    r.number("gradient_x", m(PyramidResponse::Gradient, false));
    // The recording: each pyramid's detector frame and modulation camera, flat wavefront.
    let n = s.n_lenslets * s.pixels_per_lenslet;
    for (pyr, radius) in pyramids.iter().zip(&s.modulations_lambda_over_d) {
        let (mut p, flat) = (pyr.clone(), ndarray::Array2::zeros((n, n)));
        r.map(
            &format!("detector/r{}", super::slug(&radius.to_string())),
            &format!("R {radius} λ/D: detector frame, flat wavefront [photons]"),
            p.detector_frame(&flat),
        );
        r.map(
            &format!("modulation_camera/r{}", super::slug(&radius.to_string())),
            &format!("R {radius} λ/D: modulation camera, log10 [peak]"),
            super::log10_of_peak(&p.modulation_camera(&flat), 5.0),
        );
    }
    for (j, &(k, i)) in jobs.iter().enumerate() {
        let (line, nu) = nus[i];
        let label = format!(
            "R {} | {line} | {}, {}",
            s.modulations_lambda_over_d[k], nu.0, nu.1
        );
        let v = measured[j].0.norm();
        r.check(&label, "tf_x", v, 1e-3 * v.abs().max(1e-3));
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/ext-pyramid-tf.toml"
    ));

    #[test]
    fn bad_values_are_one_line_errors_naming_the_file_and_field() {
        crate::probe::assert_one_line_errors(
            run,
            FILE,
            true,
            &[
                ("interior = 0.7", "interior = 1.5", "interior = 1.5"),
                (
                    "amplitude_rad = 0.02",
                    "amplitude_rad = 3.0",
                    "amplitude_rad = 3",
                ),
                ("cross_nu_y = 6.0", "cross_nu_y = 60.0", "cross frequency"),
            ],
        );
    }
}
