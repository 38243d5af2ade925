//! The Gerchberg iterations: the complex iterate (the authors' reference), the packed real one of
//! Algorithm 1, its scattered form for the frame, and the transforms alone (for timing).

use super::*;

/// The modified Gerchberg extension (Algorithm 1; OOMAO `GerchbergMethod`). Each iteration:
/// re-insert the measured slopes inside the mask, FFT, least-squares phase
/// `φ̃ = (G̃_x* s̃_x + G̃_y* s̃_y)/|G̃|²`, slopes `G̃ φ̃`, inverse FFT. `iterate` says whether the
/// complex result is kept between iterations (the reference code) or only its real part (packed,
/// half the transforms). On exit `sx, sy` hold the measured slopes inside the mask and the real
/// part of the extrapolation outside. The periodic condition is not applied here.
pub fn gerchberg_extend<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    iterations: usize,
    iterate: GerchbergIterate,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    // With one iteration the two iterates coincide (the imaginary part is only ever dropped at
    // the end), so the packed path serves both.
    gerchberg_extend_until(sx, sy, Stop::After(iterations), iterate, plan, g, fs);
}

/// [`gerchberg_extend`] until `stop`: returns the iterations done (a fixed count stops after
/// exactly that many, computing what [`gerchberg_extend`] computes).
pub fn gerchberg_extend_until<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    iterate: GerchbergIterate,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    match (stop, iterate) {
        (Stop::After(0), _) => 0,
        (Stop::After(1), _) | (_, GerchbergIterate::Real) => {
            gerchberg_real(sx, sy, stop, plan, g, fs)
        }
        (_, GerchbergIterate::Complex) => gerchberg_complex(sx, sy, stop, plan, g, fs),
    }
}

/// The complex-iterate routine (what [`gerchberg_extend`] runs for `Complex` from two
/// iterations on): two forward and two inverse FFTs per iteration. Returns the iterations done.
pub fn gerchberg_complex<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    let (fft, zero) = (plan.fft, T::zero());
    for k in 0..sx.len() {
        g.ex[k] = Complex::new(sx[k], zero);
        g.ey[k] = Complex::new(sy[k], zero);
    }
    let scale = measured_rms(stop, |k| (sx[k], sy[k]), plan);
    let mut done = stop.cap();
    for it in 0..stop.cap() {
        if it > 0 {
            for r in &plan.mask.inside_runs {
                for ((e, f), (&x, &y)) in g.ex[r.clone()]
                    .iter_mut()
                    .zip(&mut g.ey[r.clone()])
                    .zip(sx[r.clone()].iter().zip(&sy[r.clone()]))
                {
                    *e = Complex::new(x, zero);
                    *f = Complex::new(y, zero);
                }
            }
        }
        let rows = nonzero_rows(it, &plan.input_rows, fft.n());
        fft.forward_transposed_rows(&mut g.ex, &mut g.tx, fs, &rows);
        fft.forward_transposed_rows(&mut g.ey, &mut g.ty, fs, &rows);
        crate::simd::avx2(
            #[inline(always)]
            || plan.projector.project(&mut g.tx, &mut g.ty),
        );
        fft.inverse_transposed(&mut g.tx, &mut g.ex, fs);
        fft.inverse_transposed(&mut g.ty, &mut g.ey, fs);
        let (ex, ey) = (&g.ex, &g.ey);
        if converged(stop, it, plan, scale, &mut g.previous, |k| {
            (ex[k].re, ey[k].re)
        }) {
            done = it + 1;
            break;
        }
    }
    for r in &plan.mask.outside_runs {
        for (x, e) in sx[r.clone()].iter_mut().zip(&g.ex[r.clone()]) {
            *x = e.re;
        }
        for (y, e) in sy[r.clone()].iter_mut().zip(&g.ey[r.clone()]) {
            *y = e.re;
        }
    }
    done
}

/// The real-iterate (packed) routine on slopes already on the grid: the iterate starts as
/// `s_x + i s_y` on every cell, the measured slopes are re-inserted from `sx, sy` inside the mask,
/// and the extrapolation is written back outside it (`real_iterations`).
pub fn gerchberg_real<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    crate::simd::avx2(
        #[inline(always)]
        || pack(sx, sy, &mut g.ex),
    );
    let inside = &plan.mask.inside_runs;
    let done = real_iterations(stop, plan, g, fs, |ex| {
        crate::simd::avx2(
            #[inline(always)]
            || pack_runs(inside, sx, sy, ex),
        )
    });
    // The extrapolation back into sx, sy (the final re-insertion wrote only the inside cells).
    for r in &plan.mask.outside_runs {
        for ((x, y), e) in sx[r.clone()]
            .iter_mut()
            .zip(&mut sy[r.clone()])
            .zip(&g.ex[r.clone()])
        {
            *x = e.re;
            *y = e.im;
        }
    }
    done
}

