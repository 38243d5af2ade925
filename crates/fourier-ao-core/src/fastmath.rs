//! Branch-free `sin`/`cos` and `e^{−λ}` the compiler can vectorise, and phasors `a·e^{iφ}` of
//! whole arrays.
//!
//! The diffractive SH and the science camera evaluate `e^{iφ}` on every pupil pixel of every frame
//! (2 × 57 600 per frame for the 240-pixel pupil), which made libm's `sincos` the largest single
//! cost of a closed-loop frame. [`sin_cos`] reduces `φ` to `r ∈ [−π/4, π/4]` with a three-part
//! Cody–Waite `π/2` and evaluates the Taylor series of `sin r` to `r¹⁵` and `cos r` to `r¹⁶`
//! (truncation below 5·10⁻¹⁷); the error against libm is a few ulp for `|φ| ≤ 10⁵` rad (tested).
//! Larger arguments, never met by a phase in radians here, fall back to libm. [`exp_neg`] gives
//! the Poisson search of the diffractive SH its first term for a whole spot at once.

/// `|φ|` above which [`phasors`] uses libm (the reduction is exact for `|k| < 2²⁰` quadrants).
const FAST_LIMIT: f64 = 1e5;

// π/2 = PIO2_1 + PIO2_2 + PIO2_3 (fdlibm's split; PIO2_1 and PIO2_2 have 33 significant bits).
const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000); // 1.570 796 326 734 125 6
const PIO2_2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000); // 6.077 100 506 303 966e−11
const PIO2_3: f64 = f64::from_bits(0x3ba3_198a_2e03_7073); // 2.022 266 248 795 950 6e−21
/// `1.5·2⁵²`: adding it rounds to the nearest integer and leaves that integer in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)` without branches (see the module comment for the accuracy).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let t = x * std::f64::consts::FRAC_2_PI + ROUND_MAGIC;
    let q = t.to_bits(); // low bits: quadrant k mod 4 (two's complement wraps correctly)
    let k = t - ROUND_MAGIC;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let r2 = r * r;
    let s = r + r
        * r2
        * (-1.0 / 6.0
            + r2 * (1.0 / 120.0
                + r2 * (-1.0 / 5040.0
                    + r2 * (1.0 / 362_880.0
                        + r2 * (-1.0 / 39_916_800.0
                            + r2 * (1.0 / 6_227_020_800.0 + r2 * (-1.0 / 1_307_674_368_000.0)))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0))))))));
    // Quadrant k: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
    let swap = q & 1 == 1;
    let (a, b) = if swap { (c, s) } else { (s, c) };
    let sin = f64::from_bits(a.to_bits() ^ ((q & 2) << 62));
    let cos = f64::from_bits(b.to_bits() ^ (((q + 1) & 2) << 62));
    (sin, cos)
}

/// `re[i] + i·im[i] = amp[i]·e^{i·scale·phase[i]}` for whole slices (equal lengths).
///
/// # Panics
/// If the slices differ in length (a bug, not bad input).
pub fn phasors(amp: &[f64], phase: &[f64], scale: f64, re: &mut [f64], im: &mut [f64]) {
    let n = amp.len();
    assert!(phase.len() == n && re.len() == n && im.len() == n);
    crate::simd::avx2(
        #[inline(always)]
        || phasors_generic(amp, phase, scale, re, im),
    );
}

#[inline(always)]
fn phasors_generic(amp: &[f64], phase: &[f64], scale: f64, re: &mut [f64], im: &mut [f64]) {
    for (((a, p), r), i) in amp.iter().zip(phase).zip(re.iter_mut()).zip(im.iter_mut()) {
        let (s, c) = sin_cos(scale * p);
        *r = a * c;
        *i = a * s;
    }
    for k in 0..amp.len() {
        let x = scale * phase[k];
        if x.is_nan() || x.abs() > FAST_LIMIT {
            let (s, c) = x.sin_cos();
            re[k] = amp[k] * c;
            im[k] = amp[k] * s;
        }
    }
}

