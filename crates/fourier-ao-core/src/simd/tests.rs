//! Every kernel against its scalar reference, bit for bit.

use super::*;

fn filled<T: Float>(len: usize, seed: usize) -> Vec<Complex<T>> {
    (0..len)
        .map(|k| {
            let x = ((k * 7919 + seed * 104729) % 1009) as f64 / 1009.0 - 0.5;
            let y = ((k * 6007 + seed * 3571) % 997) as f64 / 997.0 - 0.5;
            Complex::new(T::from(x).unwrap(), T::from(y).unwrap())
        })
        .collect()
}

/// Every number's bits (the f32 ones widened exactly).
fn bits<T: Float>(v: &[Complex<T>]) -> Vec<(u64, u64)> {
    v.iter()
        .map(|c| {
            (
                c.re.to_f64().unwrap().to_bits(),
                c.im.to_f64().unwrap().to_bits(),
            )
        })
        .collect()
}

fn same_bits<T: Kernels>(n: usize, rows: usize) {
    let (a, b, src) = (
        filled::<T>(rows * n, 1),
        filled::<T>(rows * n, 2),
        filled::<T>(n * n, 3),
    );
    let z = Complex::new(T::zero(), T::zero());
    let (mut fast, mut reference) = (vec![z; rows * n], vec![z; rows * n]);
    T::mirror_filter(&a, &b, &src, &mut fast, n);
    mirror_filter_scalar(&a, &b, &src, &mut reference, n);
    assert_eq!(bits(&fast), bits(&reference), "n = {n}, rows = {rows}");
}

/// `v` (`n × n`) with its rows past `n/2` reversed as in mirror order (its own inverse).
fn in_mirror_order<T: Copy>(v: &[T], n: usize) -> Vec<T> {
    (0..n * n)
        .map(|k| v[crate::fft::mirror_order_position(k, n)])
        .collect()
}

#[test]
fn the_mirror_filter_in_place_gives_the_out_of_place_bits() {
    // The in-place kernels on a spectrum and coefficients in mirror order, put back in
    // natural order, against the natural out-of-place reference.
    fn same<T: Kernels>(n: usize, real: bool) {
        let mut a = filled::<T>(n * n, 4);
        let (b, src) = (filled::<T>(n * n, 5), filled::<T>(n * n, 6));
        if real {
            // Real off the Nyquist lines, as the real Gerchberg projector's A.
            for (k, a) in a.iter_mut().enumerate() {
                if !crate::fft::on_nyquist_line(k, n) {
                    a.im = T::zero();
                }
            }
        }
        let dup: Vec<_> = a.iter().map(|a| Complex::new(a.re, a.re)).collect();
        let mut reference = vec![Complex::new(T::zero(), T::zero()); n * n];
        mirror_filter_scalar(&a, &b, &src, &mut reference, n);
        let (a, b, dup) = (
            in_mirror_order(&a, n),
            in_mirror_order(&b, n),
            in_mirror_order(&dup, n),
        );
        let a_real = real.then_some(&dup[..]);
        let (mut fast, mut scalar) = (in_mirror_order(&src, n), in_mirror_order(&src, n));
        T::mirror_filter_in_place(&a, &b, &mut fast, n, a_real);
        mirror_filter_in_place_scalar(&a, &b, &mut scalar, n);
        let (fast, scalar) = (in_mirror_order(&fast, n), in_mirror_order(&scalar, n));
        assert_eq!(
            bits(&fast),
            bits(&reference),
            "vector, n = {n}, real {real}"
        );
        assert_eq!(bits(&scalar), bits(&reference), "scalar, n = {n}");
    }
    // Below, at and above the vector threshold (2L), tails of every length, the bench sizes.
    for n in [2, 4, 6, 8, 10, 12, 14, 16, 18, 22, 46, 48, 50, 86, 88, 90] {
        for real in [false, true] {
            same::<f32>(n, real);
            same::<f64>(n, real);
        }
    }
}

