//! Deformable mirror (reference `pupils-and-dm.md` §3; issue 12, first part): Fried geometry
//! (`(nL+1)²` actuators on the lenslet corners, the FTR phase points), Gaussian influence
//! functions `IF(r) = c^{(r/d)²}` with the coupling `c` at one pitch (OOPAO, OOMAO, COMPASS and
//! HCIPy all use this form), the valid actuators by OOMAO's corner rule or OOPAO's radius rule,
//! the DM transfer `Hd(f)` on the actuator lattice, and the surface built in two separable passes.
//! Sign convention, stated once: transmissive, `OPD_dm = Σ aᵢ IFᵢ` in metres (OOPAO's).

use super::{Corrector, Estimate};
use crate::fft::{Fft2, Fft2Scratch, signed_index};
use crate::param::{ParamError, require};
use ndarray::{Array2, ArrayView2};
use num_complex::Complex64;
use rustfft::FftPlanner;

/// Which actuators are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValidActuators {
    /// A corner of at least one valid lenslet (OOMAO `shackHartmann.validActuator`).
    Corners,
    /// Inside `D/2 + 0.7533 d` and outside `ε D/2 − 0.5 d` from the centre (OOPAO's default;
    /// `obstruction` = ε, spiders ignored).
    Radius { obstruction: f64 },
}

/// Influence function at `r_over_pitch` pitches from its actuator: `c^{(r/d)²}`.
pub fn influence(r_over_pitch: f64, coupling: f64) -> f64 {
    coupling.powf(r_over_pitch * r_over_pitch)
}

/// Gaussian width of the influence function in pitches, `σ/d = 1/√(2 ln(1/c))`.
pub fn sigma_over_pitch(coupling: f64) -> f64 {
    1.0 / (2.0 * (1.0 / coupling).ln()).sqrt()
}

/// One axis of the DM transfer on the actuator lattice, `h(f) = 1 + 2 Σ_{n≥1} c^{n²} cos(2π n f d)`
/// (`f_times_pitch` = f·d; the sum stops when `c^{n²}` < 1e-17).
pub fn transfer_1d(f_times_pitch: f64, coupling: f64) -> f64 {
    let mut h = 1.0;
    for n in 1.. {
        let w = influence(n as f64, coupling);
        if w < 1e-17 {
            break;
        }
        h += 2.0 * w * (2.0 * std::f64::consts::PI * n as f64 * f_times_pitch).cos();
    }
    h
}

/// The DM transfer `Hd(f) = Σ_n IF(n d) e^{−2πi d f·n} = h(fx) h(fy)` (separable Gaussian):
/// `Hd(0)` is the flat-command gain, `Hd(1/2d, 1/2d)` the waffle gain.
pub fn transfer(fx_times_pitch: f64, fy_times_pitch: f64, coupling: f64) -> f64 {
    transfer_1d(fx_times_pitch, coupling) * transfer_1d(fy_times_pitch, coupling)
}

/// Checks a coupling: in (0, 1).
pub fn check_coupling(coupling: f64) -> Result<(), ParamError> {
    require(coupling > 0.0 && coupling < 1.0, "coupling", || {
        format!("must be in (0, 1), got {coupling}")
    })
}

/// A Fried-geometry DM over an `nL × nL` lenslet array of pitch `d` spanning the pupil grid.
#[derive(Debug, Clone)]
pub struct Dm {
    /// Actuators per side, `nL + 1`.
    pub n_side: usize,
    pub pitch_m: f64,
    pub coupling: f64,
    /// `n_side × n_side`, row = y.
    pub valid: Array2<bool>,
    /// `B[j][l] = IF((x_j − x_l)/d)` for pupil pixel centres `x_j = (j + ½)Δ − L/2` and
    /// actuators `x_l = −L/2 + l d` (the same along y).
    weights: Array2<f64>,
}

