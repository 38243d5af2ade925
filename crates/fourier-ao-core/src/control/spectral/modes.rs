//! The Fourier modes a spectral controller acts on: the reconstruction grid's `N × N` bins in the
//! reconstructor's transposed layout (`spectrum[q·N + p]` is frequency row `p` (y), column `q`
//! (x)), their spatial frequencies on the **extended** grid (`k = index/(N d)`, fourier-control.md
//! §1) and the Hermitian pairing `k ↔ −k` of a real phase. The Nyquist lines (index `N/2` on
//! either axis) are left unpaired: the pupil interpolation takes them one-sided (at `−N/2` only,
//! its partner at `+N/2` being outside the grid), so each of their bins is its own mode there.

use crate::reconstruct::ReconGrid;

/// The bins of one grid and their pairing.
#[derive(Debug, Clone)]
pub struct ModeGrid {
    n: usize,
    /// `(k_x, k_y)` of each bin, cycles per metre.
    k_per_m: Vec<(f64, f64)>,
    /// The bin of `−k` for each bin.
    conjugate: Vec<usize>,
    /// One bin of each `±k` pair (the lower index; self-conjugate bins once), ascending.
    canonical: Vec<usize>,
}

impl ModeGrid {
    /// The bins of `grid` (`N × N`, transposed layout).
    pub fn new(grid: &ReconGrid) -> Self {
        let n = grid.n();
        let mut k_per_m = Vec::with_capacity(n * n);
        let mut conjugate = Vec::with_capacity(n * n);
        for q in 0..n {
            for p in 0..n {
                k_per_m.push((grid.freq_per_m(q), grid.freq_per_m(p)));
                let nyquist = p == n / 2 || q == n / 2;
                let own = q * n + p;
                conjugate.push(if nyquist {
                    own
                } else {
                    ((n - q) % n) * n + (n - p) % n
                });
            }
        }
        let canonical = (0..n * n).filter(|&i| i <= conjugate[i]).collect();
        Self {
            n,
            k_per_m,
            conjugate,
            canonical,
        }
    }

    /// Bins per side, `N`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of bins, `N²`.
    pub fn len(&self) -> usize {
        self.n * self.n
    }

    /// Whether the grid has no bin.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `(k_x, k_y)` of bin `i`, cycles per metre.
    pub fn k_per_m(&self, i: usize) -> (f64, f64) {
        self.k_per_m[i]
    }

    /// The bin of `−k`.
    pub fn conjugate(&self, i: usize) -> usize {
        self.conjugate[i]
    }

    /// Whether bin `i` is its own pair (piston and the Nyquist lines): it takes a real gain and no
    /// rotation.
    pub fn self_conjugate(&self, i: usize) -> bool {
        self.conjugate[i] == i
    }

    /// One bin of each `±k` pair, ascending.
    pub fn canonical(&self) -> &[usize] {
        &self.canonical
    }

    /// The piston bin (`k = 0`).
    pub fn piston(&self) -> usize {
        0
    }

    /// Makes `s` Hermitian, `s(−k) = conj s(k)`, on the paired bins and the piston real, keeping
    /// the phase the reconstructor forms from it (`Re(IDFT)`, interpolated) unchanged.
    pub fn hermitise(&self, s: &mut [num_complex::Complex64]) {
        for &i in &self.canonical {
            let j = self.conjugate[i];
            if i == j {
                if i == 0 {
                    s[0].im = 0.0;
                }
                continue;
            }
            let h = self.hermitian_part(s, i);
            s[i] = h;
            s[j] = h.conj();
        }
    }

    /// `½(s(k) + conj s(−k))` at bin `i` (its own value on a bin that is its own pair).
    pub fn hermitian_part(&self, s: &[num_complex::Complex64], i: usize) -> num_complex::Complex64 {
        let j = self.conjugate[i];
        if i == j {
            s[i]
        } else {
            (s[i] + s[j].conj()) * 0.5
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn pairing_is_an_involution_and_frequencies_negate() {
        let g = ReconGrid::new(10, 3, 0.2).expect("grid");
        let m = ModeGrid::new(&g);
        assert_eq!(m.len(), 256);
        let mut selfc = 0;
        for i in 0..m.len() {
            let j = m.conjugate(i);
            assert_eq!(m.conjugate(j), i);
            let (a, b) = (m.k_per_m(i), m.k_per_m(j));
            if m.self_conjugate(i) {
                selfc += 1;
            } else {
                assert!((a.0 + b.0).abs() < 1e-12 && (a.1 + b.1).abs() < 1e-12);
            }
        }
        assert_eq!(selfc, 1 + 31, "piston and the two Nyquist lines");
        assert_eq!(m.canonical().len(), (256 - 32) / 2 + 32);
        let mut s: Vec<Complex64> = (0..256)
            .map(|i| Complex64::new(i as f64, (i * 7 % 13) as f64))
            .collect();
        let before = s.clone();
        m.hermitise(&mut s);
        for i in 1..256 {
            if m.self_conjugate(i) {
                assert_eq!(s[i], before[i], "a Nyquist-line bin is left as it is");
            } else {
                assert!((s[m.conjugate(i)] - s[i].conj()).norm() < 1e-12);
            }
        }
        assert_eq!(s[0].im, 0.0);
    }
}
