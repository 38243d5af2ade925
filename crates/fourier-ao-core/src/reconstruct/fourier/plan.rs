//! Planning a Fourier reconstructor: masks, extension lines, transforms, filters and the
//! Gerchberg projector built once, and the per-frame scratch.

use super::*;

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
        let (filter, half_filter) = packed_filters(&a, &b, n);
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
            filter,
            half_filter,
            final_filter: Arc::new((a, b)),
            interpolator: PupilInterpolator::new(grid, valid, config.pupil_samples_per_lenslet),
        })
    }

    /// This plan with its final filter multiplied by `factor` (`N × N` in natural layout, row
    /// `f_y`, column `f_x`; real and even, `factor(k) = factor(−k)`), of the filter the plan was
    /// built with: optical-gain compensation `R/OG(f)` (reference `pyramid.md` §4). The Gerchberg
    /// projector is left as it is: a real factor per frequency does not change the range of the
    /// forward model it projects on.
    pub fn with_final_filter_factor(&self, factor: &[f64]) -> Self {
        let n = self.grid.n();
        assert_eq!(factor.len(), n * n, "a factor per grid cell");
        let (a, b) = &*self.final_filter;
        let scale = |v: &[Complex64]| -> Vec<Complex64> {
            (0..n * n)
                .map(|kt| v[kt] * factor[transposed_index(kt, n)])
                .collect()
        };
        let (filter, half_filter) = packed_filters(&scale(a), &scale(b), n);
        Self {
            filter,
            half_filter,
            ..self.clone()
        }
    }

    /// The reconstruction grid.
    pub fn grid(&self) -> &ReconGrid {
        &self.grid
    }

    /// Grid rows from the first to the last that holds phase points of valid lenslets (where the
    /// scattered slopes can be non-zero).
    pub(super) fn valid_rows(&self) -> std::ops::Range<usize> {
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

    /// Its configuration.
    pub fn config(&self) -> &FourierConfig {
        &self.config
    }

    /// The `nL × nL` valid-lenslet mask.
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

    /// Buffers for one frame.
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

/// The whole-plane filter of `a`, `b` (transposed layout) and its half-plane form followed by the
/// Hermitian projection, `a' = ½(a + conj b(−k))`, `b' = ½(b + conj a(−k))`.
fn packed_filters<T: Real>(
    a: &[Complex64],
    b: &[Complex64],
    n: usize,
) -> (MirrorFilter<T>, MirrorFilter<T>) {
    let mirror = |kt: usize| ((n - kt / n) % n) * n + (n - kt % n) % n;
    let h_rows = (n / 2 + 1) * n;
    let a_half: Vec<Complex<T>> = (0..h_rows)
        .map(|kt| complex((a[kt] + b[mirror(kt)].conj()) * 0.5))
        .collect();
    let b_half: Vec<Complex<T>> = (0..h_rows)
        .map(|kt| complex((b[kt] + a[mirror(kt)].conj()) * 0.5))
        .collect();
    let a: Vec<Complex<T>> = a.iter().map(|&z| complex(z)).collect();
    let b: Vec<Complex<T>> = b.iter().map(|&z| complex(z)).collect();
    (
        MirrorFilter::new(&a, &b, n),
        MirrorFilter::new(&a_half, &b_half, n),
    )
}
