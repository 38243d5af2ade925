//! Science camera (paper §4: K band, 2.179 µm): PSFs with zero padding, long exposures, Strehl
//! ratio by the OTF (on-axis) definition and from the PSF peak, Maréchal cross-check and the
//! azimuthal contrast profile; a perfect coronagraph for raw contrast.

use crate::fastmath::{nonzero_runs, phasors};
use crate::fft::Fft2;
use ndarray::Array2;
use num_complex::Complex64;
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// What stands before the camera's focal plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Coronagraph {
    /// No coronagraph: the image is the PSF.
    #[default]
    None,
    /// The perfect coronagraph of Cavarroc et al. (2006): the projection of the pupil field on
    /// the unaberrated pupil mode is removed, `E_c = A e^{iφ} − (⟨A e^{iφ}, A⟩ / ⟨A, A⟩) A`, so
    /// a flat wave leaves no light; the image is the raw contrast in units of the
    /// non-coronagraphic diffraction-limited peak.
    Perfect,
}

impl Coronagraph {
    /// Whether there is none (the default, left out of serialised files).
    pub fn is_none(&self) -> bool {
        *self == Coronagraph::None
    }
}

/// A planned science camera for one pupil.
#[derive(Clone)]
pub struct ScienceCamera {
    /// Science wavelength, m.
    pub wavelength_m: f64,
    /// Zero-padding factor (≥ 2 for Nyquist sampling: one PSF pixel = λ/(pad·D)).
    pub pad: usize,
    /// The coronagraph in front of the accumulated image ([`Self::add_psf`]); the Strehl ratios
    /// are those of the non-coronagraphic beam.
    pub coronagraph: Coronagraph,
    pupil: Array2<f64>,
    fft: Fft2,
    /// Diffraction-limited on-axis value `|Σ A|²`, for Strehl normalisation.
    dl_on_axis: f64,
    pupil_energy: f64,
    /// The runs of lit pupil pixels, cut at the on-axis Strehl's summation blocks.
    lit: Vec<std::ops::Range<usize>>,
}

/// Buffers for one PSF.
#[derive(Clone)]
pub struct CameraScratch {
    field: Vec<Complex64>,
    re: Vec<f64>,
    im: Vec<f64>,
    fft: crate::fft::Fft2Scratch,
}

/// Pixels summed alone, in order, before their sum joins the on-axis Strehl's total.
const STREHL_BLOCK: usize = 512;

/// Largest PSF zero padding (the PSF grid is `pad·n_px` across).
pub const MAX_PSF_PAD: usize = 8;

/// Checks a PSF zero padding (`1..=MAX_PSF_PAD`).
pub fn check_psf_pad(pad: usize) -> Result<(), crate::param::ParamError> {
    crate::param::require((1..=MAX_PSF_PAD).contains(&pad), "psf_pad", || {
        format!("must be in 1..={MAX_PSF_PAD}, got {pad}")
    })
}

impl ScienceCamera {
    /// A camera of the pupil transmission `pupil` at `wavelength_m`, zero padded `pad` times.
    pub fn new(pupil: &Array2<f64>, wavelength_m: f64, pad: usize) -> Self {
        let n = pupil.nrows() * pad.max(1);
        let fft = Fft2::new(n, &mut FftPlanner::new());
        let sum: f64 = pupil.sum();
        let energy: f64 = pupil.iter().map(|a| a * a).sum();
        Self {
            wavelength_m,
            pad: pad.max(1),
            coronagraph: Coronagraph::None,
            pupil: pupil.clone(),
            fft,
            dl_on_axis: sum * sum,
            pupil_energy: energy,
            lit: nonzero_runs(
                pupil
                    .as_standard_layout()
                    .as_slice()
                    .expect("standard layout"),
                STREHL_BLOCK,
            ),
        }
    }

    /// The same camera behind `coronagraph`.
    pub fn with_coronagraph(mut self, coronagraph: Coronagraph) -> Self {
        self.coronagraph = coronagraph;
        self
    }