#[test]
fn the_vector_mirror_filter_gives_the_scalar_bits() {
    // Full vectors, vectors with a tail, rows too short for a vector, the half plane.
    for n in [2, 4, 6, 10, 48, 88] {
        for rows in [n, n / 2 + 1] {
            same_bits::<f32>(n, rows);
            same_bits::<f64>(n, rows);
        }
    }
}

#[test]
fn the_half_plane_filter_of_mirror_order_gives_the_natural_bits() {
    fn same<T: Kernels>(n: usize, rows: usize) {
        let (a, b, src) = (
            filled::<T>(rows * n, 8),
            filled::<T>(rows * n, 9),
            filled::<T>(n * n, 10),
        );
        let z = Complex::new(T::zero(), T::zero());
        let (mut reference, mut fast, mut scalar) =
            (vec![z; rows * n], vec![z; rows * n], vec![z; rows * n]);
        mirror_filter_scalar(&a, &b, &src, &mut reference, n);
        let mirrored = in_mirror_order(&src, n);
        T::mirror_filter_half(&a, &b, &mirrored, &mut fast, n);
        mirror_filter_half_scalar(&a, &b, &mirrored, &mut scalar, n);
        assert_eq!(bits(&fast), bits(&reference), "vector, n {n} rows {rows}");
        assert_eq!(bits(&scalar), bits(&reference), "scalar, n {n} rows {rows}");
    }
    // Shorter than a vector, tails of every length, the bench sizes; the half plane and less.
    for n in [2, 4, 6, 8, 10, 14, 48, 88, 90] {
        for rows in [1, n / 2, n / 2 + 1] {
            same::<f32>(n, rows);
            same::<f64>(n, rows);
        }
    }
}

#[test]
fn the_vector_row_pairs_give_the_scalar_bits() {
    fn same<T: Kernels>(n: usize, start: usize, rows: usize) {
        let h = n / 2 + 1;
        let half = filled::<T>(h * n, 5);
        let n_pairs = rows.div_ceil(2);
        let z = Complex::new(T::zero(), T::zero());
        let (mut fast, mut reference) = (vec![z; n_pairs * n], vec![z; n_pairs * n]);
        T::pack_row_pairs(&half, h, start, &mut fast);
        pack_row_pairs_scalar(&half, h, start, &mut reference);
        assert_eq!(
            bits(&fast),
            bits(&reference),
            "n {n} start {start} rows {rows}"
        );
    }
    // Even and odd row counts (the last pair of an odd count has one row), any start.
    for n in [2usize, 4, 6, 10, 48, 88] {
        for start in [0, 1, 3] {
            for rows in 1..=n.saturating_sub(start) {
                same::<f32>(n, start, rows);
                same::<f64>(n, start, rows);
            }
        }
    }
}

#[test]
fn the_transpose_in_place_equals_the_out_of_place_one() {
    fn same<T: Kernels>(n: usize) {
        let src = filled::<T>(n * n, 7);
        let mut reference = vec![Complex::new(T::zero(), T::zero()); n * n];
        for i in 0..n {
            for j in 0..n {
                reference[j * n + i] = src[i * n + j];
            }
        }
        let mut z = src.clone();
        T::transpose_in_place(&mut z, n);
        assert!(z == reference, "n = {n}");
    }
    for n in [1, 2, 3, 4, 6, 8, 10, 46, 48, 86, 88, 90] {
        same::<f32>(n);
        same::<f64>(n);
    }
}

#[test]
fn the_vector_transpose_moves_every_bit() {
    for n in [4usize, 8, 48, 6, 10] {
        let src = filled::<f32>(n * n, 7);
        let z = Complex::new(0.0f32, 0.0);
        let mut dst = vec![z; n * n];
        f32::transpose(&src, &mut dst, n);
        for (i, j) in (0..n).flat_map(|i| (0..n).map(move |j| (i, j))) {
            let (a, b) = (src[i * n + j], dst[j * n + i]);
            assert_eq!(
                (a.re.to_bits(), a.im.to_bits()),
                (b.re.to_bits(), b.im.to_bits())
            );
        }
    }
}
