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
        Self {
            label,
            weight,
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
        for (&(i, k), &w) in self.label.iter().zip(&self.weight) {
            out[k] += w * v[i];
            total += w * v[i];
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
