//! How large one Fourier reconstructor may be, and what it costs: the hard limits every front end
//! (experiment files, the `reconstruct` command, the Python package) applies before anything is
//! allocated, the memory estimate of one reconstructor, and the window whose grid transforms fast.

use crate::param::{ParamError, require};

/// Most lenslets across the pupil.
pub const MAX_LENSLETS: usize = 2048;
/// Largest extension window `n` (grid points added on each side).
pub const MAX_WINDOW: usize = 1024;
/// Most pupil samples (and WFS pixels) per lenslet.
pub const MAX_SAMPLES_PER_LENSLET: usize = 64;
/// Most Gerchberg iterations of one frame (the extension converges in tens; the paper uses 1–10).
pub const MAX_ITERATIONS: usize = 1000;

/// The hard limits of one reconstructor, checked before any size is computed (so no estimate
/// overflows); the error names the parameter as the Python package and the CLI spell it.
pub fn check_size(
    n_lenslets: usize,
    window: usize,
    samples_per_lenslet: usize,
    iterations: usize,
) -> Result<(), ParamError> {
    require(n_lenslets <= MAX_LENSLETS, "valid", || {
        format!("{n_lenslets} lenslets across; at most {MAX_LENSLETS}")
    })?;
    require(window <= MAX_WINDOW, "window", || {
        format!("must be ≤ {MAX_WINDOW}, got {window}")
    })?;
    require(
        (2..=MAX_SAMPLES_PER_LENSLET).contains(&samples_per_lenslet),
        "pixels_per_lenslet",
        || format!("must be in 2..={MAX_SAMPLES_PER_LENSLET}, got {samples_per_lenslet}"),
    )?;
    require(iterations <= MAX_ITERATIONS, "iterations", || {
        format!("must be ≤ {MAX_ITERATIONS}, got {iterations}")
    })
}

/// Bytes one reconstructor allocates at its peak for `N × N` grid `grid_n` and a pupil grid of
/// `pupil_px` pixels across at `samples_per_lenslet` per lenslet: about 24 complex planes of the
/// grid (transforms, extension, filters, spectra) and the interpolation's partial transforms.
pub fn reconstructor_bytes(grid_n: usize, pupil_px: usize, samples_per_lenslet: usize) -> f64 {
    let (n, npx, p) = (grid_n as f64, pupil_px as f64, samples_per_lenslet as f64);
    16.0 * 24.0 * n * n + 16.0 * (n / 2.0 + 1.0 + npx / 2.0) * n * p
}

/// A rough cost of one frame in units of `N² log₂ N` (one 2-D transform pass): two per Gerchberg
/// iteration and two for the final reconstruction (paper Eq. 8).
pub fn frame_cost(grid_n: usize, iterations: usize) -> f64 {
    let n = grid_n as f64;
    (2.0 * iterations as f64 + 2.0) * n * n * n.max(2.0).log2()
}

/// Windows the automatic choice considers (`n ∈ [3, 10]`, the paper's 3 and 6 among them).
pub const AUTO_WINDOWS: std::ops::RangeInclusive<usize> = 3..=10;

/// The window `n ∈ [3, 10]` whose grid `N = nL + 2n` transforms fastest, by the sizes' prime
/// factors (deterministic, so the same mask always gets the same grid): FFT lengths `2^a 3^b`
/// first, then `2^a 3^b 5^c`, then `7`-smooth, the smallest window among equals; `3` when no
/// window in range gives an even, smooth `N` (odd `nL`: no window gives an even grid, and
/// [`super::ReconGrid::new`] says so).
pub fn fast_window(n_lenslets: usize) -> usize {
    let rank = |n: usize| -> usize {
        let mut m = n;
        for p in [2, 3] {
            while m.is_multiple_of(p) {
                m /= p;
            }
        }
        if m == 1 {
            return 0;
        }
        for (r, p) in [(1, 5), (2, 7)] {
            while m.is_multiple_of(p) {
                m /= p;
            }
            if m == 1 {
                return r;
            }
        }
        3
    };
    AUTO_WINDOWS
        .filter(|w| (n_lenslets + 2 * w).is_multiple_of(2))
        .min_by_key(|&w| (rank(n_lenslets + 2 * w), w))
        .unwrap_or(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_window_avoids_large_prime_factors() {
        // 40 + 2·4 = 48 = 2⁴·3 (the paper's window 3 gives 46 = 2·23); 80 + 2·8 = 96 = 2⁵·3;
        // 20 + 2·6 = 32; 10 + 2·3 = 16.
        assert_eq!(fast_window(40), 4);
        assert_eq!(fast_window(80), 8);
        assert_eq!(fast_window(20), 6);
        assert_eq!(fast_window(10), 3);
        for nl in (2..200).step_by(2) {
            let w = fast_window(nl);
            assert!(
                AUTO_WINDOWS.contains(&w) && (nl + 2 * w).is_multiple_of(2),
                "{nl}"
            );
        }
    }

    #[test]
    fn limits_name_their_parameter() {
        assert!(check_size(40, 3, 6, 2).is_ok());
        for (args, field) in [
            ((MAX_LENSLETS + 2, 3, 6, 2), "valid"),
            ((40, MAX_WINDOW + 1, 6, 2), "window"),
            ((40, 3, 1, 2), "pixels_per_lenslet"),
            (
                (40, 3, MAX_SAMPLES_PER_LENSLET + 1, 2),
                "pixels_per_lenslet",
            ),
            ((40, 3, 6, MAX_ITERATIONS + 1), "iterations"),
        ] {
            let e = check_size(args.0, args.1, args.2, args.3).unwrap_err();
            assert_eq!(e.field, field, "{args:?}");
        }
    }
}
