#![warn(missing_docs)]
//! fourier-ao-core: the numerics of fourier-ao — Fourier-domain wave-front reconstruction after
//! Bond et al. 2017, *Iterative wave-front reconstruction in the Fourier domain* (Opt. Express
//! 25, 11452), and the adaptive-optics simulation around it. No file, network, plotting or
//! recording dependency; optional `serde` derives (configuration files) and `clap` value enums.
//!
//! The reconstructor alone, on a tilt: a uniform x slope of 0.1 rad across each lenslet is a
//! phase ramp of 0.1/6 rad per pupil pixel. The paper's two Gerchberg iterations (the default)
//! recover 92 % of it at the centre of the pupil, ten iterations all of it (§2.2: the extension
//! converges towards the slopes a phase consistent with the measurement would have).
//!
//! ```
//! use fourier_ao_core::optics::circular_pupil;
//! use fourier_ao_core::reconstruct::{Extension, FourierConfig, FourierReconstructor, GerchbergIterate};
//! use fourier_ao_core::reconstruct::{ReconGrid, ShackHartmannModel};
//! use fourier_ao_core::wfs::valid_from_pupil;
//!
//! let (n_lenslets, samples) = (20, 6);
//! let valid = valid_from_pupil(&circular_pupil(n_lenslets * samples, 0.0), n_lenslets, 0.5);
//! let grid = ReconGrid::new(n_lenslets, 3, 0.2)?; // 20 lenslets, window 3, pitch 0.2 m
//! let model = ShackHartmannModel { samples_per_lenslet: samples };
//! let (sx, sy) = (vec![0.1; 400], vec![0.0; 400]); // slopes, rad across d, [row = y][col = x]
//!
//! // The recovered share of the tilt, measured over ±10 pixels about the pupil's centre.
//! let recovered = |config: &FourierConfig| -> Result<f64, Box<dyn std::error::Error>> {
//!     let r = FourierReconstructor::<f64>::new(&grid, &valid, &model, config)?;
//!     let mut scratch = r.make_scratch();
//!     r.reconstruct(&sx, &sy, &mut scratch);
//!     let mut phase = vec![0.0; r.pupil_side() * r.pupil_side()];
//!     r.phase_pupil(&mut scratch, &mut phase); // rad on the 120 × 120 pupil grid, row = y
//!     let centre = 60 * 120 + 60;
//!     Ok((phase[centre + 10] - phase[centre - 10]) / 20.0 / (0.1 / 6.0))
//! };
//! let paper = recovered(&FourierConfig::default())?;
//! assert!((paper - 0.92).abs() < 0.01, "{paper}");
//! let ten = FourierConfig {
//!     extension: Extension::Gerchberg { iterations: 10, iterate: GerchbergIterate::Complex },
//!     ..FourierConfig::default()
//! };
//! assert!((recovered(&ten)? - 1.0).abs() < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Modules follow the optical path: `atmosphere` → `correct` → `wfs` → `reconstruct` →
//! `control`, and `science` / `metrics` on the residual.

pub mod aligned;
pub mod atmosphere;
pub mod control;
pub mod correct;
pub mod fastmath;
pub mod fft;
pub mod metrics;
pub mod optics;
pub mod param;
pub mod random;
pub mod reconstruct;
pub mod science;
pub mod simd;
pub mod wfs;
