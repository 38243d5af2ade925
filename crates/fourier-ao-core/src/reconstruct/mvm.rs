//! Dense matrix–vector-multiply (MVM) least-squares reconstructor, the baseline the paper's
//! operation count compares with (`N²` per frame, §3.3, Fig. 2).
//!
//! The interaction matrix is built from the same slope model as the Fourier reconstructor: column
//! `j` is the response of the filter's `G̃` (on the periodic `N × N` grid) to a unit phase at grid
//! point `j`; rows are the x then y slopes of the valid lenslets. The reconstructor is the
//! pseudo-inverse (thin SVD, relative tolerance `rcond`), computed once; each frame is one
//! dense product with faer.

use super::grid::ReconGrid;
use super::interpolate::{InterpolationScratch, PupilInterpolator};
use super::model::{ForwardModel, SampledModel};
use super::{ReconError, Reconstructor};
use crate::fft::{Fft2, Fft2Scratch};
use faer::{Accum, Mat, Par};
use ndarray::Array2;
use num_complex::Complex64;
use rustfft::FftPlanner;
use std::sync::Arc;

/// Which phase points the MVM solves for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhasePoints {
    /// Every point of the `N × N` grid (periodic square; for tests against the Fourier LS).
    FullGrid,
    /// Corners touched by a valid lenslet (four per lenslet), the usual SH/Fried MVM support.
    PupilCorners,
}

/// A planned MVM reconstructor `φ = R s`.
pub struct MvmReconstructor {
    /// `R`, `N_φ × 2N_s`, column-major (faer).
    pub matrix: Mat<f64>,
    /// Grid index of each phase unknown.
    pub phase_points: Vec<usize>,
    /// Grid index of each valid slope (x and y share them).
    pub slope_points: Vec<usize>,
}

/// Interaction matrix `G` (`2N_s × N_φ`) of a forward model restricted to the given points.
pub fn interaction_matrix(
    model: &dyn ForwardModel,
    grid: &ReconGrid,
    slope_points: &[usize],
    phase_points: &[usize],
) -> Mat<f64> {
    let n = grid.n();
    let g = SampledModel::new(model, grid);
    let fft = Fft2::new(n, &mut FftPlanner::new());
    let mut fs = fft.make_scratch();
    let ns = slope_points.len();
    let mut out = Mat::<f64>::zeros(2 * ns, phase_points.len());
    let mut bx = vec![Complex64::new(0.0, 0.0); n * n];
    let mut by = bx.clone();
    // Response to an impulse at grid point 0; other points follow by circular shift.
    let mut delta = vec![Complex64::new(0.0, 0.0); n * n];
    delta[0] = Complex64::new(1.0, 0.0);
    fft.forward(&mut delta, &mut fs);
    for k in 0..n * n {
        bx[k] = g.gx[k] * delta[k] / (n * n) as f64;
        by[k] = g.gy[k] * delta[k] / (n * n) as f64;
    }
    fft.inverse(&mut bx, &mut fs);
    fft.inverse(&mut by, &mut fs);
    for (j, &pj) in phase_points.iter().enumerate() {
        let (pr, pc) = (pj / n, pj % n);
        for (i, &si) in slope_points.iter().enumerate() {
            let (sr, sc) = (si / n, si % n);
            let k = ((sr + n - pr) % n) * n + (sc + n - pc) % n;
            out[(i, j)] = bx[k].re;
            out[(ns + i, j)] = by[k].re;
        }
    }
    out
}

impl MvmReconstructor {
    /// Least-squares MVM for the `nL × nL` valid mask padded on `grid`.
    pub fn new(
        model: &dyn ForwardModel,
        grid: &ReconGrid,
        valid: &Array2<bool>,
        points: PhasePoints,
        rcond: f64,
    ) -> Result<Self, ReconError> {
        let (nl, w, n) = (grid.n_lenslets, grid.window, grid.n());
        super::fourier::check_mask(grid, valid)?;
        let slope_points: Vec<usize> = (0..nl * nl)
            .filter(|&k| valid[[k / nl, k % nl]])
            .map(|k| (k / nl + w) * n + k % nl + w)
            .collect();
        let phase_points: Vec<usize> = match points {
            PhasePoints::FullGrid => (0..n * n).collect(),
            PhasePoints::PupilCorners => {
                let mut touched = vec![false; n * n];
                for &s in &slope_points {
                    let (r, c) = (s / n, s % n);
                    for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        touched[((r + dr) % n) * n + (c + dc) % n] = true;
                    }
                }
                (0..n * n).filter(|&k| touched[k]).collect()
            }
        };
        let g = interaction_matrix(model, grid, &slope_points, &phase_points);
        let matrix = pseudo_inverse(&g, rcond)?;
        Ok(Self {
            matrix,
            phase_points,
            slope_points,
        })
    }

    /// Wraps an arbitrary matrix of the true shape (for timing where the real one is impractical).
    pub fn from_matrix(matrix: Mat<f64>) -> Self {
        Self {
            matrix,
            phase_points: Vec::new(),
            slope_points: Vec::new(),
        }
    }

    /// Length of the slope vector (x then y).
    pub fn n_slopes(&self) -> usize {
        self.matrix.ncols()
    }

    /// Length of the phase vector.
    pub fn n_phase(&self) -> usize {
        self.matrix.nrows()
    }

    /// `φ = R s` (one dense product, single thread). `slopes` = x then y of the valid lenslets.
    pub fn apply(&self, slopes: &Mat<f64>, phase: &mut Mat<f64>) {
        faer::linalg::matmul::matmul(
            phase.as_mut(),
            Accum::Replace,
            self.matrix.as_ref(),
            slopes.as_ref(),
            1.0,
            Par::Seq,
        );
    }
}

