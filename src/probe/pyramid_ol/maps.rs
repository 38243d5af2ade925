//! ext-pyramid-ol's recording: test phases, an estimate and its error.

use super::{Band, OlSpec, linear_slopes, test_phase};
use crate::probe::ProbeResult;
use crate::reconstruct::FourierReconstructor;
use crate::reconstruct::model::PyramidResponse;
use crate::wfs::Pyramid;
use ndarray::Array2;

/// The recording's maps: at R 3 (or the first modulation), for the band 4–8 and von Kármán (or
/// the first band), screen 0, the test phase, the closed form's Gerchberg 10 + PC estimate (or the
/// last variant's) and their difference, radians, piston removed over the error pixels.
pub(super) fn record_maps(
    r: &mut ProbeResult,
    s: &OlSpec,
    pyramids: &[Pyramid],
    recs: &[Vec<FourierReconstructor<f64>>],
    bands: &[Band],
    pixels: &[(usize, usize)],
) {
    let radii = &s.modulations_lambda_over_d;
    let k = radii.iter().position(|&x| x == 3.0).unwrap_or(0);
    let models = s.models_at(radii[k]);
    let Some(m) = models
        .iter()
        .position(|&m| m == PyramidResponse::ClosedForm)
    else {
        return;
    };
    let v = s
        .variants
        .iter()
        .position(|v| v.label == "gerchberg 10 + PC")
        .unwrap_or(s.variants.len() - 1);
    let rec = &recs[k][m * s.variants.len() + v];
    let n = s.n_lenslets * s.pixels_per_lenslet;
    let mut picked: Vec<&Band> = bands
        .iter()
        .filter(|b| matches!(b, Band::VonKarman(_)) || b.label() == "4–8")
        .collect();
    if picked.is_empty() {
        picked.extend(bands.first());
    }
    for band in picked {
        let phi = test_phase(s, *band, 0, pixels);
        let sl = linear_slopes(&mut pyramids[k].clone(), &phi);
        let est = rec.reconstruct_pupil(&sl.x, &sl.y);
        let np = pixels.len() as f64;
        let mean = |a: &Array2<f64>| pixels.iter().map(|&ij| a[ij]).sum::<f64>() / np;
        let (me, mt) = (mean(&est), mean(&phi));
        let mut shown = [
            Array2::zeros((n, n)),
            Array2::zeros((n, n)),
            Array2::zeros((n, n)),
        ];
        for &ij in pixels {
            shown[0][ij] = phi[ij] - mt;
            shown[1][ij] = est[ij] - me;
            shown[2][ij] = shown[1][ij] - shown[0][ij];
        }
        let key = crate::probe::slug(&band.label());
        let [truth, estimate, error] = shown;
        let what = format!("R {} λ/D, {}", radii[k], band.label());
        r.map(
            &format!("phase/{key}/truth"),
            &format!("{what}: test phase [rad]"),
            truth,
        );
        r.map(
            &format!("phase/{key}/estimate"),
            &format!("{what}: closed form, {} [rad]", s.variants[v].label),
            estimate,
        );
        r.map(
            &format!("phase/{key}/error"),
            &format!("{what}: estimate − test phase [rad]"),
            error,
        );
    }
}
