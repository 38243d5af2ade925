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

/// Everything that defines one reconstructor besides its geometry and forward model.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierConfig {
    pub extension: Extension,
    /// Apply the periodic condition (Eq. 5) after the extension.
    pub periodic: bool,
    pub modes: ModeRemoval,
    /// Wiener term of Eq. 3; `None` is least squares (`γ = 0`).
    pub mmse: Option<Mmse>,
    /// Gain `k_A` of the anti-alias filter's aliasing term (`None`: no term; needs `mmse`).
    pub antialias: Option<f64>,
    /// Pupil samples per lenslet `P` of the phase on the pupil grid (OOMAO `interpolationFactor`).
    pub pupil_samples_per_lenslet: usize,
}

impl Default for FourierConfig {
    /// The paper's choice: Gerchberg extension, least squares, 6 pupil samples per lenslet.
    fn default() -> Self {
        Self {
            extension: Extension::Gerchberg {
                iterations: 2,
                iterate: super::gerchberg::GerchbergIterate::Complex,
            },
            periodic: true,
            modes: ModeRemoval::default(),
            mmse: None,
            antialias: None,
            pupil_samples_per_lenslet: 6,
        }
    }
}

impl FourierConfig {
    /// Checks the configuration against a grid and model: the constructor's own validation.
    pub fn validate(&self, grid: &ReconGrid, model: &dyn ForwardModel) -> Result<(), ReconError> {
        if self.extension == Extension::Edge && grid.window == 0 {
            return Err(ReconError::EdgeNeedsWindow);
        }
        if let Some(m) = &self.mmse
            && !m.is_valid()
        {
            return Err(ReconError::BadMmse(*m));
        }
        if let Some(gain) = self.antialias {
            let Some(m) = &self.mmse else {
                return Err(ReconError::AntialiasNeedsStatistics);
            };
            if !gain.is_finite() {
                return Err(ReconError::BadAliasingGain(gain));
            }
            if model
                .aliasing_terms(grid.pitch_m, 1.0, 1.0, m.r0_m, m.outer_scale_m)
                .is_none()
            {
                return Err(ReconError::AntialiasUnsupported);
            }
        }
        if self.pupil_samples_per_lenslet < 1 {
            return Err(ReconError::BadPupilSampling(self.pupil_samples_per_lenslet));
        }
        Ok(())
    }
}