    /// Buffers for one frame.
    pub fn make_scratch(&self) -> CameraScratch {
        let n = self.fft.n();
        CameraScratch {
            field: vec![Complex64::new(0.0, 0.0); n * n],
            re: vec![0.0; self.pupil.len()],
            im: vec![0.0; self.pupil.len()],
            fft: self.fft.make_scratch(),
        }
    }

    /// PSF side in pixels.
    pub fn psf_side(&self) -> usize {
        self.fft.n()
    }

    /// Phase in radians at the camera wavelength for an OPD in metres.
    pub fn phase_rad(&self, opd_m: f64) -> f64 {
        2.0 * PI * opd_m / self.wavelength_m
    }

    /// Instantaneous Strehl, OTF (on-axis) definition: `|Σ A e^{iφ}|² / |Σ A|²` (sensitive to tilt).
    pub fn strehl_on_axis(&self, opd_m: &Array2<f64>) -> f64 {
        let k = 2.0 * PI / self.wavelength_m;
        let amp = self.pupil.as_slice().expect("standard layout");
        let opd = opd_m.as_slice().expect("standard layout");
        let (mut bre, mut bim) = ([0.0; STREHL_BLOCK], [0.0; STREHL_BLOCK]);
        // Sequential sums in a fixed order: each block of STREHL_BLOCK pixels summed alone, then
        // the blocks in turn; dark pixels (zero terms, which never change a non-zero sum) skipped.
        let (mut re, mut im) = (0.0, 0.0);
        let (mut block_re, mut block_im) = (-0.0, -0.0);
        let mut block = None;
        for r in &self.lit {
            let b = r.start / STREHL_BLOCK;
            if block.is_some_and(|cur| cur != b) {
                re += block_re;
                im += block_im;
                (block_re, block_im) = (-0.0, -0.0);
            }
            block = Some(b);
            let (cr, ci) = (&mut bre[..r.len()], &mut bim[..r.len()]);
            phasors(&amp[r.clone()], &opd[r.clone()], k, cr, ci);
            cr.iter().for_each(|v| block_re += v);
            ci.iter().for_each(|v| block_im += v);
        }
        re += block_re;
        im += block_im;
        (re * re + im * im) / self.dl_on_axis
    }

    /// The on-axis Strehl over every pixel, dark ones included: the reference
    /// [`Self::strehl_on_axis`] reproduces.
    pub fn strehl_on_axis_reference(&self, opd_m: &Array2<f64>) -> f64 {
        let k = 2.0 * PI / self.wavelength_m;
        let amp = self.pupil.as_slice().expect("standard layout");
        let opd = opd_m.as_slice().expect("standard layout");
        let (mut bre, mut bim) = ([0.0; STREHL_BLOCK], [0.0; STREHL_BLOCK]);
        let (mut re, mut im) = (0.0, 0.0);
        for (a, o) in amp.chunks(STREHL_BLOCK).zip(opd.chunks(STREHL_BLOCK)) {
            let (cr, ci) = (&mut bre[..a.len()], &mut bim[..a.len()]);
            phasors(a, o, k, cr, ci);
            re += cr.iter().sum::<f64>();
            im += ci.iter().sum::<f64>();
        }
        (re * re + im * im) / self.dl_on_axis
    }

    /// Image (centred, `fftshift`ed) in units of the diffraction-limited peak: without a
    /// coronagraph the PSF, `PSF(0)` the on-axis Strehl; behind the perfect one the raw contrast.
    pub fn psf(&self, opd_m: &Array2<f64>, s: &mut CameraScratch) -> Array2<f64> {
        let n = self.fft.n();
        let mut out = Array2::zeros((n, n));
        self.add_psf(opd_m, s, &mut out);
        out
    }

    /// Adds [`Self::psf`] of `opd_m` into `acc` (`psf_side²`), without allocating: the
    /// long-exposure accumulation.
    pub fn add_psf(&self, opd_m: &Array2<f64>, s: &mut CameraScratch, acc: &mut Array2<f64>) {
        self.add_image(opd_m, self.coronagraph, s, acc);
    }