/// Moore–Penrose pseudo-inverse by thin SVD, singular values below `rcond·σ_max` dropped.
pub fn pseudo_inverse(a: &Mat<f64>, rcond: f64) -> Result<Mat<f64>, ReconError> {
    truncated_pseudo_inverse(a, |_, s, smax| s > rcond * smax)
        .map(|t| t.0)
        .map_err(ReconError::Svd)
}

/// `V Σ⁻¹ Uᵀ` of the thin SVD of `a` over the modes `keep(j, σ_j, σ_max)` selects (faer orders
/// them by decreasing σ), the others' `1/σ` set to zero; with the singular values, largest first.
/// Shared by the slope-model MVM ([`pseudo_inverse`]) and the calibrated one.
pub fn truncated_pseudo_inverse(
    a: &Mat<f64>,
    keep: impl Fn(usize, f64, f64) -> bool,
) -> Result<(Mat<f64>, Vec<f64>), String> {
    let svd = a.thin_svd().map_err(|e| format!("{e:?}"))?;
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let smax = (0..s.nrows()).map(|i| s[i]).fold(0.0f64, f64::max);
    let mut vs = v.to_owned();
    for j in 0..s.nrows() {
        let inv = if keep(j, s[j], smax) { 1.0 / s[j] } else { 0.0 };
        for i in 0..vs.nrows() {
            vs[(i, j)] *= inv;
        }
    }
    Ok((&vs * u.transpose(), (0..s.nrows()).map(|i| s[i]).collect()))
}

/// The dense MVM as the loop's [`Reconstructor`]: slopes of the valid lenslets → phase at the
/// MVM's grid points → spectrum (one FFT) → the same pupil-grid interpolation as the Fourier
/// reconstructor.
pub struct MvmStage {
    mvm: Arc<MvmReconstructor>,
    grid: ReconGrid,
    valid: Array2<bool>,
    fft: Fft2,
    interpolator: PupilInterpolator,
    sx: Vec<f64>,
    sy: Vec<f64>,
    work: Vec<Complex64>,
    spectrum: Vec<Complex64>,
    fft_scratch: Fft2Scratch,
    interpolation: InterpolationScratch,
    input: Mat<f64>,
    output: Mat<f64>,
}

impl MvmStage {
    /// `samples_per_lenslet` of the pupil-grid output (≥ 1).
    pub fn new(
        mvm: Arc<MvmReconstructor>,
        grid: &ReconGrid,
        valid: &Array2<bool>,
        samples_per_lenslet: usize,
    ) -> Self {
        let n = grid.n();
        let fft = Fft2::new(n, &mut FftPlanner::new());
        let interpolator = PupilInterpolator::new(grid, valid, samples_per_lenslet);
        let z = Complex64::new(0.0, 0.0);
        Self {
            input: Mat::zeros(2 * mvm.slope_points.len(), 1),
            output: Mat::zeros(mvm.n_phase(), 1),
            mvm,
            grid: grid.clone(),
            valid: valid.clone(),
            fft_scratch: fft.make_scratch(),
            interpolation: interpolator.make_scratch(),
            fft,
            interpolator,
            sx: vec![0.0; n * n],
            sy: vec![0.0; n * n],
            work: vec![z; n * n],
            spectrum: vec![z; n * n],
        }
    }
}

impl Reconstructor for MvmStage {
    fn grid(&self) -> &ReconGrid {
        &self.grid
    }

    fn valid(&self) -> &Array2<bool> {
        &self.valid
    }

    fn reconstruct(&mut self, sx: &[f64], sy: &[f64]) {
        let (nl, w, n) = (self.grid.n_lenslets, self.grid.window, self.grid.n());
        self.sx.fill(0.0);
        self.sy.fill(0.0);
        let ns = self.mvm.slope_points.len();
        for (i, &k) in self.mvm.slope_points.iter().enumerate() {
            let (m, q) = (k / n - w, k % n - w);
            self.sx[k] = sx[m * nl + q];
            self.sy[k] = sy[m * nl + q];
            self.input[(i, 0)] = self.sx[k];
            self.input[(ns + i, 0)] = self.sy[k];
        }
        self.mvm.apply(&self.input, &mut self.output);
        self.work.fill(Complex64::new(0.0, 0.0));
        for (i, &k) in self.mvm.phase_points.iter().enumerate() {
            self.work[k] = Complex64::new(self.output[(i, 0)], 0.0);
        }
        self.fft
            .forward_transposed(&mut self.work, &mut self.spectrum, &mut self.fft_scratch);
        let norm = 1.0 / (n * n) as f64;
        self.spectrum.iter_mut().for_each(|z| *z *= norm);
    }

    fn phase_pupil(&mut self, out: &mut [f64]) {
        self.interpolator
            .interpolate(&self.spectrum, &mut self.interpolation, out);
    }

    fn spectrum(&self) -> &[Complex64] {
        &self.spectrum
    }

    fn extended_slopes(&self) -> (&[f64], &[f64]) {
        (&self.sx, &self.sy)
    }

    fn fresh(&self) -> Box<dyn Reconstructor> {
        Box::new(MvmStage::new(
            self.mvm.clone(),
            &self.grid,
            &self.valid,
            self.interpolator.side() / self.grid.n_lenslets,
        ))
    }
}