/// Per-frame buffers. After [`FourierReconstructor::reconstruct`], `sx`/`sy` hold the extended
/// slopes (`N × N`, radians) and `spectrum` the phase spectrum scaled so that the phase on the grid
/// is `Re(IDFT(spectrum))`, in the transposed layout of [`Fft2::forward_transposed`]
/// (`spectrum[q·N + p]` is frequency row `p`, column `q`).
#[derive(Clone)]
pub struct FourierScratch<T: Real = f64> {
    pub sx: Vec<T>,
    pub sy: Vec<T>,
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

impl<T: Real> FourierReconstructor<T> {
    /// Builds plans and filters. `valid` is the `nL × nL` valid-lenslet mask; `model` the forward
    /// model the filters and the Gerchberg projector are built from.
    pub fn new(
        grid: &ReconGrid,
        valid: &Array2<bool>,
        model: &dyn ForwardModel,
        config: &FourierConfig,
    ) -> Result<Self, ReconError> {
        check_mask(grid, valid)?;
        config.validate(grid, model)?;
        let (nl, w, n) = (grid.n_lenslets, grid.window, grid.n());
        let mut planner = FftPlanner::new();
        let fft = Fft2::new(n, &mut planner);
        let half_inverse = HalfInverse::new(n, &mut planner);
        let g = SampledModel::new(model, grid);
        let r = ReconFilter::new(grid, model, &g, config.mmse.as_ref(), config.antialias);
        let h = mode_filter(&config.modes, grid);
        let norm = 1.0 / (n * n) as f64;
        let i = Complex64::i();
        let (mut a, mut b) = (Vec::with_capacity(n * n), Vec::with_capacity(n * n));
        for kt in 0..n * n {
            let k = transposed_index(kt, n);
            let hk = h.as_ref().map_or(Complex64::new(1.0, 0.0), |h| h[k]);
            a.push(hk * (r.rx[k] - i * r.ry[k]) * 0.5 * norm);
            b.push(hk * (r.rx[k] + i * r.ry[k]) * 0.5 * norm);
        }
        let mirror = |kt: usize| ((n - kt / n) % n) * n + (n - kt % n) % n;
        let h_rows = (n / 2 + 1) * n;
        let a_half: Vec<Complex<T>> = (0..h_rows)
            .map(|kt| complex((a[kt] + b[mirror(kt)].conj()) * 0.5))
            .collect();
        let b_half: Vec<Complex<T>> = (0..h_rows)
            .map(|kt| complex((b[kt] + a[mirror(kt)].conj()) * 0.5))
            .collect();
        let a: Vec<Complex<T>> = a.into_iter().map(complex).collect();
        let b: Vec<Complex<T>> = b.into_iter().map(complex).collect();
        let padded = grid.pad(valid);
        let mask: Vec<bool> = padded.iter().copied().collect();
        let mask_index = MaskIndex::new(&mask);
        let lines = MaskLines::new(&mask, n);
        let extended_support = match config.extension {
            Extension::None => lines.bounds().clone(),
            // One pseudo-slope beyond each end of each row and column.
            Extension::Edge => lines.bounds().grown(1, n),
            Extension::Hudgin | Extension::Gerchberg { .. } => Support::full(n),
        };
        let forward_rows = forward_rows(&extended_support.rows, config.periodic, n);
        let mut gather_row_runs = Vec::new();
        for (g, k, len) in runs(mask_index.inside.iter().copied().zip(0..)) {
            // A run split where it crosses into the next grid row.
            let mut at = 0;
            while at < len {
                let (row, col) = ((g + at) / n, (g + at) % n);
                let take = (n - col).min(len - at);
                gather_row_runs.push((row, col, k + at, take));
                at += take;
            }
        }
        let scatter: Vec<(usize, usize)> = (0..nl * nl)
            .filter(|&k| valid[[k / nl, k % nl]])
            .map(|k| (k, (k / nl + w) * n + k % nl + w))
            .collect();
        let scatter_runs = runs(scatter.iter().copied());
        Ok(Self {
            grid: grid.clone(),
            config: config.clone(),
            valid: valid.clone(),
            mask,
            mask_index,
            gerchberg_index: None,
            lines,
            extended_support,
            forward_rows,
            // Every measured slope is re-inserted until a Gerchberg mask says otherwise.
            reinserted_runs: scatter_runs.clone(),
            scatter_runs,
            gather_row_runs,
            scatter,
            fft,
            half_inverse,
            projector: GerchbergProjector::new(&g),
            filter: MirrorFilter::new(&a, &b, n),
            half_filter: MirrorFilter::new(&a_half, &b_half, n),
            interpolator: PupilInterpolator::new(grid, valid, config.pupil_samples_per_lenslet),
        })
    }

    pub fn grid(&self) -> &ReconGrid {
        &self.grid
    }

    /// Grid rows from the first to the last that holds phase points of valid lenslets (where the
    /// scattered slopes can be non-zero).
    fn valid_rows(&self) -> std::ops::Range<usize> {
        self.lines.bounds().rows.clone()
    }

    /// The reconstructor with a Gerchberg re-insertion mask `trusted` (`nL × nL`, a non-empty
    /// subset of the valid lenslets): each iteration re-inserts the measured slopes of the
    /// trusted lenslets only, so the other valid ones (partial, spider-touched) are re-estimated
    /// from their neighbours. The other extensions ignore it.
    pub fn with_gerchberg_mask(mut self, trusted: &Array2<bool>) -> Result<Self, ReconError> {
        let ok = trusted.dim() == self.valid.dim()
            && trusted.iter().any(|&t| t)
            && trusted.iter().zip(&self.valid).all(|(&t, &v)| v || !t);
        if !ok {
            return Err(ReconError::GerchbergMask);
        }
        let padded: Vec<bool> = self.grid.pad(trusted).iter().copied().collect();
        self.gerchberg_index = (padded != self.mask).then(|| MaskIndex::new(&padded));
        self.reinserted_runs = runs(self.scatter.iter().copied().filter(|&(_, g)| padded[g]));
        Ok(self)
    }

    pub fn config(&self) -> &FourierConfig {
        &self.config
    }

    pub fn valid(&self) -> &Array2<bool> {
        &self.valid
    }

    /// Padded `N × N` valid mask (row-major).
    pub fn mask(&self) -> &[bool] {
        &self.mask
    }

    /// Number of valid lenslets.
    pub fn n_valid(&self) -> usize {
        self.mask_index.inside.len()
    }

    /// Side of the pupil pixel grid, `nL·P`.
    pub fn pupil_side(&self) -> usize {
        self.interpolator.side()
    }

