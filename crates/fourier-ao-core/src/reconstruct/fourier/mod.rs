//! The Fourier reconstructor: extension → periodic condition → filter (Eq. 3) → mode removal →
//! phase on the grid and, Fourier-interpolated, on the pupil pixel grid.
//!
//! Plans, filters and masks are built once in [`FourierReconstructor::new`]; each frame works in a
//! caller-owned [`FourierScratch`] and allocates nothing.

use super::ReconError;
use super::extension::{
    Extension, MaskLines, Support, edge_correction_lines, hudgin_extension_lines,
    periodic_condition_within,
};
use super::filters::{Mmse, ReconFilter};
use super::gerchberg::{
    GerchbergIterate, GerchbergPlan, GerchbergProjector, GerchbergScratch, MaskIndex, Scattered,
    Stop, gerchberg_extend_until, gerchberg_real_scattered, gerchberg_transforms, runs,
};
use super::grid::ReconGrid;
use super::interpolate::{InterpolationScratch, PupilInterpolator};
use super::model::{ForwardModel, SampledModel};
use super::modes::{ModeRemoval, mode_filter};
use super::spectral::{MirrorFilter, pack};
use crate::aligned::AlignedVec;
use crate::fft::{
    Fft2, Fft2Scratch, HalfInverse, HalfInverseScratch, Real, RowOrder, complex, real,
    transposed_index,
};
use ndarray::Array2;
use num_complex::{Complex, Complex64};
use rustfft::FftPlanner;
use std::sync::Arc;

/// Per-frame buffers. After [`FourierReconstructor::reconstruct`], `sx`/`sy` hold the extended
/// slopes (`N × N`, radians) and `spectrum` the phase spectrum scaled so that the phase on the grid
/// is `Re(IDFT(spectrum))`, in the transposed layout of [`Fft2::forward_transposed`]
/// (`spectrum[q·N + p]` is frequency row `p`, column `q`).
#[derive(Clone)]
pub struct FourierScratch<T: Real = f64> {
    /// Extended x slopes, `N × N`, rad.
    pub sx: Vec<T>,
    /// Extended y slopes, `N × N`, rad.
    pub sy: Vec<T>,
    /// The phase spectrum, transposed layout.
    pub spectrum: AlignedVec<Complex<T>>,
    work: AlignedVec<Complex<T>>,
    grid_out: AlignedVec<Complex<T>>,
    gerchberg: GerchbergScratch<T>,
    fft: Fft2Scratch<T>,
    half_inverse: HalfInverseScratch<T>,
    /// Row and column sums of the edge correction (`2N`).
    line_sums: Vec<T>,
    /// The real phase on the grid (only the rows [`FourierReconstructor::phase_valid_points`] reads).
    grid_real: Vec<T>,
    interpolation: InterpolationScratch<T>,
}

/// A planned Fourier reconstructor for one grid, pupil, forward model and configuration, in
/// precision `T` (`f64`: the simulation; `f32`: the real-time path, filters rounded from their
/// `f64` values).
#[derive(Clone)]
pub struct FourierReconstructor<T: Real = f64> {
    grid: ReconGrid,
    config: FourierConfig,
    valid: Array2<bool>,
    mask: Vec<bool>,
    /// Inside/outside lists of `mask`; `inside` are the grid indices of the phase points of valid
    /// lenslets (their corners), in mask order.
    mask_index: MaskIndex,
    /// The cells whose measured slopes Gerchberg re-inserts each iteration, when not all the
    /// valid ones (OOMAO `GerchbergMask`): the others are measured once, then re-estimated.
    gerchberg_index: Option<MaskIndex>,
    /// Rows and columns of `mask` with valid cells (for the Hudgin and edge extensions).
    lines: MaskLines,
    /// Where the extension's output can be non-zero (the periodic condition sums over it).
    extended_support: Support,
    /// Rows of the grid where the extended slopes (periodic condition included) can be non-zero:
    /// the forward transform's first pass skips the others, whose transform is zero.
    forward_rows: Vec<std::ops::Range<usize>>,
    /// `(slope index in nL × nL, grid index in N × N)` of every valid lenslet.
    scatter: Vec<(usize, usize)>,
    /// `scatter` as runs `(slope index, grid index, length)` of consecutive cells (a row of the
    /// pupil is one or a few runs), copied as slices.
    scatter_runs: Vec<(usize, usize, usize)>,
    /// The runs of `scatter_runs` that the Gerchberg routine re-inserts each iteration (all, or
    /// the trusted lenslets of [`Self::with_gerchberg_mask`]).
    reinserted_runs: Vec<(usize, usize, usize)>,
    /// `mask_index.inside` as runs within one grid row each, `(row, column, point index, length)`.
    gather_row_runs: Vec<(usize, usize, usize, usize)>,
    fft: Fft2<T>,
    /// `Re(IDFT)` of the spectrum on the half plane, for the phase on the grid.
    half_inverse: HalfInverse<T>,
    projector: GerchbergProjector<T>,
    /// Packed filter: `φ̃(k) = a(k)·Z(k) + b(k)·conj(Z(−k))` with `Z = DFT(s_x + i s_y)`, which equals
    /// `H(k)(R̃_x s̃_x + R̃_y s̃_y)/N²` (transposed layout).
    filter: MirrorFilter<T>,
    /// The same filter followed by the projection on Hermitian spectra,
    /// `H(k) = ½(φ̃(k) + conj φ̃(−k))` (`Re` of the phase, done in the Fourier domain), on the half
    /// plane (transposed rows `q ≤ N/2`) only: `a' = ½(a + conj b(−k))`, `b' = ½(b + conj a(−k))`.
    half_filter: MirrorFilter<T>,
    /// The `a`, `b` of `filter` as built (`f64`, transposed layout), which
    /// [`Self::with_final_filter_factor`] scales.
    final_filter: Arc<(Vec<Complex64>, Vec<Complex64>)>,
    interpolator: PupilInterpolator<T>,
}

/// Checks a valid-lenslet mask against a grid.
pub fn check_mask(grid: &ReconGrid, valid: &Array2<bool>) -> Result<(), ReconError> {
    let nl = grid.n_lenslets;
    if valid.dim() != (nl, nl) {
        return Err(ReconError::MaskShape {
            rows: valid.nrows(),
            cols: valid.ncols(),
            n_lenslets: nl,
        });
    }
    if !valid.iter().any(|&v| v) {
        return Err(ReconError::EmptyMask);
    }
    Ok(())
}

mod config;
mod frame;
mod plan;

pub use config::FourierConfig;
pub use frame::remove_mean;
