//! Timing of the DM projections (issue 40): per frame, the FTR with the phase its projection
//! reads (the pupil grid for least squares, the actuators for collocation and sampling), each
//! projection onto a mirror's commands, the mirror's surface, and the dense MVM of the same
//! command count (a random matrix of the true shape: commands × slopes), one thread.

use super::*;
use crate::correct::dm::{DmProjection, LatticeCorrector, LatticeDm, Mirror};
use crate::experiment::build::build_reconstructor;
use crate::experiment::spec::dm::lattice_spec;
use crate::pipeline::figure_plan;

/// One row of `bench --dm-only`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DmBenchRow {
    pub n_lenslets: usize,
    pub mirror: String,
    pub projection: String,
    pub commands: usize,
    /// Slopes → FTR → the phase the projection reads (the pupil grid for least squares, the
    /// actuators for collocation and sampling), µs.
    pub ftr_us: f64,
    /// The projection of that phase onto the commands, µs.
    pub projection_us: f64,
    /// The mirror's surface of a command vector (the loop's residual), µs.
    pub surface_us: f64,
    /// Dense commands × slopes product, µs.
    pub mvm_us: f64,
}

/// The lattice points the rows time: (figure, case, coupling or any).
const POINTS: [(&str, &str); 5] = [
    ("ext-dm-hex", "triangular 0° | least-squares"),
    ("ext-dm-hex", "triangular 0° | deconvolution"),
    ("ext-dm-hex", "triangular 0° | sampling"),
    ("ext-elt-m4", "m4 0.5 | least-squares"),
    ("ext-elt-m4", "m4 0.5 | deconvolution"),
];

/// Times each lattice projection of [`POINTS`] (c = 0.3) over `frames` frames.
pub fn dm_rows(frames: usize) -> anyhow::Result<Vec<DmBenchRow>> {
    let mut rows = Vec::new();
    for (id, case) in POINTS {
        let fig = crate::figures::find(id).expect("registered");
        let plan = figure_plan(fig, false)?;
        let Some(p) = plan.points.iter().find(|p| {
            p.case == case
                && matches!(p.config.corrector,
                    crate::experiment::spec::CorrectorSpec::Dm { coupling, .. } if (coupling - 0.3).abs() < 1e-9)
        }) else {
            continue;
        };
        rows.push(time_point(p, frames, "")?);
        // At ELT scale also on the grid a real-time computer would choose: a window giving N
        // small prime factors (4: N = 88 = 2³·11 instead of 86 = 2·43) and the real iterate.
        if id == "ext-elt-m4" && case.ends_with("deconvolution") {
            let mut config = p.config.clone();
            config.reconstructor.window = 4;
            config.reconstructor.extension = Extension::Gerchberg {
                iterations: 2,
                iterate: GerchbergIterate::Real,
            };
            let rtc = p
                .reconfigured(config)
                .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))?;
            rows.push(time_point(&rtc, frames, ", N 88, real iterate")?);
        }
    }
    Ok(rows)
}

/// One row; `ftr_note` is appended to the projection's name (a reconstructor other than the
/// study's).
fn time_point(p: &Point, frames: usize, ftr_note: &str) -> anyhow::Result<DmBenchRow> {
    let (pupil, lenslets) = pupil_and_lenslets(p)?;
    let sensor = build_sensor(p, &pupil, &lenslets)?;
    let mut recon = build_reconstructor(p, sensor.as_ref())?;
    let spec = lattice_spec(&p.config, p.resolved.pitch_m).expect("a lattice point");
    let dm = LatticeDm::new(&spec, &pupil, p.config.telescope.diameter_m)?;
    let projection = match &p.config.corrector {
        crate::experiment::spec::CorrectorSpec::Dm { projection, .. } => *projection,
        _ => DmProjection::LeastSquares,
    };
    let n_cmd = dm.n_commands();
    let mut corrector = LatticeCorrector::new(dm.clone(), &pupil, projection, false)?;
    let nl = lenslets.valid.nrows();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (sx, sy): (Vec<f64>, Vec<f64>) = (0..nl * nl)
        .map(|_| (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
        .unzip();
    let npx = pupil.nrows();
    let mut phase = Array2::<f64>::zeros((npx, npx));
    recon.reconstruct(&sx, &sy);
    recon.phase_pupil(phase.as_slice_mut().expect("standard layout"));
    let grid = &p.resolved.grid;
    let mut sampler = crate::correct::dm::SpectrumSampler::new(
        grid.n(),
        grid.window,
        p.resolved.pitch_m,
        p.config.telescope.diameter_m,
        &dm.positions_m,
    );
    let mut at_actuators = vec![0.0; dm.n_actuators()];
    let ftr_us = if projection == DmProjection::LeastSquares {
        time_us(frames, || {
            recon.reconstruct(&sx, &sy);
            recon.phase_pupil(phase.as_slice_mut().expect("standard layout"));
        })
    } else {
        time_us(frames, || {
            recon.reconstruct(&sx, &sy);
            sampler.sample(recon.spectrum(), 1.0, &mut at_actuators);
        })
    };
    let projection_us = time_us(frames, || {
        std::hint::black_box(corrector.project(&phase));
    });
    let commands: Vec<f64> = (0..n_cmd).map(|_| rng.random_range(-1e-7..1e-7)).collect();
    let mut surface = Array2::<f64>::zeros((npx, npx));
    let mut scratch = dm.make_scratch();
    let surface_us = time_us(frames, || {
        dm.surface_m(&commands, &mut scratch, &mut surface);
    });
    let n_slopes = 2 * lenslets.valid.iter().filter(|&&v| v).count();
    let m = Mat::from_fn(n_cmd, n_slopes, |_, _| rng.random_range(-1.0..1.0));
    let s = Mat::from_fn(n_slopes, 1, |_, _| rng.random_range(-1.0..1.0));
    let mut out = Mat::<f64>::zeros(n_cmd, 1);
    let mvm_us = time_us(frames, || {
        faer::linalg::matmul::matmul(
            out.as_mut(),
            faer::Accum::Replace,
            m.as_ref(),
            s.as_ref(),
            1.0,
            faer::Par::Seq,
        )
    });
    Ok(DmBenchRow {
        n_lenslets: nl,
        mirror: format!("{} ({})", p.case.split(" | ").next().unwrap_or(""), n_cmd),
        projection: format!("{projection:?}{ftr_note}"),
        commands: n_cmd,
        ftr_us,
        projection_us,
        surface_us,
        mvm_us,
    })
}

impl crate::results::Tabular for DmBenchRow {
    const COLUMNS: &'static [&'static str] = &[
        "n_lenslets",
        "mirror",
        "projection",
        "commands",
        "ftr_us",
        "projection_us",
        "surface_us",
        "mvm_us",
    ];
    fn cells(&self) -> Vec<crate::results::Cell> {
        use crate::results::Cell;
        vec![
            Cell::U(self.n_lenslets as u64),
            Cell::S(self.mirror.clone()),
            Cell::S(self.projection.clone()),
            Cell::U(self.commands as u64),
            Cell::F(self.ftr_us),
            Cell::F(self.projection_us),
            Cell::F(self.surface_us),
            Cell::F(self.mvm_us),
        ]
    }
}