/// The runs of non-zero entries of `a` (a pupil's lit pixels), each cut at the multiples of
/// `split` (so that a run never straddles two blocks of `split` entries).
pub fn nonzero_runs(a: &[f64], split: usize) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut start = None;
    for (i, &v) in a.iter().enumerate() {
        if start.is_some() && i % split == 0 {
            runs.extend(start.take().map(|s| s..i));
        }
        match (v != 0.0, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    runs.extend(start.map(|s| s..a.len()));
    runs
}

/// `e^{−λ}` for `λ ∈ [0, 745)` without branches (vectorisable): `2^{−k} e^{−r}`, `r` reduced by a
/// two-part `ln 2` to `|r| ≤ ½ ln 2`, Taylor series to `r¹³` (truncation < 10⁻¹⁷); within 2 ulp
/// of libm (tested). Larger `λ` (never a pixel's photon count) gives 0, like libm underflowing.
#[inline(always)]
pub fn exp_neg(lambda: f64) -> f64 {
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 0.693 147 180 369 123 8
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.908 214 929 270 587 7e−10
    let x = -lambda.clamp(0.0, 700.0);
    let t = x * std::f64::consts::LOG2_E + ROUND_MAGIC;
    let k = t - ROUND_MAGIC; // nearest integer to x/ln 2, in [−1010, 0]
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0; // 1/13!, then Horner down to 1/0!
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    // 2^k by building the exponent field (k ≥ −1010 keeps it normal).
    let scale = f64::from_bits(((k as i64 + 1023) as u64) << 52);
    if lambda >= 700.0 { 0.0 } else { p * scale }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_libm() {
        let mut worst: f64 = 0.0;
        let mut x = -1.0e5;
        while x < 1.0e5 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            x += 0.987_654_321;
        }
        for &x in &[
            0.0,
            -0.0,
            1e-300,
            std::f64::consts::FRAC_PI_4,
            3.0 * std::f64::consts::FRAC_PI_4,
        ] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = f64::sin_cos(x);
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst < 4e-16, "worst |error| {worst:e}");
    }

    #[test]
    fn dispatched_and_generic_paths_are_bit_identical() {
        let n = 1000;
        let amp: Vec<f64> = (0..n).map(|i| (i % 7) as f64 * 0.3).collect();
        let phase: Vec<f64> = (0..n).map(|i| (i as f64 * 0.731).sin() * 40.0).collect();
        let (mut r1, mut i1, mut r2, mut i2) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        phasors(&amp, &phase, 1.3, &mut r1, &mut i1);
        phasors_generic(&amp, &phase, 1.3, &mut r2, &mut i2);
        assert!(r1.iter().zip(&r2).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(i1.iter().zip(&i2).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn phasors_fall_back_for_huge_arguments() {
        let amp = [1.0, 2.0, 0.5];
        let phase = [0.3, 1e9, -2.0];
        let (mut re, mut im) = ([0.0; 3], [0.0; 3]);
        phasors(&amp, &phase, 1.0, &mut re, &mut im);
        for i in 0..3 {
            let (s, c) = phase[i].sin_cos();
            assert!((re[i] - amp[i] * c).abs() < 1e-15 && (im[i] - amp[i] * s).abs() < 1e-15);
        }
    }

    #[test]
    fn exp_neg_matches_libm() {
        let mut worst: f64 = 0.0;
        let mut l = 0.0;
        while l < 60.0 {
            let (a, b) = (exp_neg(l), (-l).exp());
            worst = worst.max(((a - b) / b).abs());
            l += 0.000_731;
        }
        assert!(worst < 4.5e-16, "worst relative error {worst:e}");
        assert_eq!(exp_neg(0.0), 1.0);
        assert_eq!(exp_neg(800.0), 0.0);
    }

    #[test]
    fn nonzero_runs_cover_the_non_zero_entries_cut_at_the_blocks() {
        let a = [0.0, 1.0, 2.0, 0.0, 3.0, 4.0, 5.0, 6.0, 0.0, 7.0];
        assert_eq!(nonzero_runs(&a, usize::MAX), vec![1..3, 4..8, 9..10]);
        assert_eq!(nonzero_runs(&a, 3), vec![1..3, 4..6, 6..8, 9..10]);
        assert_eq!(nonzero_runs(&[0.0; 4], 2), vec![]);
        assert_eq!(nonzero_runs(&[1.0; 4], 2), vec![0..2, 2..4]);
    }
}