    /// The interpolation onto the pupil grid (shared with the MVM).
    pub fn interpolator(&self) -> &PupilInterpolator<T> {
        &self.interpolator
    }

    pub fn make_scratch(&self) -> FourierScratch<T> {
        let n = self.grid.n();
        let z = Complex::new(T::zero(), T::zero());
        FourierScratch {
            sx: vec![T::zero(); n * n],
            sy: vec![T::zero(); n * n],
            spectrum: AlignedVec::filled(z, n * n),
            work: AlignedVec::filled(z, n * n),
            grid_out: AlignedVec::filled(z, n * n),
            gerchberg: GerchbergScratch::new(n),
            fft: self.fft.make_scratch(),
            half_inverse: self.half_inverse.make_scratch(),
            grid_real: vec![T::zero(); n * n],
            line_sums: vec![T::zero(); 2 * n],
            interpolation: self.interpolator.make_scratch(),
        }
    }

    /// Pads the `nL × nL` slopes (zeros outside valid lenslets), extends them and applies the
    /// periodic condition if configured; the result is left in `s.sx`, `s.sy`.
    ///
    /// # Panics
    /// If the slices are not `nL²` long.
    pub fn extend(&self, sx: &[T], sy: &[T], s: &mut FourierScratch<T>) {
        self.extend_until(sx, sy, s, None);
    }

    /// [`Self::extend`], the Gerchberg iterations stopped by `stop` instead of the configured
    /// count (`None`: the configured count). Returns the Gerchberg iterations done (0 for the
    /// other extensions).
    pub fn extend_until(
        &self,
        sx: &[T],
        sy: &[T],
        s: &mut FourierScratch<T>,
        stop: Option<Stop>,
    ) -> usize {
        self.extend_with(sx, sy, s, stop, true)
    }

    /// [`Self::extend_until`]; `slopes_read = false` says that nothing will read the extended
    /// slopes in `s.sx`, `s.sy` (only the packed iterate, by [`Self::forward_extended`]): the real
    /// Gerchberg iterate without the periodic condition then works from `sx, sy` directly
    /// ([`gerchberg_real_scattered`]) and leaves `s.sx`, `s.sy` as they were.
    fn extend_with(
        &self,
        sx: &[T],
        sy: &[T],
        s: &mut FourierScratch<T>,
        stop: Option<Stop>,
        slopes_read: bool,
    ) -> usize {
        let (nl, n) = (self.grid.n_lenslets, self.grid.n());
        assert!(
            sx.len() == nl * nl && sy.len() == nl * nl,
            "slopes must be nL×nL"
        );
        s.gerchberg.take_packed();
        if let Extension::Gerchberg {
            iterations,
            iterate: GerchbergIterate::Real,
        } = self.config.extension
            && !slopes_read
            && !self.config.periodic
        {
            let src = Scattered {
                x: sx,
                y: sy,
                all: &self.scatter_runs,
                zero_runs: &self.mask_index.outside_runs,
                reinserted: &self.reinserted_runs,
            };
            let stop = stop.unwrap_or(Stop::After(iterations));
            let plan = self.gerchberg_plan();
            return gerchberg_real_scattered(&src, stop, &plan, &mut s.gerchberg, &mut s.fft);
        }
        // The loops of the extensions compiled for AVX2 where the CPU has it (same results).
        crate::simd::avx2(
            #[inline(always)]
            || {
                s.sx.fill(T::zero());
                s.sy.fill(T::zero());
                for &(k, g, len) in &self.scatter_runs {
                    copy_run(&mut s.sx[g..g + len], &sx[k..k + len]);
                    copy_run(&mut s.sy[g..g + len], &sy[k..k + len]);
                }
                let done = match self.config.extension {
                    Extension::None => 0,
                    Extension::Hudgin => {
                        hudgin_extension_lines(&mut s.sx, &mut s.sy, &self.lines);
                        0
                    }
                    Extension::Edge => {
                        edge_correction_lines(&mut s.sx, &mut s.sy, &self.lines, &mut s.line_sums);
                        0
                    }
                    Extension::Gerchberg {
                        iterations,
                        iterate,
                    } => gerchberg_extend_until(
                        &mut s.sx,
                        &mut s.sy,
                        stop.unwrap_or(Stop::After(iterations)),
                        iterate,
                        &self.gerchberg_plan(),
                        &mut s.gerchberg,
                        &mut s.fft,
                    ),
                };
                if self.config.periodic {
                    periodic_condition_within(&mut s.sx, &mut s.sy, n, &self.extended_support);
                }
                done
            },
        )
    }