/// Measured slopes not yet on the grid (for example the `nL × nL` lenslets of a frame), with
/// where they go: runs `(source index, grid index, length)`.
pub struct Scattered<'a, T> {
    /// x slopes in source order.
    pub x: &'a [T],
    /// y slopes in source order.
    pub y: &'a [T],
    /// Every measured slope: the iterate starts from these, zero on `zero_runs` (the other cells).
    pub all: &'a [(usize, usize, usize)],
    /// Grid cells without a measurement, as runs.
    pub zero_runs: &'a [std::ops::Range<usize>],
    /// The slopes re-inserted each iteration: `all`, or the trusted ones of a Gerchberg mask (the
    /// cells of `plan.mask.inside`).
    pub reinserted: &'a [(usize, usize, usize)],
}

/// [`gerchberg_real`] straight from slopes off the grid: the same iterate, packed from `src` on
/// the cells it fills (zeros elsewhere) and re-inserted from it, with no grid copy of the slopes
/// made, read or written back; the result is left only in the packed iterate (`g.ex`, for the
/// reconstructor's forward transform). The same bits as scattering onto zeroed grids first.
pub fn gerchberg_real_scattered<T: Real>(
    src: &Scattered<'_, T>,
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) -> usize {
    let scatter = |runs: &[(usize, usize, usize)], ex: &mut [Complex<T>]| {
        for &(k, to, len) in runs {
            pack(
                &src.x[k..k + len],
                &src.y[k..k + len],
                &mut ex[to..to + len],
            );
        }
    };
    crate::simd::avx2(
        #[inline(always)]
        || {
            for r in src.zero_runs {
                g.ex[r.clone()].fill(Complex::new(T::zero(), T::zero()));
            }
            scatter(src.all, &mut g.ex);
        },
    );
    real_iterations(stop, plan, g, fs, |ex| {
        crate::simd::avx2(
            #[inline(always)]
            || scatter(src.reinserted, ex),
        )
    })
}

/// The iterations of the real iterate on `g.ex` (holding the starting iterate): per iteration the
/// measured slopes re-inserted (`reinsert`, from the second on), one forward and one inverse FFT
/// of `s_x + i s_y` and one mirror filter, all in place on one plane (the transposes in place, the
/// projector in place), so the iteration streams one plane and the projector's coefficients.
/// Returns the iterations done; `g.ex` is left as the next iteration would start (the last
/// inverse transform with the measured slopes re-inserted) and marked packed.
fn real_iterations<T: Real>(
    stop: Stop,
    plan: &GerchbergPlan<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
    reinsert: impl Fn(&mut [Complex<T>]),
) -> usize {
    let ex = &g.ex;
    let scale = measured_rms(stop, |k| (ex[k].re, ex[k].im), plan);
    let mut done = stop.cap();
    for it in 0..stop.cap() {
        if it > 0 {
            reinsert(&mut g.ex);
        }
        let rows = nonzero_rows(it, &plan.input_rows, plan.fft.n());
        // The spectrum's rows past n/2 in mirror order: the projector reads each cell's mirror
        // in step with it.
        let (fft, order) = (plan.fft, RowOrder::Mirror);
        fft.forward_transposed_rows_in_place(&mut g.ex, fs, &rows, order);
        plan.projector.packed.apply_in_place(&mut g.ex);
        fft.inverse_transposed_in_place(&mut g.ex, fs, order);
        let ex = &g.ex;
        if converged(stop, it, plan, scale, &mut g.previous, |k| {
            (ex[k].re, ex[k].im)
        }) {
            done = it + 1;
            break;
        }
    }
    reinsert(&mut g.ex);
    g.packed = true;
    done
}

/// The rows of the iterate that can be non-zero before iteration `it`'s forward transform: the
/// input's rows at first, every row once the extension has filled the grid.
fn nonzero_rows(
    it: usize,
    input_rows: &std::ops::Range<usize>,
    n: usize,
) -> [std::ops::Range<usize>; 1] {
    [if it == 0 { input_rows.clone() } else { 0..n }]
}

/// The transforms alone of [`gerchberg_extend`] with `iterations` and `iterate` (row FFTs and the
/// transposes between them, the first forward transform on `input_rows` as in
/// [`GerchbergPlan::input_rows`], on whatever the buffers hold; nothing else): the bench's split
/// of a frame into transforms and the rest.
pub fn gerchberg_transforms<T: Real>(
    iterations: usize,
    iterate: GerchbergIterate,
    input_rows: std::ops::Range<usize>,
    fft: &Fft2<T>,
    g: &mut GerchbergScratch<T>,
    fs: &mut Fft2Scratch<T>,
) {
    let complex = iterate == GerchbergIterate::Complex && iterations >= 2;
    let n = fft.n();
    for it in 0..iterations {
        let rows = nonzero_rows(it, &input_rows, n);
        if complex {
            fft.forward_transposed_rows(&mut g.ex, &mut g.tx, fs, &rows);
            fft.forward_transposed_rows(&mut g.ey, &mut g.ty, fs, &rows);
            fft.inverse_transposed(&mut g.tx, &mut g.ex, fs);
            fft.inverse_transposed(&mut g.ty, &mut g.ey, fs);
        } else {
            fft.forward_transposed_rows_in_place(&mut g.ex, fs, &rows, RowOrder::Mirror);
            fft.inverse_transposed_in_place(&mut g.ex, fs, RowOrder::Mirror);
        }
    }
}
