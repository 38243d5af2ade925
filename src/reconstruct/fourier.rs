//! The Fourier reconstructor: extension → periodic condition → filter (Eq. 3) → mode removal →
//! phase on the grid and, Fourier-interpolated, on the pupil pixel grid.
//!
//! Plans, filters and masks are built once in [`FourierReconstructor::new`]; each frame works in a
//! caller-owned [`FourierScratch`] and allocates nothing.

use super::ReconError;
use super::extension::{
    Extension, GerchbergIterate, GerchbergPlan, GerchbergProjector, GerchbergScratch, MaskIndex,
    MirrorFilter, edge_correction, gerchberg_extend, hudgin_extension, pack, periodic_condition,
};
use super::filters::{FilterKind, ForwardModel, Mmse, ReconFilter};
use super::grid::ReconGrid;
use super::modes::{ModeRemoval, mode_filter};
use super::mvm::MvmReconstructor;
use crate::fft::{Fft2, Fft2Scratch, Real, complex, fft_position, real, transposed_index};
use ndarray::Array2;
use num_complex::{Complex, Complex64};
use rustfft::Fft;
use rustfft::FftPlanner;
use std::f64::consts::PI;
use std::sync::Arc;

/// Everything that defines one reconstructor besides its geometry.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FourierConfig {
    pub filter: FilterKind,
    pub extension: Extension,
    /// Apply the periodic condition (Eq. 5) after the extension.
    pub periodic: bool,
    pub modes: ModeRemoval,
    /// Wiener term of Eq. 3; `None` is least squares (`γ = 0`).
    pub mmse: Option<Mmse>,
    /// Gain `k_A` of the aliasing term (anti-alias filter only).
    pub aliasing_gain: f64,
    /// Complex (reference code) or real (packed) Gerchberg iterate.
    #[serde(default)]
    pub gerchberg_iterate: GerchbergIterate,
}

impl Default for FourierConfig {
    /// The paper's choice: Rigaut filter, Gerchberg extension, least squares.
    fn default() -> Self {
        Self {
            filter: FilterKind::Rigaut,
            extension: Extension::Gerchberg { iterations: 2 },
            periodic: true,
            modes: ModeRemoval::default(),
            mmse: None,
            aliasing_gain: 1.0,
            gerchberg_iterate: GerchbergIterate::Complex,
        }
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
    /// Rows `0..=N/2` of the zero-padded spectrum after the row transforms (`(N/2 + 1) × nh`).
    hr_rows: Vec<Complex<T>>,
    /// The `nL·P` needed columns, transposed and packed in pairs (`nL·P/2 × nh`).
    hr_cols: Vec<Complex<T>>,
    hr_scratch: Vec<Complex<T>>,
    mvm_in: faer::Mat<f64>,
    mvm_out: faer::Mat<f64>,
}

/// A planned Fourier reconstructor for one grid, pupil and configuration, in precision `T`
/// (`f64`: the simulation; `f32`: the real-time path, filters rounded from their `f64` values).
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
    /// Inverse 1-D FFT of the interpolation size `nh = N·P`.
    ifft_hr: Arc<dyn Fft<T>>,
    projector: GerchbergProjector<T>,
    /// Packed filter: `φ̃(k) = a(k)·Z(k) + b(k)·conj(Z(−k))` with `Z = DFT(s_x + i s_y)`, which equals
    /// `H(k)(R̃_x s̃_x + R̃_y s̃_y)/N²` (transposed layout).
    filter: MirrorFilter<T>,
    /// Half-pixel shift onto pupil pixel centres, `e^{2πi(f_x+f_y)d/(2P)}` (symmetric in the axes,
    /// so one array serves both layouts).
    hr_shift: Vec<Complex<T>>,
    /// Pupil-grid indices of the pixels of valid lenslets.
    valid_pixels: Vec<usize>,
    /// Optional dense MVM core replacing extension + filter; the phase it returns at its grid
    /// points is Fourier-interpolated to the pupil grid like the Fourier reconstruction.
    mvm: Option<Arc<MvmReconstructor>>,
}