    /// What the Gerchberg routine needs of this reconstructor.
    fn gerchberg_plan(&self) -> GerchbergPlan<'_, T> {
        GerchbergPlan {
            mask: self.gerchberg_index.as_ref().unwrap_or(&self.mask_index),
            input_rows: self.valid_rows(),
            projector: &self.projector,
            fft: &self.fft,
        }
    }

    /// Full reconstruction of one frame: extension, then the phase spectrum in `s.spectrum`
    /// (one packed complex FFT of `s_x + i s_y`).
    pub fn reconstruct(&self, sx: &[T], sy: &[T], s: &mut FourierScratch<T>) {
        self.extend(sx, sy, s);
        self.spectrum_after_extend(s);
    }

    /// [`Self::reconstruct`] with the Gerchberg iterations stopped by `stop` (for example at
    /// convergence, for a single frame); returns the iterations done.
    pub fn reconstruct_until(
        &self,
        sx: &[T],
        sy: &[T],
        s: &mut FourierScratch<T>,
        stop: Stop,
    ) -> usize {
        let done = self.extend_until(sx, sy, s, Some(stop));
        self.spectrum_after_extend(s);
        done
    }

    /// `s.grid_out = DFT(s_x + i s_y)` of the extended slopes (transposed layout, its rows past
    /// `n/2` in `order`), the rows outside `rows` being zero.
    fn forward_packed(
        &self,
        s: &mut FourierScratch<T>,
        rows: &[std::ops::Range<usize>],
        order: RowOrder,
    ) {
        crate::simd::avx2(
            #[inline(always)]
            || pack(&s.sx, &s.sy, &mut s.work),
        );
        // In place, then swapped in (one plane streamed instead of two).
        self.fft
            .forward_transposed_rows_in_place(&mut s.work, &mut s.fft, rows, order);
        std::mem::swap(&mut s.work, &mut s.grid_out);
    }

    /// [`Self::forward_packed`] right after [`Self::extend`]: the rows that the extension leaves
    /// at zero skip the first pass, and the real Gerchberg iterate, which already holds
    /// `s_x + i s_y` packed, is transformed as it is (its periodic cells re-packed).
    fn forward_extended(&self, s: &mut FourierScratch<T>, order: RowOrder) {
        if !s.gerchberg.take_packed() {
            return self.forward_packed(s, &self.forward_rows, order);
        }
        let (n, z) = (self.grid.n(), &mut s.gerchberg.ex);
        if self.config.periodic {
            // The periodic condition wrote s_x's last column and s_y's last row.
            for k in (n - 1..n * n).step_by(n).chain((n - 1) * n..n * n) {
                z[k] = Complex::new(s.sx[k], s.sy[k]);
            }
        }
        // The iterate is consumed (take_packed): transformed in place and swapped in.
        self.fft
            .forward_transposed_rows_in_place(z, &mut s.fft, &self.forward_rows, order);
        std::mem::swap(&mut s.gerchberg.ex, &mut s.grid_out);
    }

    /// [`Self::spectrum_from_extended`] right after [`Self::extend`] ([`Self::forward_extended`]).
    fn spectrum_after_extend(&self, s: &mut FourierScratch<T>) {
        self.forward_extended(s, RowOrder::Natural);
        self.filter.apply(&s.grid_out, &mut s.spectrum);
    }

    /// Phase spectrum from the extended slopes already in `s.sx`, `s.sy`.
    pub fn spectrum_from_extended(&self, s: &mut FourierScratch<T>) {
        let all = 0..self.grid.n();
        self.forward_packed(s, std::slice::from_ref(&all), RowOrder::Natural);
        self.filter.apply(&s.grid_out, &mut s.spectrum);
    }

    /// Reconstructed phase on the full `N × N` grid (lenslet corners), radians, not masked and with
    /// the piston of the filter (zero mean over the grid): `Re(IDFT(spectrum))`, computed on the
    /// half plane ([`HalfInverse`]).
    pub fn phase_grid(&self, s: &mut FourierScratch<T>, out: &mut [T]) {
        let n = self.grid.n();
        self.half_inverse
            .re_idft_rows(&s.spectrum, 0..n, out, &mut s.half_inverse);
    }

    /// Phase at the corners of the valid lenslets (in mask order), piston removed over them; only
    /// the grid rows that hold such corners are transformed.
    pub fn phase_valid_points(&self, s: &mut FourierScratch<T>, out: &mut [T]) {
        self.half_inverse.re_idft_rows(
            &s.spectrum,
            self.valid_rows(),
            &mut s.grid_real,
            &mut s.half_inverse,
        );
        self.gather_valid(&s.grid_real, out);
    }