impl Dm {
    /// The DM of an `nL × nL` array of `samples_per_lenslet` pixels per lenslet; `lenslets_valid`
    /// for the corner rule.
    pub fn fried(
        lenslets_valid: &Array2<bool>,
        samples_per_lenslet: usize,
        pitch_m: f64,
        coupling: f64,
        rule: ValidActuators,
    ) -> Result<Self, ParamError> {
        check_coupling(coupling)?;
        require(pitch_m > 0.0 && pitch_m.is_finite(), "pitch_m", || {
            format!("must be > 0, got {pitch_m}")
        })?;
        let nl = lenslets_valid.nrows();
        let n_side = nl + 1;
        let valid = match rule {
            ValidActuators::Corners => Array2::from_shape_fn((n_side, n_side), |(k, l)| {
                let lit = |m: Option<usize>, q: Option<usize>| match (m, q) {
                    (Some(m), Some(q)) if m < nl && q < nl => lenslets_valid[[m, q]],
                    _ => false,
                };
                let (km, lm) = (k.checked_sub(1), l.checked_sub(1));
                lit(Some(k), Some(l)) || lit(km, Some(l)) || lit(Some(k), lm) || lit(km, lm)
            }),
            ValidActuators::Radius { obstruction } => {
                require((0.0..1.0).contains(&obstruction), "obstruction", || {
                    format!("must be in [0, 1), got {obstruction}")
                })?;
                let half = nl as f64 / 2.0; // pupil radius in pitches
                let (r_out, r_in) = (half + 0.7533, obstruction * half - 0.5);
                Array2::from_shape_fn((n_side, n_side), |(k, l)| {
                    let r = (k as f64 - half).hypot(l as f64 - half);
                    r <= r_out && r >= r_in
                })
            }
        };
        let p = samples_per_lenslet as f64;
        let npx = nl * samples_per_lenslet;
        let weights = Array2::from_shape_fn((npx, n_side), |(j, l)| {
            influence((j as f64 + 0.5) / p - l as f64, coupling)
        });
        Ok(Self {
            n_side,
            pitch_m,
            coupling,
            valid,
            weights,
        })
    }

    pub fn n_valid(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// Side of the pupil grid.
    pub fn pupil_px(&self) -> usize {
        self.weights.nrows()
    }

    /// The mirror's OPD on the pupil grid for commands `a` (`n_side × n_side`, metres; invalid
    /// actuators are taken as given — keep them at zero): `OPD = B a Bᵀ`, two passes.
    pub fn opd_m(&self, a: ArrayView2<f64>, scratch: &mut Array2<f64>, out: &mut Array2<f64>) {
        // scratch = a Bᵀ (n_side × npx), out = B scratch.
        ndarray::linalg::general_mat_mul(1.0, &a, &self.weights.t(), 0.0, scratch);
        ndarray::linalg::general_mat_mul(1.0, &self.weights, scratch, 0.0, out);
    }

    /// The adjoint of [`Dm::opd_m`]: `Bᵀ v B` (`n_side × n_side`) of a pupil map `v`.
    pub fn adjoint(&self, v: &Array2<f64>, scratch: &mut Array2<f64>, out: &mut Array2<f64>) {
        // scratch = Bᵀ v (n_side × npx), out = scratch B.
        ndarray::linalg::general_mat_mul(1.0, &self.weights.t(), v, 0.0, scratch);
        ndarray::linalg::general_mat_mul(1.0, scratch, &self.weights, 0.0, out);
    }

    /// Scratch for [`Dm::opd_m`] and [`Dm::adjoint`].
    pub fn make_scratch(&self) -> Array2<f64> {
        Array2::zeros((self.n_side, self.pupil_px()))
    }
}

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

/// How a phase estimate becomes DM commands (reference §3.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum DmProjection {
    /// (d) Least-squares fit of the pupil estimate by the influence functions, weighted by the
    /// pupil transmission.
    #[default]
    LeastSquares,
    /// (b) Fourier deconvolution of the grid phase by the DM transfer, `â = Φ̂/Hd` (OOMAO's
    /// `dmFilter`): the mirror then passes through the estimate at the actuators; waffle gains
    /// `Hd(0)/Hd(waffle)` (27.5 at c = 0.35).
    Deconvolution,
    /// (c) The least-squares fit in the Fourier domain of the band-limited grid phase,
    /// `â = Φ̂ ĥ(u)/Σ_m |ĥ(u + m)|²` (`ĥ` the continuous influence spectrum, `u` in cycles per
    /// pitch).
    FourierLeastSquares,
    /// Not a projection of the Fourier estimate: the slopes → commands matrix calibrated on the
    /// sensor by push–pull and inverted by a truncated SVD (`correct::calibration`, feature
    /// `mvm`), what OOPAO and OOMAO users run.
    CalibratedMvm,
}

