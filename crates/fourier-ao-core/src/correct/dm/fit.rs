//! The weighted least-squares fit of a pupil OPD map by the valid actuators (Cholesky of the
//! separable normal matrix) and the fitting residual.

use super::*;

/// The least-squares fit of a pupil OPD map by the valid actuators, weighted by the pupil
/// transmission `W` (reference §3.5 (d)): `a = (AᵀWA + εI)⁻¹ AᵀW φ`, with the normal matrix
/// factored once (Cholesky) and `AᵀWφ` computed by the separable adjoint each call.
#[derive(Debug, Clone)]
pub struct DmFit {
    /// Indices `(k, l)` of the valid actuators, in row-major order.
    actuators: Vec<(usize, usize)>,
    /// Lower Cholesky factor of `AᵀWA + εI`, row-major `n × n`.
    factor: Vec<f64>,
    weight: Array2<f64>,
}

impl DmFit {
    /// Factors `AᵀWA + ε·mean(diag)·I` for `dm`'s valid actuators over the pupil `weight`.
    pub fn new(dm: &Dm, weight: &Array2<f64>, epsilon: f64) -> Result<Self, ParamError> {
        require(
            weight.dim() == (dm.pupil_px(), dm.pupil_px()),
            "weight",
            || {
                format!(
                    "pupil is {:?}, the DM's grid {}",
                    weight.dim(),
                    dm.pupil_px()
                )
            },
        )?;
        let actuators: Vec<(usize, usize)> = dm
            .valid
            .indexed_iter()
            .filter(|(_, v)| **v)
            .map(|(k, _)| k)
            .collect();
        let n = actuators.len();
        // IF_i(x, y) = B[y][k_i] B[x][l_i]; (AᵀWA)_ij = Σ_{y,x} W B[y][k_i] B[y][k_j] B[x][l_i] B[x][l_j],
        // summed over the pixels where both are above 1e-12 of their peak (±5.3 pitches at c = 0.35).
        let b = &dm.weights;
        let npx = dm.pupil_px();
        let p = npx as f64 / (dm.n_side - 1) as f64;
        let reach = ((12.0 * 10f64.ln()) / (1.0 / dm.coupling).ln()).sqrt(); // pitches
        let span = |k: usize| -> std::ops::Range<usize> {
            let lo = ((k as f64 - reach) * p).floor().max(0.0) as usize;
            let hi = (((k as f64 + reach) * p).ceil() as usize).min(npx);
            lo..hi
        };
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            let (ki, li) = actuators[i];
            for j in i..n {
                let (kj, lj) = actuators[j];
                if (ki as f64 - kj as f64).abs() > 2.0 * reach
                    || (li as f64 - lj as f64).abs() > 2.0 * reach
                {
                    continue;
                }
                let rows = overlap(span(ki), span(kj));
                let cols = overlap(span(li), span(lj));
                let mut s = 0.0;
                for y in rows {
                    let by = b[[y, ki]] * b[[y, kj]];
                    let w = weight.row(y);
                    let mut t = 0.0;
                    for x in cols.clone() {
                        t += w[x] * b[[x, li]] * b[[x, lj]];
                    }
                    s += by * t;
                }
                m[i * n + j] = s;
                m[j * n + i] = s;
            }
        }
        let mean_diag = (0..n).map(|i| m[i * n + i]).sum::<f64>() / n.max(1) as f64;
        for i in 0..n {
            m[i * n + i] += epsilon * mean_diag;
        }
        cholesky_in_place(&mut m, n).map_err(|k| ParamError {
            field: "coupling",
            message: format!("the DM's normal matrix is not positive definite at actuator {k}"),
        })?;
        Ok(Self {
            actuators,
            factor: m,
            weight: weight.clone(),
        })
    }

    /// Number of actuators fitted (the valid ones).
    pub fn n_actuators(&self) -> usize {
        self.actuators.len()
    }

    /// The commands (`n_side × n_side`, zero at invalid actuators) that best fit `opd_m`.
    pub fn fit(&self, dm: &Dm, opd_m: &Array2<f64>, scratch: &mut Array2<f64>) -> Array2<f64> {
        let mut work = self.make_work(dm);
        let mut a = Array2::zeros((dm.n_side, dm.n_side));
        self.fit_into(
            dm,
            opd_m,
            scratch,
            &mut work,
            a.as_slice_mut().expect("standard layout"),
        );
        a
    }

    /// Buffers of [`DmFit::fit_into`].
    pub fn make_work(&self, dm: &Dm) -> FitWork {
        FitWork {
            weighted: Array2::zeros((dm.pupil_px(), dm.pupil_px())),
            rhs: Array2::zeros((dm.n_side, dm.n_side)),
            v: vec![0.0; self.actuators.len()],
        }
    }

    /// [`DmFit::fit`] into `a` (row-major `n_side²`, zero at invalid actuators), without
    /// allocating (the loop's per-frame path).
    pub fn fit_into(
        &self,
        dm: &Dm,
        opd_m: &Array2<f64>,
        scratch: &mut Array2<f64>,
        work: &mut FitWork,
        a: &mut [f64],
    ) {
        ndarray::Zip::from(&mut work.weighted)
            .and(opd_m)
            .and(&self.weight)
            .for_each(|o, &x, &w| *o = x * w);
        dm.adjoint(&work.weighted, scratch, &mut work.rhs);
        for (v, &k) in work.v.iter_mut().zip(&self.actuators) {
            *v = work.rhs[k];
        }
        cholesky_solve(&self.factor, self.actuators.len(), &mut work.v);
        a.fill(0.0);
        for (&(k, l), x) in self.actuators.iter().zip(&work.v) {
            a[k * dm.n_side + l] = *x;
        }
    }
}