    /// The grid phase at the valid corners, piston removed over them.
    fn gather_valid(&self, grid: &[T], out: &mut [T]) {
        let n = self.grid.n();
        for &(row, col, k, len) in &self.gather_row_runs {
            copy_run(
                &mut out[k..k + len],
                &grid[row * n + col..row * n + col + len],
            );
        }
        remove_mean(out);
    }

    /// One frame from slopes to the phase at the valid lenslets' corners (in mask order, piston
    /// removed over them), the path of a real-time controller: extension, one packed forward
    /// transform, the filter evaluated only on the half plane of the (Hermitian) real phase, and
    /// the half-plane inverse of the rows that hold valid corners. The same values as
    /// [`Self::reconstruct`] then [`Self::phase_valid_points`] up to rounding; `s.spectrum` is not
    /// written (the pupil-grid and spectrum outputs need [`Self::reconstruct`]), nor, with the
    /// real Gerchberg iterate and no periodic condition, the extended slopes `s.sx`, `s.sy` (the
    /// iterate is packed straight from `sx, sy` and transformed as it is).
    pub fn reconstruct_valid_points(
        &self,
        sx: &[T],
        sy: &[T],
        s: &mut FourierScratch<T>,
        out: &mut [T],
    ) {
        // The periodic condition reads the extended slopes back from s.sx, s.sy.
        self.extend_with(sx, sy, s, None, self.config.periodic);
        // The spectrum's rows past n/2 in mirror order: the half-plane filter reads each cell's
        // mirror in step with it.
        self.forward_extended(s, RowOrder::Mirror);
        let (z, filter) = (&s.grid_out, &self.half_filter);
        let (n, first) = (self.grid.n(), self.valid_rows().start);
        assert!(out.len() == self.n_valid(), "one output per valid point");
        self.half_inverse.idft_row_pairs_of_half(
            |half| filter.apply_from_mirror_order(z, half),
            self.valid_rows(),
            &mut s.half_inverse,
            // The valid corners straight from the transformed row pairs (the rows not written out).
            |pairs| {
                crate::simd::avx2(
                    #[inline(always)]
                    || {
                        for &(row, col, k, len) in &self.gather_row_runs {
                            let (j, odd) = ((row - first) / 2, (row - first) % 2 == 1);
                            let w = &pairs[j * n + col..j * n + col + len];
                            let o = &mut out[k..k + len];
                            if odd {
                                o.iter_mut().zip(w).for_each(|(o, w)| *o = w.im);
                            } else {
                                o.iter_mut().zip(w).for_each(|(o, w)| *o = w.re);
                            }
                        }
                        remove_mean(out);
                    },
                )
            },
        );
    }

    /// The transforms alone of one [`Self::reconstruct_valid_points`] frame — the Gerchberg
    /// iterations' 2-D transforms, the forward transform of the slopes, the half-plane inverse —
    /// on whatever the buffers hold (a fresh scratch holds zeros): the bench times it beside the
    /// frame to split the frame into transforms (row FFTs and transposes) and everything else.
    pub fn frame_transforms(&self, s: &mut FourierScratch<T>) {
        if let Extension::Gerchberg {
            iterations,
            iterate,
        } = self.config.extension
        {
            gerchberg_transforms(
                iterations,
                iterate,
                self.valid_rows(),
                &self.fft,
                &mut s.gerchberg,
                &mut s.fft,
            );
        }
        self.fft.forward_transposed_rows_in_place(
            &mut s.work,
            &mut s.fft,
            &self.forward_rows,
            RowOrder::Mirror,
        );
        self.half_inverse
            .transforms_only(self.valid_rows().len(), &mut s.half_inverse);
    }

    /// Fourier-interpolated phase on the `nL·P × nL·P` pupil pixel grid, pixel centres at
    /// `(j + ½)·d/P` from the pupil's corner; piston removed over the pixels of valid lenslets.
    pub fn phase_pupil(&self, s: &mut FourierScratch<T>, out: &mut [T]) {
        self.interpolator
            .interpolate(&s.spectrum, &mut s.interpolation, out);
    }