/// Continuous spectrum of one axis of the influence function in pitch units,
/// `ĥ(u) = √(2π) s e^{−2π² s² u²}`, `s = σ/d`.
fn influence_spectrum_1d(u: f64, coupling: f64) -> f64 {
    let s = sigma_over_pitch(coupling);
    (2.0 * std::f64::consts::PI).sqrt()
        * s
        * (-2.0 * std::f64::consts::PI.powi(2) * s * s * u * u).exp()
}

/// One axis of the Fourier least-squares gain, `ĥ(u)/Σ_m ĥ(u + m)²`.
fn fourier_ls_gain_1d(u: f64, coupling: f64) -> f64 {
    let den: f64 = (-6..=6)
        .map(|m| influence_spectrum_1d(u + m as f64, coupling).powi(2))
        .sum();
    influence_spectrum_1d(u, coupling) / den
}

/// The Fourier-domain projection on the reconstructor's `N × N` grid (window `w`: actuator
/// `(k, l)` is grid point `(k + w, l + w)`): [`DmProjection::Deconvolution`] or
/// [`DmProjection::FourierLeastSquares`] of the reconstructor's phase spectrum.
pub struct FourierProjector {
    fft: Fft2<f64>,
    scratch: Fft2Scratch<f64>,
    /// Real gain per frequency in the spectrum's transposed layout.
    gain_t: Vec<f64>,
    buf: Vec<Complex64>,
    out: Vec<Complex64>,
    n: usize,
    window: usize,
}

impl FourierProjector {
    /// The projector for grid `n`, window `window` and influence coupling `coupling`
    /// (`projection` other than the two Fourier ones gives the Fourier least squares).
    pub fn new(n: usize, window: usize, coupling: f64, projection: DmProjection) -> Self {
        let fft = Fft2::new(n, &mut FftPlanner::new());
        let gain_1d = |k: usize| {
            let u = signed_index(k, n) as f64 / n as f64;
            match projection {
                DmProjection::Deconvolution => 1.0 / transfer_1d(u, coupling),
                _ => fourier_ls_gain_1d(u, coupling),
            }
        };
        // Transposed layout: position `q·n + p` holds frequency row `p`, column `q`.
        let gain_t = (0..n * n)
            .map(|kt| gain_1d(kt % n) * gain_1d(kt / n))
            .collect();
        Self {
            scratch: fft.make_scratch(),
            fft,
            gain_t,
            buf: vec![Complex64::new(0.0, 0.0); n * n],
            out: vec![Complex64::new(0.0, 0.0); n * n],
            n,
            window,
        }
    }

    /// Commands at the DM's valid actuators into `a` (`n_side²`, row-major, zero elsewhere): the
    /// projection of the phase spectrum `spectrum_t` (transposed layout, as
    /// [`crate::reconstruct::Reconstructor::spectrum`]) times `scale` (metres per radian of the
    /// estimate, or 1 for radians).
    pub fn commands(
        &mut self,
        spectrum_t: &[Complex64],
        valid: &Array2<bool>,
        scale: f64,
        a: &mut [f64],
    ) {
        for ((b, s), g) in self.buf.iter_mut().zip(spectrum_t).zip(&self.gain_t) {
            *b = s * g;
        }
        self.fft
            .inverse_transposed(&mut self.buf, &mut self.out, &mut self.scratch);
        let side = valid.nrows();
        for ((k, l), &v) in valid.indexed_iter() {
            a[k * side + l] = if v {
                self.out[(k + self.window) * self.n + l + self.window].re * scale
            } else {
                0.0
            };
        }
    }
}

