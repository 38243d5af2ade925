//! The mirror as its users see it: a command vector, the commands that are driven, and the
//! surface they make on the pupil grid. The Fried-geometry [`Dm`] and the lattice mirrors
//! ([`super::lattice::LatticeDm`]) both implement it, so the loop's residual and the calibrated
//! MVM's push–pull do not depend on where the actuators sit.

use super::Dm;
use ndarray::{Array2, ArrayView2};

/// A deformable mirror: commands (metres of OPD) in, surface on the pupil grid out.
pub trait Mirror: Send {
    /// Length of the command vector.
    fn n_commands(&self) -> usize;
    /// Indices of the driven commands, ascending (the others stay at zero).
    fn driven(&self) -> Vec<usize>;
    /// Side of the pupil grid the surface is formed on.
    fn pupil_px(&self) -> usize;
    /// Scratch for [`Mirror::surface_m`].
    fn make_scratch(&self) -> Array2<f64>;
    /// The surface `Σ aᵢ IFᵢ` (metres) of `commands` on the pupil grid.
    fn surface_m(&self, commands: &[f64], scratch: &mut Array2<f64>, out: &mut Array2<f64>);
}

impl Mirror for Dm {
    fn n_commands(&self) -> usize {
        self.n_side * self.n_side
    }

    fn driven(&self) -> Vec<usize> {
        let n = self.n_side;
        (0..n * n).filter(|&k| self.valid[[k / n, k % n]]).collect()
    }

    fn pupil_px(&self) -> usize {
        Dm::pupil_px(self)
    }

    fn make_scratch(&self) -> Array2<f64> {
        Dm::make_scratch(self)
    }

    fn surface_m(&self, commands: &[f64], scratch: &mut Array2<f64>, out: &mut Array2<f64>) {
        let n = self.n_side;
        let a = ArrayView2::from_shape((n, n), commands).expect("n_side² commands");
        self.opd_m(a, scratch, out);
    }
}