    /// The frame's tip and tilt: the mean x and y slopes over the valid lenslets (radians across
    /// `d`). Fourier reconstructors usually take them out before the reconstruction and add the
    /// plane back after (`add_tip_tilt_*`), since an extension that closes rows and columns
    /// (periodic condition, edge correction) removes the mean slope with the aperture's edge.
    pub fn mean_slopes(&self, sx: &[T], sy: &[T]) -> (T, T) {
        let n = real::<T>(self.scatter.len() as f64);
        let (x, y) = self
            .scatter
            .iter()
            .fold((T::zero(), T::zero()), |(a, b), &(k, _)| {
                (a + sx[k], b + sy[k])
            });
        (x / n, y / n)
    }

    /// Adds the plane of slopes `(mx, my)` (radians across `d`) to a pupil-grid phase and removes
    /// the piston over the valid lenslets' pixels again.
    pub fn add_tip_tilt_pupil(&self, out: &mut [T], mx: T, my: T) {
        let side = self.pupil_side();
        let p = real::<T>(self.interpolator.samples_per_lenslet() as f64);
        let half = real::<T>(0.5);
        for (k, v) in out.iter_mut().enumerate() {
            let (i, j) = (real::<T>((k / side) as f64), real::<T>((k % side) as f64));
            *v = *v + mx * (j + half) / p + my * (i + half) / p;
        }
        self.interpolator.remove_piston(out);
    }

    /// Adds the plane of slopes `(mx, my)` to a grid phase (corner `(m, n)` at
    /// `((n − window) d, (m − window) d)`).
    pub fn add_tip_tilt_grid(&self, out: &mut [T], mx: T, my: T) {
        let (n, w) = (self.grid.n(), self.grid.window as f64);
        for (k, v) in out.iter_mut().enumerate() {
            let (m, q) = (real::<T>((k / n) as f64 - w), real::<T>((k % n) as f64 - w));
            *v = *v + mx * q + my * m;
        }
    }

    /// Convenience: reconstruct and return the pupil-grid phase as an array.
    pub fn reconstruct_pupil(&self, sx: &Array2<T>, sy: &Array2<T>) -> Array2<T> {
        let mut s = self.make_scratch();
        let side = self.pupil_side();
        let sx = sx.as_standard_layout();
        let sy = sy.as_standard_layout();
        self.reconstruct(sx.as_slice().unwrap(), sy.as_slice().unwrap(), &mut s);
        let mut out = Array2::from_elem((side, side), T::zero());
        self.phase_pupil(&mut s, out.as_slice_mut().unwrap());
        out
    }
}

/// The rows of the extended slopes that can be non-zero: those of the extension's support and,
/// with the periodic condition, the last row (`s_y`'s closing row; `s_x`'s closing column lies in
/// the support's rows), as ascending disjoint ranges.
fn forward_rows(
    support: &std::ops::Range<usize>,
    periodic: bool,
    n: usize,
) -> Vec<std::ops::Range<usize>> {
    let mut rows = vec![support.clone()];
    if periodic && support.end < n {
        if support.end == n - 1 {
            rows[0].end = n;
        } else {
            rows.push(n - 1..n);
        }
    }
    rows
}

/// `dst.copy_from_slice(src)` for the short runs of a pupil row (tens of elements), in blocks of
/// eight moved inline: `copy_from_slice` calls `memmove` for every run, whose call costs more than
/// the copy here (80 runs per 40 × 40 frame).
#[inline(always)]
fn copy_run<T: Copy>(dst: &mut [T], src: &[T]) {
    assert!(dst.len() == src.len(), "copy_run: lengths");
    let (mut d, mut s) = (dst.chunks_exact_mut(8), src.chunks_exact(8));
    for (d, s) in (&mut d).zip(&mut s) {
        let s: &[T; 8] = s.try_into().expect("a chunk of eight");
        d.copy_from_slice(s);
    }
    for (d, s) in d.into_remainder().iter_mut().zip(s.remainder()) {
        *d = *s;
    }
}

/// Subtracts the mean of a slice in place (the sum in eight interleaved partial sums: a vector
/// loop instead of one chain of dependent additions).
#[inline(always)]
pub fn remove_mean<T: Real>(v: &mut [T]) {
    if v.is_empty() {
        return;
    }
    let mut acc = [T::zero(); 8];
    let mut chunks = v.chunks_exact(8);
    for c in &mut chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a = *a + x;
        }
    }
    let tail = chunks.remainder().iter().fold(T::zero(), |s, &x| s + x);
    let sum = acc.iter().fold(tail, |s, &x| s + x);
    let m = sum / real(v.len() as f64);
    v.iter_mut().for_each(|x| *x = *x - m);
}
