//! The Gerchberg routine's iterates against each other and against their references.

use super::*;
use crate::reconstruct::grid::ReconGrid;
use crate::reconstruct::model::{
    FriedModel, HudginModel, ModifiedHudginModel, SampledModel, ShackHartmannModel,
};

/// The real iterate from slopes off the grid gives the bits of the grid routine run on those
/// slopes scattered onto zeroed grids, with every slope re-inserted or a trusted subset, for a
/// fixed count and at convergence.
#[test]
fn the_scattered_real_iterate_gives_the_grid_bits() {
    let (nl, w) = (12, 2);
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let n = grid.n();
    let valid = |i: usize, j: usize| {
        let (y, x) = (i as f64 - 5.5, j as f64 - 5.5);
        (1.5..6.2).contains(&(x * x + y * y).sqrt())
    };
    let trusted = |i: usize, j: usize| valid(i, j) && !(i + 2 * j).is_multiple_of(5);
    let (x, y): (Vec<f32>, Vec<f32>) = (0..nl * nl)
        .map(|k| (((k * 37) % 11) as f32 - 5.0, ((k * 53) % 13) as f32 - 6.0))
        .unzip();
    let to_grid = |k: usize| (k / nl + w) * n + k % nl + w;
    let cells = |keep: &dyn Fn(usize, usize) -> bool| -> Vec<(usize, usize)> {
        (0..nl * nl)
            .filter(|&k| keep(k / nl, k % nl))
            .map(|k| (k, to_grid(k)))
            .collect()
    };
    let model = ShackHartmannModel {
        samples_per_lenslet: 4,
    };
    let projector = GerchbergProjector::<f32>::new(&SampledModel::new(&model, &grid));
    let fft = Fft2::new(n, &mut rustfft::FftPlanner::new());
    let all = cells(&valid);
    let mut zero_cells = vec![true; n * n];
    all.iter().for_each(|&(_, g)| zero_cells[g] = false);
    let zero_runs: Vec<_> = MaskIndex::new(&zero_cells).inside_runs;
    for subset in [false, true] {
        let reinserted = if subset { cells(&trusted) } else { all.clone() };
        let mut mask = vec![false; n * n];
        reinserted.iter().for_each(|&(_, g)| mask[g] = true);
        let plan = GerchbergPlan {
            mask: &MaskIndex::new(&mask),
            input_rows: w..w + nl,
            projector: &projector,
            fft: &fft,
        };
        for stop in [
            Stop::After(3),
            Stop::Converged {
                tolerance: 1e-3,
                max_iterations: 40,
            },
        ] {
            let (mut sx, mut sy) = (vec![0.0f32; n * n], vec![0.0f32; n * n]);
            for &(k, g) in &all {
                (sx[g], sy[g]) = (x[k], y[k]);
            }
            let mut on_grid = GerchbergScratch::new(n);
            let mut fs = fft.make_scratch();
            let done = gerchberg_real(&mut sx, &mut sy, stop, &plan, &mut on_grid, &mut fs);
            let mut off_grid = GerchbergScratch::new(n);
            // A scratch holding another frame's values, as in a loop.
            off_grid.ex.fill(Complex::new(1.0, -2.0));
            let src = Scattered {
                x: &x,
                y: &y,
                all: &runs(all.iter().copied()),
                zero_runs: &zero_runs,
                reinserted: &runs(reinserted.iter().copied()),
            };
            let done_off = gerchberg_real_scattered(&src, stop, &plan, &mut off_grid, &mut fs);
            assert_eq!(done, done_off, "{stop:?} subset {subset}: iterations");
            let bits = |g: &GerchbergScratch<f32>| -> Vec<(u32, u32)> {
                g.ex.iter()
                    .map(|z| (z.re.to_bits(), z.im.to_bits()))
                    .collect()
            };
            assert!(
                bits(&on_grid) == bits(&off_grid),
                "{stop:?} subset {subset}"
            );
            assert!(on_grid.packed && off_grid.packed);
        }
    }
}

#[test]
fn the_packed_projector_is_real_off_the_nyquist_lines_for_every_model() {
    let grid = ReconGrid::new(40, 4, 0.2).unwrap();
    let models: [&dyn crate::reconstruct::model::ForwardModel; 5] = [
        &ShackHartmannModel {
            samples_per_lenslet: 4,
        },
        &ShackHartmannModel {
            samples_per_lenslet: 7,
        },
        &HudginModel,
        &ModifiedHudginModel,
        &FriedModel,
    ];
    for model in models {
        let g = SampledModel::new(model, &grid);
        let p = GerchbergProjector::<f32>::new(&g);
        assert!(p.packed.has_real_a(), "the one-product path is taken");
    }
}