/// Per-frame buffers of the least-squares fit.
#[derive(Debug, Clone)]
pub struct FitWork {
    weighted: Array2<f64>,
    rhs: Array2<f64>,
    v: Vec<f64>,
}

/// The least-squares fitting residual of `phase` (any unit, on the DM's pupil grid) by `dm`
/// through `fit`: the variance over `pupil` (weighted by its transmission, piston removed) of
/// `phase − Σ aᵢ IFᵢ` (reference §3.5: `a_F (d/r0)^{5/3}` rad² for Kolmogorov phase in radians).
pub fn fitting_residual_variance(
    dm: &Dm,
    fit: &DmFit,
    pupil: &Array2<f64>,
    phase: &Array2<f64>,
) -> f64 {
    let mut scratch = dm.make_scratch();
    let a = fit.fit(dm, phase, &mut scratch);
    let mut surface = Array2::zeros(phase.dim());
    dm.opd_m(a.view(), &mut scratch, &mut surface);
    let res = phase - &surface;
    let w = pupil.sum();
    let mean = (&res * pupil).sum() / w;
    (res.mapv(|v| (v - mean) * (v - mean)) * pupil).sum() / w
}

fn overlap(a: std::ops::Range<usize>, b: std::ops::Range<usize>) -> std::ops::Range<usize> {
    a.start.max(b.start)..a.end.min(b.end).max(a.start.max(b.start))
}

/// Lower Cholesky factor of a symmetric positive-definite row-major `n × n` matrix, in place
/// (the upper triangle is left as it was); `Err(k)` at a non-positive pivot.
fn cholesky_in_place(m: &mut [f64], n: usize) -> Result<(), usize> {
    for j in 0..n {
        let (done, rest) = m.split_at_mut(j * n);
        let row_j = &mut rest[..n];
        for k in 0..j {
            let row_k = &done[k * n..k * n + n];
            let s: f64 = row_j[..k].iter().zip(&row_k[..k]).map(|(a, b)| a * b).sum();
            row_j[k] = (row_j[k] - s) / row_k[k];
        }
        let d = row_j[j] - row_j[..j].iter().map(|a| a * a).sum::<f64>();
        if d <= 0.0 || !d.is_finite() {
            return Err(j);
        }
        row_j[j] = d.sqrt();
    }
    Ok(())
}

/// Solves `L Lᵀ x = v` in place with the factor of [`cholesky_in_place`].
fn cholesky_solve(l: &[f64], n: usize, v: &mut [f64]) {
    for i in 0..n {
        let s: f64 = l[i * n..i * n + i]
            .iter()
            .zip(&v[..i])
            .map(|(a, b)| a * b)
            .sum();
        v[i] = (v[i] - s) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = 0.0;
        for k in i + 1..n {
            s += l[k * n + i] * v[k];
        }
        v[i] = (v[i] - s) / l[i * n + i];
    }
}