    /// [`Self::add_psf`] behind `coronagraph` (whatever the camera's own).
    fn add_image(
        &self,
        opd_m: &Array2<f64>,
        coronagraph: Coronagraph,
        s: &mut CameraScratch,
        acc: &mut Array2<f64>,
    ) {
        let n = self.fft.n();
        let np = self.pupil.nrows();
        s.field.fill(Complex64::new(0.0, 0.0));
        let amp = self.pupil.as_slice().expect("standard layout");
        let opd = opd_m.as_slice().expect("standard layout");
        let k = 2.0 * PI / self.wavelength_m;
        phasors(amp, opd, k, &mut s.re, &mut s.im);
        if coronagraph == Coronagraph::Perfect {
            self.remove_coherent(&mut s.re, &mut s.im);
        }
        for i in 0..np {
            for j in 0..np {
                s.field[i * n + j] = Complex64::new(s.re[i * np + j], s.im[i * np + j]);
            }
        }
        // the padding's rows are zero: the first pass transforms the pupil's rows only
        self.fft.forward_rows(&mut s.field, &mut s.fft, 0..np);
        self.add_shifted_intensity(&s.field, acc);
    }

    /// `acc += |field|² / dl_on_axis`, `fftshift`ed: image row `i` is spectrum row `(i + n/2) mod
    /// n`, and each row is two runs of the spectrum's (the same terms as the pixel-by-pixel sum).
    fn add_shifted_intensity(&self, field: &[Complex64], acc: &mut Array2<f64>) {
        let n = self.fft.n();
        let h = n / 2;
        assert!(acc.dim() == (n, n), "the image is psf_side × psf_side");
        let acc = acc.as_slice_mut().expect("standard layout");
        for (i, row) in acc.chunks_exact_mut(n).enumerate() {
            let src = &field[((i + h) % n) * n..][..n];
            let (left, right) = row.split_at_mut(n - h);
            for (a, f) in left.iter_mut().zip(&src[h..]) {
                *a += f.norm_sqr() / self.dl_on_axis;
            }
            for (a, f) in right.iter_mut().zip(&src[..h]) {
                *a += f.norm_sqr() / self.dl_on_axis;
            }
        }
    }

    /// The perfect coronagraph on the pupil field `A e^{iφ}` (`re`, `im`): subtracts its
    /// projection on `A`, `c = Σ A·E / Σ A²`.
    fn remove_coherent(&self, re: &mut [f64], im: &mut [f64]) {
        let amp = self.pupil.as_slice().expect("standard layout");
        let (mut cr, mut ci) = (0.0, 0.0);
        for ((a, r), i) in amp.iter().zip(re.iter()).zip(im.iter()) {
            cr += a * r;
            ci += a * i;
        }
        let (cr, ci) = (cr / self.pupil_energy, ci / self.pupil_energy);
        for ((a, r), i) in amp.iter().zip(re.iter_mut()).zip(im.iter_mut()) {
            *r -= cr * a;
            *i -= ci * a;
        }
    }

    /// Strehl of an accumulated PSF (mean of `psf()` frames) by the OTF definition: the on-axis
    /// value over the diffraction-limited one, both normalised to their total energy.
    pub fn strehl_of_psf(&self, psf: &Array2<f64>) -> f64 {
        let n = self.fft.n();
        let total: f64 = psf.sum();
        let dl_total = self.pupil_energy * (n * n) as f64 / self.dl_on_axis;
        psf[[n / 2, n / 2]] / total * dl_total
    }

    /// Strehl by OOMAO's `imager` estimator: `Σ|OTF| / Σ|OTF_DL|` of the long-exposure image, each
    /// OTF normalised to its value at zero frequency (the image's energy), with absolute values of
    /// the OTF — so it is never below the on-axis Strehl of the same image and equals 1 for a
    /// flat wave. For the paper's conventions (issue 14), beside [`Self::strehl_of_psf`].
    pub fn strehl_otf_abs(&self, psf: &Array2<f64>, s: &mut CameraScratch) -> f64 {
        let n = self.fft.n();
        let mut dl = Array2::zeros((n, n));
        self.add_image(
            &Array2::zeros(self.pupil.dim()),
            Coronagraph::None,
            s,
            &mut dl,
        );
        self.otf_abs_sum(psf, s) / self.otf_abs_sum(&dl, s)
    }

