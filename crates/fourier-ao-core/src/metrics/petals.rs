//! Petal metric (reference `pupils-and-dm.md` §2.4): the residual piston of each pupil fragment
//! between spiders relative to the pupil mean, `P_k = ⟨φ⟩_{pupil ∩ sector k} − ⟨φ⟩_{pupil}`
//! (transmission-weighted), and `rms_k P_k`. Turbulence is continuous across a spider; a step
//! hidden under one (low-wind effect, segment piston) is what the SH cannot see.

use crate::optics::PupilSectors;
use ndarray::Array2;

/// Sector labels and weights of one pupil, planned once.
#[derive(Debug, Clone)]
pub struct PetalMetric {
    /// `(pixel, sector)` of every lit pixel.
    label: Vec<(usize, usize)>,
    weight: Vec<f64>,
    /// Runs of consecutive lit pixels of one sector: `(first, end, sector)` into `label`.
    runs: Vec<(usize, usize, usize)>,
    /// `Σ T` per sector and over the pupil.
    sector_weight: Vec<f64>,
    total_weight: f64,
}

impl PetalMetric {
    /// The metric over `pupil` (transmission) with `sectors` of the same grid. Sectors with no
    /// light are left out.
    pub fn new(pupil: &Array2<f64>, sectors: &PupilSectors) -> Self {
        assert_eq!(
            pupil.dim(),
            sectors.label.dim(),
            "pupil and sectors differ in size"
        );
        let mut label = Vec::new();
        let mut weight = Vec::new();
        let mut sector_weight = vec![0.0; sectors.n_sectors];
        for (i, (&t, &k)) in pupil.iter().zip(&sectors.label).enumerate() {
            if t > 0.0 {
                label.push((i, k));
                weight.push(t);
                sector_weight[k] += t;
            }
        }
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for (j, &(_, k)) in label.iter().enumerate() {
            match runs.last_mut() {
                Some(run) if run.2 == k => run.1 = j + 1,
                _ => runs.push((j, j + 1, k)),
            }
        }
        Self {
            label,
            weight,
            runs,
            total_weight: sector_weight.iter().sum(),
            sector_weight,
        }
    }

    /// Number of petals.
    pub fn n_sectors(&self) -> usize {
        self.sector_weight.len()
    }

    /// `P_k` of `values` (any unit) into `out` (`n_sectors`; 0 for a dark sector).
    pub fn pistons(&self, values: &Array2<f64>, out: &mut [f64]) {
        let v = values.as_slice().expect("standard layout");
        out.fill(0.0);
        let mut total = 0.0;
        // Pixel by pixel in order, each sector's sum held in a register along its runs (the
        // same sums as `out[k] += w·v` in memory, without a store between two of them).
        for &(a, b, k) in &self.runs {
            let mut acc = out[k];
            for (&(i, _), &w) in self.label[a..b].iter().zip(&self.weight[a..b]) {
                let x = w * v[i];
                acc += x;
                total += x;
            }
            out[k] = acc;
        }
        let mean = total / self.total_weight;
        for (o, &w) in out.iter_mut().zip(&self.sector_weight) {
            *o = if w > 0.0 { *o / w - mean } else { 0.0 };
        }
    }

    /// `rms_k P_k` over the lit sectors, with `scratch` of `n_sectors`.
    pub fn rms(&self, values: &Array2<f64>, scratch: &mut [f64]) -> f64 {
        self.pistons(values, scratch);
        let lit = self
            .sector_weight
            .iter()
            .filter(|&&w| w > 0.0)
            .count()
            .max(1);
        (scratch.iter().map(|p| p * p).sum::<f64>() / lit as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sums along runs are the pixel-by-pixel sums, bit for bit, on a pupil whose sectors
    /// alternate along rows (short runs), with dark pixels and a dark sector.
    #[test]
    fn the_run_sums_are_the_pixel_sums() {
        let n = 37;
        let pupil = Array2::from_shape_fn((n, n), |(i, j)| {
            if (i * 7 + j * 3) % 11 == 0 {
                0.0
            } else {
                0.5 + ((i + 2 * j) % 5) as f64 * 0.1
            }
        });
        let label = Array2::from_shape_fn((n, n), |(i, j)| ((i / 5) + (j / 3)) % 4);
        let sectors = PupilSectors {
            label,
            n_sectors: 5,
        };
        let m = PetalMetric::new(&pupil, &sectors);
        let values =
            Array2::from_shape_fn((n, n), |(i, j)| ((i * n + j) as f64 * 0.37).sin() * 1e-7);
        let mut out = vec![0.0; 5];
        m.pistons(&values, &mut out);
        let v = values.as_slice().unwrap();
        let (mut reference, mut total) = (vec![0.0; 5], 0.0);
        for (&(i, k), &w) in m.label.iter().zip(&m.weight) {
            reference[k] += w * v[i];
            total += w * v[i];
        }
        let mean = total / m.total_weight;
        for (r, &w) in reference.iter_mut().zip(&m.sector_weight) {
            *r = if w > 0.0 { *r / w - mean } else { 0.0 };
        }
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&out), bits(&reference));
        assert!(m.runs.len() > 100, "short runs: {}", m.runs.len());
    }
}
