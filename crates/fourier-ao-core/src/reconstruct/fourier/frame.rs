//! One frame of the Fourier reconstructor: extension, forward transform, filter, mode removal and
//! the phase on the grid, at the valid points or on the pupil, in a caller-owned scratch.

use super::*;

impl<T: Real> FourierReconstructor<T> {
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