/// The DM as the loop's corrector: the commands are the `n_side²` actuator strokes (metres of
/// OPD, row-major, zero at invalid actuators); an increment is the frame's estimate projected on
/// the actuators ([`DmProjection`]); the residual is `turbulence − Σ aᵢ IFᵢ`.
pub struct DmCorrector {
    surface: DmSurface,
    fit: Option<(DmFit, FitWork)>,
    fourier: Option<FourierProjector>,
    increment: Vec<f64>,
}

/// A DM and the buffers of its surface: the residual `turbulence − Σ aᵢ IFᵢ` of commands, shared
/// by every corrector that drives a DM.
pub struct DmSurface {
    pub dm: Dm,
    pub scratch: Array2<f64>,
    surface_m: Array2<f64>,
}

impl DmSurface {
    pub fn new(dm: Dm) -> Self {
        let n = dm.pupil_px();
        Self {
            scratch: dm.make_scratch(),
            surface_m: Array2::zeros((n, n)),
            dm,
        }
    }

    /// `residual = turbulence − OPD_dm(commands)` (commands row-major `n_side²`, metres).
    pub fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        let n = self.dm.n_side;
        let a = ArrayView2::from_shape((n, n), commands).expect("n_side² commands");
        self.dm.opd_m(a, &mut self.scratch, &mut self.surface_m);
        ndarray::Zip::from(residual_m)
            .and(turbulence_m)
            .and(&self.surface_m)
            .for_each(|r, &t, &s| *r = t - s);
    }
}

impl DmCorrector {
    /// The corrector of `dm` fitting over the pupil transmission `pupil` (least squares), or
    /// projecting on the reconstructor's grid of `grid_n` points and window `window` (Fourier).
    pub fn new(
        dm: Dm,
        pupil: &Array2<f64>,
        projection: DmProjection,
        grid_n: usize,
        window: usize,
    ) -> Result<Self, ParamError> {
        let (fit, fourier) = match projection {
            DmProjection::LeastSquares => {
                let fit = DmFit::new(&dm, pupil, 1e-6)?;
                let work = fit.make_work(&dm);
                (Some((fit, work)), None)
            }
            DmProjection::CalibratedMvm => {
                return Err(ParamError {
                    field: "projection",
                    message: "the calibrated MVM is built by correct::calibration".into(),
                });
            }
            _ => {
                require(grid_n >= dm.n_side + window, "projection", || {
                    format!("the reconstruction grid ({grid_n}) does not hold the actuators")
                })?;
                (
                    None,
                    Some(FourierProjector::new(
                        grid_n,
                        window,
                        dm.coupling,
                        projection,
                    )),
                )
            }
        };
        Ok(Self {
            increment: vec![0.0; dm.n_side * dm.n_side],
            surface: DmSurface::new(dm),
            fit,
            fourier,
        })
    }

    pub fn dm(&self) -> &Dm {
        &self.surface.dm
    }
}

impl Corrector for DmCorrector {
    fn n_commands(&self) -> usize {
        self.increment.len()
    }

    fn increment<'e>(&'e mut self, estimate: &'e mut Estimate<'_>) -> &'e [f64] {
        let s = &mut self.surface;
        if let Some(f) = &mut self.fourier {
            let scale = estimate.opd_per_rad_m();
            f.commands(
                estimate.reconstructor().spectrum(),
                &s.dm.valid,
                scale,
                &mut self.increment,
            );
        } else if let Some((fit, work)) = &mut self.fit {
            let opd = estimate.pupil_opd_m();
            fit.fit_into(&s.dm, opd, &mut s.scratch, work, &mut self.increment);
        }
        &self.increment
    }

    fn residual(
        &mut self,
        commands: &[f64],
        turbulence_m: &Array2<f64>,
        residual_m: &mut Array2<f64>,
    ) {
        self.surface.residual(commands, turbulence_m, residual_m);
    }
}
