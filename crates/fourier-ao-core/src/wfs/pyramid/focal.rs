//! The pyramid's focal path in precision `T`: pupil field → focal plane → pyramid mask → the four
//! pupil images, one modulation point at a time (reference `pyramid.md` §1.2–1.3).
//!
//! The mask `e^{iθ}`, `θ = −α(|x| + |y|)`, is a product `e^{−iα|x|}·e^{−iα|y|}`, so the 2-D
//! operator `F⁻¹·mask·F` splits into a row operator (1-D transform, `e^{−iα|x|}`, inverse) and
//! the same operator on the columns. The row operator runs on the pupil's rows only (the others
//! are zero and stay zero); the columns are handled as rows after one transpose, and the images
//! are accumulated in that transposed layout. A point's modulation tilt and centring phasor are a
//! column factor times a row factor; the row factor is constant along each row, so it commutes
//! with the row operator, which therefore runs once for the points sharing a column factor
//! (`cos θ`: the points `i` and `n − i`).

use crate::fft::{Real, complex, real};
use ndarray::Array2;
use num_complex::{Complex, Complex64};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A group of modulation points sharing `cos θ`: the column factor (`N`), and each point's row
/// factor (`N`).
pub(super) type Group<T> = (Vec<Complex<T>>, Vec<Vec<Complex<T>>>);

/// A modulation as separable factors (`N` pupil pixels a side): point `k` of group `g` has the
/// pupil field factor `amplitude[row·N + col] · column_g(col) · row_gk(row)`.
#[derive(Debug, Clone)]
pub(super) struct Modulation {
    /// `√(flux/n)` per pupil pixel, row-major.
    pub amplitude: Vec<f64>,
    /// Per group: `e^{iR cos θ Tx(col)}` times the centring phasor's column part, and each of its
    /// points' `e^{iR sin θ Ty(row)}` times the centring phasor's row part.
    pub groups: Vec<Group<f64>>,
}

/// The focal path's plans, mask and buffers on an `M × M` focal plane, pupil `N × N` at its centre.
#[derive(Clone)]
pub(super) struct FocalPath<T: Real> {
    m: usize,
    n: usize,
    forward: Arc<dyn Fft<T>>,
    inverse: Arc<dyn Fft<T>>,
    /// `e^{−iα|x_k|}/M`: the mask's factor along one axis and one axis's share of the round
    /// trip's `1/M²` (rustfft's transforms are unnormalised).
    mask_1d: Vec<Complex<T>>,
    amplitude: Vec<T>,
    groups: Vec<Group<T>>,
    /// `√(flux/n)·e^{iφ}` of the frame on the pupil.
    phasor: Vec<Complex<T>>,
    /// A group's pupil rows (`N × M`) after the row stage, shared by its points.
    rows: Vec<Complex<T>>,
    field: Vec<Complex<T>>,
    scratch: Vec<Complex<T>>,
}

impl<T: Real> FocalPath<T> {
    /// The path of a pupil of `n` pixels on an `m`-pixel focal plane; `mask_phase_1d[k]` is
    /// `−α|x_k|`.
    pub(super) fn new(m: usize, n: usize, mask_phase_1d: &[f64]) -> Self {
        let mut planner = FftPlanner::<T>::new();
        let (forward, inverse) = (planner.plan_fft_forward(m), planner.plan_fft_inverse(m));
        let zero = Complex::new(T::zero(), T::zero());
        let len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Self {
            m,
            n,
            mask_1d: mask_phase_1d
                .iter()
                .map(|&t| complex(Complex64::from_polar(1.0 / m as f64, t)))
                .collect(),
            forward,
            inverse,
            amplitude: Vec::new(),
            groups: Vec::new(),
            phasor: vec![zero; n * n],
            rows: vec![zero; n * m],
            field: vec![zero; m * m],
            scratch: vec![zero; len],
        }
    }

    /// The modulation's factors in precision `T`.
    pub(super) fn set_modulation(&mut self, modulation: &Modulation) {
        let c = |v: &Vec<Complex64>| -> Vec<Complex<T>> { v.iter().map(|&z| complex(z)).collect() };
        self.amplitude = modulation.amplitude.iter().map(|&a| real(a)).collect();
        self.groups = modulation
            .groups
            .iter()
            .map(|(col, rows)| (c(col), rows.iter().map(c).collect()))
            .collect();
    }

    /// `√(flux/n)·e^{iφ}` of the phase on the pupil.
    fn set_phasor(&mut self, phase_rad: &Array2<f64>) {
        for ((z, &phi), &a) in self
            .phasor
            .iter_mut()
            .zip(phase_rad.iter())
            .zip(&self.amplitude)
        {
            *z = complex::<T>(Complex64::from_polar(1.0, phi)) * a;
        }
    }

    /// Group `g`'s pupil rows before the row stage, `√(flux/n)·e^{iφ}·column(col)`, centred in
    /// rows of `M` (zero elsewhere).
    fn group_rows(&mut self, g: usize) {
        let (n, m) = (self.n, self.m);
        let off = m / 2 - n / 2;
        self.rows.fill(Complex::new(T::zero(), T::zero()));
        let (col, rows, phasor) = (&self.groups[g].0, &mut self.rows, &self.phasor);
        crate::simd::avx2(
            #[inline(always)]
            || {
                for row in 0..n {
                    let dst = &mut rows[row * m + off..row * m + off + n];
                    for ((d, &p), &c) in
                        dst.iter_mut().zip(&phasor[row * n..(row + 1) * n]).zip(col)
                    {
                        *d = p * c;
                    }
                }
            },
        );
    }