impl<T: Real> FourierReconstructor<T> {
    /// Builds plans and filters. `valid` is the `nL × nL` valid-lenslet mask.
    pub fn new(
        grid: &ReconGrid,
        valid: &Array2<bool>,
        config: &FourierConfig,
    ) -> Result<Self, ReconError> {
        let (nl, w, n) = (grid.n_lenslets, grid.window, grid.n());
        if valid.dim() != (nl, nl) {
            return Err(ReconError::Invalid(format!(
                "valid-lenslet mask is {}×{}, expected {nl}×{nl}",
                valid.nrows(),
                valid.ncols()
            )));
        }
        if !valid.iter().any(|&v| v) {
            return Err(ReconError::Invalid(
                "valid-lenslet mask has no valid lenslet".into(),
            ));
        }
        if config.extension == Extension::Edge && w == 0 {
            return Err(ReconError::Invalid(
                "edge correction needs an extension window ≥ 1".into(),
            ));
        }
        if let Some(m) = &config.mmse {
            let ok = m.gamma >= 0.0
                && m.gamma.is_finite()
                && m.noise_var_rad2 >= 0.0
                && m.noise_var_rad2.is_finite()
                && m.r0_m > 0.0
                && m.outer_scale_m > 0.0;
            if !ok {
                return Err(ReconError::Invalid(format!(
                    "MMSE needs γ ≥ 0, noise variance ≥ 0, r0 > 0 and L0 > 0, got {m:?}"
                )));
            }
        } else if config.filter == FilterKind::Antialias {
            return Err(ReconError::Invalid(
                "the anti-alias filter needs r0 and L0 (give the MMSE statistics)".into(),
            ));
        }
        let mut planner = FftPlanner::new();
        let fft = Fft2::new(n, &mut planner);
        let ifft_hr = planner.plan_fft_inverse(n * grid.pixels_per_lenslet);
        let g = ForwardModel::new(config.filter, grid);
        let r = ReconFilter::new(
            config.filter,
            grid,
            &g,
            config.mmse.as_ref(),
            config.aliasing_gain,
        );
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
        let delta = grid.pitch_m / (2.0 * grid.pixels_per_lenslet as f64);
        let mut hr_shift = Vec::with_capacity(n * n);
        for p in 0..n {
            for q in 0..n {
                let f = grid.freq_per_m(p) + grid.freq_per_m(q);
                hr_shift.push(complex(Complex64::from_polar(1.0, 2.0 * PI * f * delta)));
            }
        }
        let padded = grid.pad(valid);
        let mask: Vec<bool> = padded.iter().copied().collect();
        let mask_index = MaskIndex::new(&mask);
        let scatter = (0..nl * nl)
            .filter(|&k| valid[[k / nl, k % nl]])
            .map(|k| (k, (k / nl + w) * n + k % nl + w))
            .collect();
        let p = grid.pixels_per_lenslet;
        let npx = nl * p;
        let valid_pixels = (0..npx * npx)
            .filter(|&k| valid[[(k / npx) / p, (k % npx) / p]])
            .collect();
        Ok(Self {
            grid: grid.clone(),
            config: config.clone(),
            valid: valid.clone(),
            mask,
            mask_index,
            scatter,
            fft,
            ifft_hr,
            projector: GerchbergProjector::new(&g),
            filter: MirrorFilter::new(&a, &b, n),
            hr_shift,
            valid_pixels,
            mvm: None,
        })
    }

    /// Replaces the Fourier core by a dense MVM built on the same grid (see [`MvmReconstructor`]).
    pub fn with_mvm(mut self, mvm: MvmReconstructor) -> Self {
        self.mvm = Some(Arc::new(mvm));
        self
    }

    /// MVM core: slopes of the valid lenslets → phase at the MVM's grid points → spectrum.
    fn reconstruct_mvm(
        &self,
        mvm: &MvmReconstructor,
        sx: &[T],
        sy: &[T],
        s: &mut FourierScratch<T>,
    ) {
        let (nl, w, n) = (self.grid.n_lenslets, self.grid.window, self.grid.n());
        s.sx.fill(T::zero());
        s.sy.fill(T::zero());
        let ns = mvm.slope_points.len();
        if s.mvm_in.nrows() != 2 * ns {
            s.mvm_in = faer::Mat::zeros(2 * ns, 1);
            s.mvm_out = faer::Mat::zeros(mvm.n_phase(), 1);
        }
        for (i, &k) in mvm.slope_points.iter().enumerate() {
            let (m, q) = (k / n - w, k % n - w);
            s.sx[k] = sx[m * nl + q];
            s.sy[k] = sy[m * nl + q];
            s.mvm_in[(i, 0)] = s.sx[k].to_f64().expect("finite");
            s.mvm_in[(ns + i, 0)] = s.sy[k].to_f64().expect("finite");
        }
        mvm.apply(&s.mvm_in, &mut s.mvm_out);
        s.work.fill(Complex::new(T::zero(), T::zero()));
        for (i, &k) in mvm.phase_points.iter().enumerate() {
            s.work[k] = Complex::new(real(s.mvm_out[(i, 0)]), T::zero());
        }
        self.fft
            .forward_transposed(&mut s.work, &mut s.spectrum, &mut s.fft);
        let norm: T = real(1.0 / (n * n) as f64);
        s.spectrum.iter_mut().for_each(|z| *z = *z * norm);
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
        self.grid.n_lenslets * self.grid.pixels_per_lenslet
    }

    pub fn make_scratch(&self) -> FourierScratch<T> {
        let n = self.grid.n();
        let nh = n * self.grid.pixels_per_lenslet;
        let side = self.pupil_side();
        let z = Complex::new(T::zero(), T::zero());
        FourierScratch {
            sx: vec![T::zero(); n * n],
            sy: vec![T::zero(); n * n],
            spectrum: vec![z; n * n],
            work: vec![z; n * n],
            grid_out: vec![z; n * n],
            gerchberg: GerchbergScratch::new(n),
            fft: self.fft.make_scratch(),
            hr_rows: vec![z; (n / 2 + 1) * nh],
            hr_cols: vec![z; side / 2 * nh],
            hr_scratch: vec![z; self.ifft_hr.get_inplace_scratch_len()],
            mvm_in: faer::Mat::zeros(0, 1),
            mvm_out: faer::Mat::zeros(0, 1),
        }
    }