    /// `Σ|OTF(f)| / |OTF(0)|` of a PSF of this camera's grid.
    fn otf_abs_sum(&self, psf: &Array2<f64>, s: &mut CameraScratch) -> f64 {
        assert!(
            psf.dim() == (self.fft.n(), self.fft.n()),
            "PSF is not psf_side²"
        );
        for (f, &v) in s.field.iter_mut().zip(psf.iter()) {
            *f = Complex64::new(v, 0.0);
        }
        self.fft.forward(&mut s.field, &mut s.fft);
        let zero = s.field[0].norm();
        s.field.iter().map(|z| z.norm()).sum::<f64>() / zero
    }

    /// Strehl from the PSF peak (insensitive to a global tilt), energy-normalised.
    pub fn strehl_peak(&self, psf: &Array2<f64>) -> f64 {
        let n = self.fft.n();
        let total: f64 = psf.sum();
        let dl_total = self.pupil_energy * (n * n) as f64 / self.dl_on_axis;
        psf.iter().copied().fold(0.0, f64::max) / total * dl_total
    }
}

/// Azimuthal mean of a centred PSF (diffraction-limited peak = 1, sampled `pad` pixels per λ/D)
/// in rings of ¼ λ/D out to `max_lambda_over_d`: `(radius λ/D, mean intensity)`.
pub fn contrast_profile(psf: &Array2<f64>, pad: usize, max_lambda_over_d: f64) -> Vec<(f64, f64)> {
    ring_means(psf, pad, max_lambda_over_d, 4.0, |_, _| true)
}

/// [`contrast_profile`] within `±half_width_deg` of the axis at `axis_deg` (from +x towards +y)
/// on both sides of the centre, in rings of ½ λ/D: the profile along (or across) the wind.
pub fn wedge_profile(
    psf: &Array2<f64>,
    pad: usize,
    max_lambda_over_d: f64,
    axis_deg: f64,
    half_width_deg: f64,
) -> Vec<(f64, f64)> {
    let (ax, ay) = (axis_deg.to_radians().cos(), axis_deg.to_radians().sin());
    let cos_half = half_width_deg.to_radians().cos();
    ring_means(psf, pad, max_lambda_over_d, 2.0, |x, y| {
        let r = x.hypot(y);
        r > 0.0 && (x * ax + y * ay).abs() >= cos_half * r
    })
}

/// Means of a centred image over rings of `1/per` λ/D out to `max_lambda_over_d`, over the pixels
/// at `(x, y)` (pixels from the centre, `x` along columns) that `keep` accepts.
fn ring_means(
    psf: &Array2<f64>,
    pad: usize,
    max_lambda_over_d: f64,
    per: f64,
    keep: impl Fn(f64, f64) -> bool,
) -> Vec<(f64, f64)> {
    let n = psf.nrows();
    let c = (n / 2) as f64;
    let bins = (max_lambda_over_d * per) as usize;
    let (mut sum, mut cnt) = (vec![0.0; bins], vec![0usize; bins]);
    for ((i, j), v) in psf.indexed_iter() {
        let (x, y) = (j as f64 - c, i as f64 - c);
        let r = (y.powi(2) + x.powi(2)).sqrt() / pad as f64;
        let b = (r * per) as usize;
        if b < bins && keep(x, y) {
            sum[b] += v;
            cnt[b] += 1;
        }
    }
    (0..bins)
        .filter(|&b| cnt[b] > 0)
        .map(|b| ((b as f64 + 0.5) / per, sum[b] / cnt[b] as f64))
        .collect()
}

/// Maréchal estimate `exp(−σ²)` for a phase variance `σ²` in rad² at the science wavelength.
pub fn marechal(var_rad2: f64) -> f64 {
    (-var_rad2).exp()
}

#[cfg(test)]
mod tests;