    /// The focal plane of point `k` of group `g` after the row stage: the group's rows times the
    /// point's row factor on the pupil's rows, zero elsewhere.
    fn point_field(&mut self, g: usize, k: usize) {
        let (n, m) = (self.n, self.m);
        let off = m / 2 - n / 2;
        // Only the rows off the pupil are zeroed: the pupil's rows are overwritten whole below.
        let zero = Complex::new(T::zero(), T::zero());
        self.field[..off * m].fill(zero);
        self.field[(off + n) * m..].fill(zero);
        let (row_factor, field, rows) = (&self.groups[g].1[k], &mut self.field, &self.rows);
        crate::simd::avx2(
            #[inline(always)]
            || {
                for (row, &f) in row_factor.iter().enumerate().take(n) {
                    let dst = &mut field[(row + off) * m..(row + off + 1) * m];
                    for (d, &v) in dst.iter_mut().zip(&rows[row * m..(row + 1) * m]) {
                        *d = v * f;
                    }
                }
            },
        );
    }

    /// `F⁻¹·e^{−iα|x|}·F` on each row (of `M`) of `block`.
    fn mask_rows(
        forward: &dyn Fft<T>,
        inverse: &dyn Fft<T>,
        mask_1d: &[Complex<T>],
        block: &mut [Complex<T>],
        scratch: &mut [Complex<T>],
    ) {
        forward.process_with_scratch(block, scratch);
        crate::simd::avx2(
            #[inline(always)]
            || {
                for row in block.chunks_exact_mut(mask_1d.len()) {
                    for (f, k) in row.iter_mut().zip(mask_1d) {
                        *f = *f * *k;
                    }
                }
            },
        );
        inverse.process_with_scratch(block, scratch);
    }

    /// Adds the intensity behind the pyramid of every modulation point of `phase_rad` into
    /// `intensity_t` (`M × M`, **transposed**: `intensity_t[c·M + r]` is row `r`, column `c`).
    pub(super) fn add_images_transposed(
        &mut self,
        phase_rad: &Array2<f64>,
        intensity_t: &mut [f64],
    ) {
        let m = self.m;
        self.set_phasor(phase_rad);
        for g in 0..self.groups.len() {
            self.group_rows(g);
            let (forward, inverse) = (self.forward.as_ref(), self.inverse.as_ref());
            Self::mask_rows(
                forward,
                inverse,
                &self.mask_1d,
                &mut self.rows,
                &mut self.scratch,
            );
            for k in 0..self.groups[g].1.len() {
                self.point_field(g, k);
                T::transpose_in_place(&mut self.field, m);
                let (forward, inverse) = (self.forward.as_ref(), self.inverse.as_ref());
                Self::mask_rows(
                    forward,
                    inverse,
                    &self.mask_1d,
                    &mut self.field,
                    &mut self.scratch,
                );
                let field = &self.field;
                crate::simd::avx2(
                    #[inline(always)]
                    || {
                        for (i, f) in intensity_t.iter_mut().zip(field) {
                            *i += f.norm_sqr().to_f64().expect("finite");
                        }
                    },
                );
            }
        }
    }

    /// The focal intensity before the pyramid summed over the modulation points (`M × M`, normal
    /// layout, unnormalised).
    pub(super) fn modulation_camera(&mut self, phase_rad: &Array2<f64>) -> Array2<f64> {
        let m = self.m;
        self.set_phasor(phase_rad);
        let mut omega_t = vec![0.0; m * m];
        for g in 0..self.groups.len() {
            self.group_rows(g);
            self.forward
                .process_with_scratch(&mut self.rows, &mut self.scratch);
            for k in 0..self.groups[g].1.len() {
                self.point_field(g, k);
                T::transpose_in_place(&mut self.field, m);
                self.forward
                    .process_with_scratch(&mut self.field, &mut self.scratch);
                for (o, f) in omega_t.iter_mut().zip(&self.field) {
                    *o += f.norm_sqr().to_f64().expect("finite");
                }
            }
        }
        Array2::from_shape_fn((m, m), |(r, c)| omega_t[c * m + r])
    }
}

/// The focal path in the precision the settings ask for.
#[derive(Clone)]
pub(super) enum Focal {
    F64(FocalPath<f64>),
    F32(FocalPath<f32>),
}

impl Focal {
    pub(super) fn set_modulation(&mut self, modulation: &Modulation) {
        match self {
            Focal::F64(p) => p.set_modulation(modulation),
            Focal::F32(p) => p.set_modulation(modulation),
        }
    }

    pub(super) fn add_images_transposed(
        &mut self,
        phase_rad: &Array2<f64>,
        intensity_t: &mut [f64],
    ) {
        match self {
            Focal::F64(p) => p.add_images_transposed(phase_rad, intensity_t),
            Focal::F32(p) => p.add_images_transposed(phase_rad, intensity_t),
        }
    }

    pub(super) fn modulation_camera(&mut self, phase_rad: &Array2<f64>) -> Array2<f64> {
        match self {
            Focal::F64(p) => p.modulation_camera(phase_rad),
            Focal::F32(p) => p.modulation_camera(phase_rad),
        }
    }
}