    /// Pads the `nL × nL` slopes (zeros outside valid lenslets), extends them and applies the
    /// periodic condition if configured; the result is left in `s.sx`, `s.sy`.
    ///
    /// # Panics
    /// If the slices are not `nL²` long.
    pub fn extend(&self, sx: &[T], sy: &[T], s: &mut FourierScratch<T>) {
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
        match self.config.extension {
            Extension::None => {}
            Extension::Hudgin => hudgin_extension(&mut s.sx, &mut s.sy, &self.mask, n),
            Extension::Edge => edge_correction(&mut s.sx, &mut s.sy, &self.mask, n),
            Extension::Gerchberg { iterations } => gerchberg_extend(
                &mut s.sx,
                &mut s.sy,
                iterations,
                self.config.gerchberg_iterate,
                &GerchbergPlan {
                    mask: &self.mask_index,
                    projector: &self.projector,
                    fft: &self.fft,
                },
                &mut s.gerchberg,
                &mut s.fft,
            ),
        }
        if self.config.periodic {
            periodic_condition(&mut s.sx, &mut s.sy, n);
        }
    }

    /// Full reconstruction of one frame: extension, then the phase spectrum in `s.spectrum`
    /// (one packed complex FFT of `s_x + i s_y`).
    pub fn reconstruct(&self, sx: &[T], sy: &[T], s: &mut FourierScratch<T>) {
        if let Some(mvm) = &self.mvm {
            return self.reconstruct_mvm(mvm, sx, sy, s);
        }
        self.extend(sx, sy, s);
        self.spectrum_from_extended(s);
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
        let (n, w, p) = (
            self.grid.n(),
            self.grid.window,
            self.grid.pixels_per_lenslet,
        );
        let nh = n * p;
        let side = self.pupil_side();
        let off = w * p;
        assert_eq!(out.len(), side * side, "pupil phase must be (nL·P)²");
        // Zero-padded interpolation `Re(IDFT_nh(E))`, `E = embed(φ̃·shift)`, computed as the
        // IDFT of the Hermitian part `E_h(k) = ½(E(k) + conj(E(−k)))` (equal to it: Re takes the
        // Hermitian part; only the Nyquist lines are not Hermitian already). Its sparsity and
        // symmetry: only rows |u| ≤ N/2 are non-zero and rows −u are conjugates of rows u
        // (N/2 + 1 row transforms); every pupil column is Hermitian, so two real columns share one
        // complex transform (nL·P/2 column transforms) — instead of 2·nh transforms of the square.
        let h = (n / 2) as i64;
        let zero = Complex::new(T::zero(), T::zero());
        let half: T = real(0.5);
        let x = |u: i64, v: i64| -> Complex<T> {
            if u < -h || u >= h || v < -h || v >= h {
                return zero;
            }
            let k = fft_position(v, n) * n + fft_position(u, n); // transposed layout
            s.spectrum[k] * self.hr_shift[k]
        };
        s.hr_rows.fill(zero);
        for u in 0..=h {
            let row = &mut s.hr_rows[u as usize * nh..(u as usize + 1) * nh];
            for v in -h..=h {
                row[fft_position(v, nh)] = (x(u, v) + x(-u, -v).conj()) * half;
            }
        }
        self.ifft_hr
            .process_with_scratch(&mut s.hr_rows, &mut s.hr_scratch);
        let t = |u: i64, col: usize| -> Complex<T> {
            let z = s.hr_rows[u.unsigned_abs() as usize * nh + col];
            if u >= 0 { z } else { z.conj() }
        };
        // N = nL + 2n is even, so nL and the pupil side nL·P are even: columns pair up exactly.
        let pairs = side / 2;
        s.hr_cols.fill(zero);
        let i = Complex::new(T::zero(), T::one());
        for j in 0..pairs {
            let (c1, c2) = (off + 2 * j, off + 2 * j + 1);
            let col = &mut s.hr_cols[j * nh..(j + 1) * nh];
            for u in -h..=h {
                col[fft_position(u, nh)] = t(u, c1) + i * t(u, c2);
            }
        }
        self.ifft_hr
            .process_with_scratch(&mut s.hr_cols, &mut s.hr_scratch);
        // Eight output rows at a time: the writes fill eight cache lines in step instead of
        // touching one line per element.
        for i0 in (0..side).step_by(8) {
            let i1 = (i0 + 8).min(side);
            for j in 0..pairs {
                let col = &s.hr_cols[j * nh + off + i0..j * nh + off + i1];
                for (a, z) in col.iter().enumerate() {
                    let o = (i0 + a) * side + 2 * j;
                    out[o] = z.re;
                    out[o + 1] = z.im;
                }
            }
        }
        let sum = self
            .valid_pixels
            .iter()
            .fold(T::zero(), |acc, &k| acc + out[k]);
        let mean = sum / real(self.valid_pixels.len() as f64);
        out.iter_mut().for_each(|v| *v = *v - mean);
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
