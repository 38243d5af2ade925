//! The Gerchberg routine's precomputed projector (the least-squares phase and its slopes as one
//! mirror filter) and the plan a frame runs it with.

use super::*;

/// Precomputed projector of the Gerchberg routine: `G̃` of the chosen filter and the least-squares
/// weight `w = 1/(N² max(|G̃|², 10⁻⁶))` (no noise term inside the loop, paper §3.3), stored in the
/// transposed layout of [`Fft2::forward_transposed`]. `c = G̃* w` gives the phase
/// `φ̃ = c_x s̃_x + c_y s̃_y`.
///
/// Real iterate, packed: with `Z = DFT(s_x + i s_y)`, `s̃_x = ½(Z + conj Z(−k))` and
/// `s̃_y = −½i(Z − conj Z(−k))`, so `φ̃ = αZ + β conj Z(−k)` with `α = ½(c_x − i c_y)`,
/// `β = ½(c_x + i c_y)`; the real parts of the projected slopes `G̃φ̃` pack back as
/// `DFT(s'_x + i s'_y) = u φ̃ + v̄(−k) conj φ̃(−k)` with `u = ½(G̃_x + i G̃_y)`, `v = ½(G̃_x − i G̃_y)`.
/// Together, one mirror filter `Z ← A Z + B conj Z(−k)`:
/// `A = u α + v̄(−k) β̄(−k)`, `B = u β + v̄(−k) ᾱ(−k)`, applied in place to spectra in mirror order
/// ([`RowOrder::Mirror`]: each cell's mirror read in step with it).
#[derive(Clone)]
pub struct GerchbergProjector<T: Real = f64> {
    gx: AlignedVec<Complex<T>>,
    gy: AlignedVec<Complex<T>>,
    cx: AlignedVec<Complex<T>>,
    cy: AlignedVec<Complex<T>>,
    pub(super) packed: MirrorFilter<T>,
}

impl<T: Real> GerchbergProjector<T> {
    /// The projector of a sampled forward model.
    pub fn new(g: &SampledModel) -> Self {
        use num_complex::Complex64;
        let n2 = g.gx.len();
        let n = (n2 as f64).sqrt().round() as usize;
        let power = g.power();
        let i = Complex64::i();
        let mirror = |k: usize| ((n - k / n) % n) * n + (n - k % n) % n;
        // Transposed position kt holds normal position transposed_index(kt).
        let make = |f: &dyn Fn(usize) -> Complex64| -> Vec<Complex<T>> {
            (0..n2)
                .map(|kt| crate::fft::complex(f(transposed_index(kt, n))))
                .collect()
        };
        let w = |k: usize| 1.0 / (n2 as f64 * power[k].max(1e-6));
        let cx = |k: usize| g.gx[k].conj() * w(k);
        let cy = |k: usize| g.gy[k].conj() * w(k);
        let alpha = |k: usize| (cx(k) - i * cy(k)) * 0.5;
        let beta = |k: usize| (cx(k) + i * cy(k)) * 0.5;
        let u = |k: usize| (g.gx[k] + i * g.gy[k]) * 0.5;
        let v_mirror_conj = |k: usize| ((g.gx[mirror(k)] - i * g.gy[mirror(k)]) * 0.5).conj();
        let a: Vec<Complex64> = (0..n2)
            .map(|k| u(k) * alpha(k) + v_mirror_conj(k) * beta(mirror(k)).conj())
            .collect();
        let a = real_off_nyquist(a, n);
        Self {
            gx: AlignedVec::from_slice(&make(&|k| g.gx[k])),
            gy: AlignedVec::from_slice(&make(&|k| g.gy[k])),
            cx: AlignedVec::from_slice(&make(&cx)),
            cy: AlignedVec::from_slice(&make(&cy)),
            packed: MirrorFilter::in_mirror_order(
                &make(&|k| a[k]),
                &make(&|k| u(k) * beta(k) + v_mirror_conj(k) * alpha(mirror(k)).conj()),
                n,
            ),
        }
    }

    /// `(s̃_x, s̃_y) ← G̃ (c_x s̃_x + c_y s̃_y)`: the least-squares phase of the slopes and the
    /// slopes of that phase, in place on the transposed spectra.
    #[inline(always)]
    pub(super) fn project(&self, tx: &mut [Complex<T>], ty: &mut [Complex<T>]) {
        for k in 0..tx.len() {
            let phi = self.cx[k] * tx[k] + self.cy[k] * ty[k];
            tx[k] = self.gx[k] * phi;
            ty[k] = self.gy[k] * phi;
        }
    }
}

/// `A` of the packed projector with its imaginary part set to zero off the Nyquist row and column
/// when it is zero there up to rounding (`≤ 10⁻⁹` of the largest `|A|`): for a Hermitian forward
/// model `A = ½w|G̃_x + iG̃_y|²` is real off those lines (every model the reconstructor offers;
/// README, Speed), and a real `A` lets the in-place kernel use one product for `A·Z`
/// ([`crate::simd::Kernels::mirror_filter_in_place`]). Left as it is otherwise.
fn real_off_nyquist(mut a: Vec<num_complex::Complex64>, n: usize) -> Vec<num_complex::Complex64> {
    let largest = a.iter().map(|a| a.norm()).fold(0.0, f64::max);
    let real_up_to_rounding = a
        .iter()
        .enumerate()
        .all(|(k, a)| on_nyquist_line(k, n) || a.im.abs() <= 1e-9 * largest);
    if real_up_to_rounding {
        for (k, a) in a.iter_mut().enumerate() {
            if !on_nyquist_line(k, n) {
                a.im = 0.0;
            }
        }
    }
    a
}

/// What the Gerchberg routine needs besides the slopes and its buffers: the mask of measured
/// slopes, the projector and the transform plan, all built once per reconstructor.
pub struct GerchbergPlan<'a, T: Real = f64> {
    /// The measured cells.
    pub mask: &'a MaskIndex,
    /// Grid rows outside which the slopes are zero on entry (`0..N` if unknown): the first
    /// forward transform skips the others.
    pub input_rows: std::ops::Range<usize>,
    /// The projection onto the model's range.
    pub projector: &'a GerchbergProjector<T>,
    /// The `N × N` transform plan.
    pub fft: &'a Fft2<T>,
}
