//! The Fourier reconstructor: extension → periodic condition → filter (Eq. 3) → mode removal →
//! phase on the grid and, Fourier-interpolated, on the pupil pixel grid.
//!
//! Plans, filters and masks are built once in [`FourierReconstructor::new`]; each frame works in a
//! caller-owned [`FourierScratch`] and allocates nothing.

use super::ReconError;
use super::extension::{Extension, edge_correction, hudgin_extension, periodic_condition};
use super::filters::{Mmse, ReconFilter};
use super::gerchberg::{
    GerchbergPlan, GerchbergProjector, GerchbergScratch, MaskIndex, Stop, gerchberg_extend_until,
};
use super::grid::ReconGrid;
use super::interpolate::{InterpolationScratch, PupilInterpolator};
use super::model::{ForwardModel, SampledModel};
use super::modes::{ModeRemoval, mode_filter};
use super::spectral::{MirrorFilter, pack};
use crate::fft::{Fft2, Fft2Scratch, Real, complex, real, transposed_index};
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
    pub spectrum: Vec<Complex<T>>,
    work: Vec<Complex<T>>,
    grid_out: Vec<Complex<T>>,
    gerchberg: GerchbergScratch<T>,
    fft: Fft2Scratch<T>,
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
    /// `(slope index in nL × nL, grid index in N × N)` of every valid lenslet.
    scatter: Vec<(usize, usize)>,
    fft: Fft2<T>,
    projector: GerchbergProjector<T>,
    /// Packed filter: `φ̃(k) = a(k)·Z(k) + b(k)·conj(Z(−k))` with `Z = DFT(s_x + i s_y)`, which equals
    /// `H(k)(R̃_x s̃_x + R̃_y s̃_y)/N²` (transposed layout).
    filter: MirrorFilter<T>,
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
        let fft = Fft2::new(n, &mut FftPlanner::new());
        let g = SampledModel::new(model, grid);
        let r = ReconFilter::new(grid, model, &g, config.mmse.as_ref(), config.antialias);
        let h = mode_filter(&config.modes, grid);
        let norm = 1.0 / (n * n) as f64;
        let i = Complex64::i();
        let (mut a, mut b) = (Vec::with_capacity(n * n), Vec::with_capacity(n * n));
        for kt in 0..n * n {
            let k = transposed_index(kt, n);
            let hk = h.as_ref().map_or(Complex64::new(1.0, 0.0), |h| h[k]);
            a.push(complex(hk * (r.rx[k] - i * r.ry[k]) * 0.5 * norm));
            b.push(complex(hk * (r.rx[k] + i * r.ry[k]) * 0.5 * norm));
        }
        let padded = grid.pad(valid);
        let mask: Vec<bool> = padded.iter().copied().collect();
        let mask_index = MaskIndex::new(&mask);
        let scatter = (0..nl * nl)
            .filter(|&k| valid[[k / nl, k % nl]])
            .map(|k| (k, (k / nl + w) * n + k % nl + w))
            .collect();
        Ok(Self {
            grid: grid.clone(),
            config: config.clone(),
            valid: valid.clone(),
            mask,
            mask_index,
            scatter,
            fft,
            projector: GerchbergProjector::new(&g),
            filter: MirrorFilter::new(&a, &b, n),
            interpolator: PupilInterpolator::new(grid, valid, config.pupil_samples_per_lenslet),
        })
    }

    pub fn grid(&self) -> &ReconGrid {
        &self.grid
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
            spectrum: vec![z; n * n],
            work: vec![z; n * n],
            grid_out: vec![z; n * n],
            gerchberg: GerchbergScratch::new(n),
            fft: self.fft.make_scratch(),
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
        let (nl, n) = (self.grid.n_lenslets, self.grid.n());
        assert!(
            sx.len() == nl * nl && sy.len() == nl * nl,
            "slopes must be nL×nL"
        );
        s.sx.fill(T::zero());
        s.sy.fill(T::zero());
        for &(k, g) in &self.scatter {
            s.sx[g] = sx[k];
            s.sy[g] = sy[k];
        }
        let done = match self.config.extension {
            Extension::None => 0,
            Extension::Hudgin => {
                hudgin_extension(&mut s.sx, &mut s.sy, &self.mask, n);
                0
            }
            Extension::Edge => {
                edge_correction(&mut s.sx, &mut s.sy, &self.mask, n);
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
                &GerchbergPlan {
                    mask: &self.mask_index,
                    projector: &self.projector,
                    fft: &self.fft,
                },
                &mut s.gerchberg,
                &mut s.fft,
            ),
        };
        if self.config.periodic {
            periodic_condition(&mut s.sx, &mut s.sy, n);
        }
        done
    }

    /// Full reconstruction of one frame: extension, then the phase spectrum in `s.spectrum`
    /// (one packed complex FFT of `s_x + i s_y`).
    pub fn reconstruct(&self, sx: &[T], sy: &[T], s: &mut FourierScratch<T>) {
        self.extend(sx, sy, s);
        self.spectrum_from_extended(s);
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
        self.spectrum_from_extended(s);
        done
    }

    /// Phase spectrum from the extended slopes already in `s.sx`, `s.sy`.
    pub fn spectrum_from_extended(&self, s: &mut FourierScratch<T>) {
        crate::simd::avx2(|| pack(&s.sx, &s.sy, &mut s.work));
        self.fft
            .forward_transposed(&mut s.work, &mut s.grid_out, &mut s.fft);
        self.filter.apply(&s.grid_out, &mut s.spectrum);
    }

    /// Reconstructed phase on the full `N × N` grid (lenslet corners), radians, not masked and with
    /// the piston of the filter (zero mean over the grid).
    pub fn phase_grid(&self, s: &mut FourierScratch<T>, out: &mut [T]) {
        self.grid_phase(s);
        for (o, z) in out.iter_mut().zip(&s.grid_out) {
            *o = z.re;
        }
    }

    /// `s.grid_out = IDFT(spectrum)` in normal layout; the spectrum is kept.
    fn grid_phase(&self, s: &mut FourierScratch<T>) {
        s.work.copy_from_slice(&s.spectrum);
        self.fft
            .inverse_transposed(&mut s.work, &mut s.grid_out, &mut s.fft);
    }

    /// Phase at the corners of the valid lenslets (in mask order), piston removed over them.
    pub fn phase_valid_points(&self, s: &mut FourierScratch<T>, out: &mut [T]) {
        self.grid_phase(s);
        for (o, &k) in out.iter_mut().zip(&self.mask_index.inside) {
            *o = s.grid_out[k].re;
        }
        remove_mean(out);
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

/// Subtracts the mean of a slice in place.
pub fn remove_mean<T: Real>(v: &mut [T]) {
    if v.is_empty() {
        return;
    }
    let m = v.iter().fold(T::zero(), |acc, &x| acc + x) / real(v.len() as f64);
    v.iter_mut().for_each(|x| *x = *x - m);
}
