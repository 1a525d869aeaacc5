//! Body forces on the face velocities: gravity, a per-cell external acceleration and a
//! per-cell implicit drag toward a target velocity (the hook the hair–water coupling fills).
use rayon::prelude::*;

use super::grid::{lijk, FaceField, MacGrid};
use super::projection::face_cells;

/// Per-cell forcing, cell-centred (#cells each; empty vectors mean none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Forcing {
    /// External acceleration (force per unit mass), m/s², #cells by 3.
    pub acceleration: Vec<[f64; 3]>,
    /// Drag rate k, 1/s (k = drag coefficient · porosity / density for the coupling), #cells.
    pub drag_k: Vec<f64>,
    /// Velocity the drag pulls toward, m/s, #cells by 3.
    pub drag_target: Vec<[f64; 3]>,
}

impl Forcing {
    /// Whether nothing is set.
    pub fn is_empty(&self) -> bool {
        self.acceleration.is_empty() && self.drag_k.is_empty()
    }
}

/// Applies over `dt` s: u ← (u + dt (g + a) + dt k v_target) / (1 + dt k) on every face, the
/// cell fields averaged from the (one or two) cells beside the face. Backward Euler in the
/// drag, so it is stable for any k ≥ 0 (u tends to v_target as k dt → ∞). `gravity` m/s².
pub fn apply_forces(grid: &MacGrid, vel: &mut FaceField, gravity: [f64; 3], forcing: &Forcing, dt: f64) {
    let has_acc = !forcing.acceleration.is_empty();
    let has_drag = !forcing.drag_k.is_empty();
    for a in 0..3 {
        let d = grid.face_dims(a);
        let g = gravity[a];
        vel.u[a].par_iter_mut().enumerate().with_min_len(1024).for_each(|(f, u)| {
            let mut acc = g;
            let (mut k, mut target) = (0.0, 0.0);
            if has_acc || has_drag {
                let (lo, hi) = face_cells(grid, a, lijk(d, f));
                let cells = [lo, hi];
                let n = cells.iter().flatten().count() as f64;
                for c in cells.iter().flatten() {
                    if has_acc {
                        acc += forcing.acceleration[*c][a] / n;
                    }
                    if has_drag {
                        k += forcing.drag_k[*c] / n;
                        target += forcing.drag_k[*c] * forcing.drag_target[*c][a] / n;
                    }
                }
            }
            // target holds mean(k v); k mean(k).
            *u = (*u + dt * acc + dt * target) / (1.0 + dt * k);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implicit_drag_is_stable_and_reaches_the_target_at_huge_k() {
        let g = MacGrid::new([3, 3, 3], 0.1, [0.0; 3]);
        let mut v = FaceField::zeros(&g);
        v.u[0].iter_mut().for_each(|x| *x = 5.0);
        let n = g.cell_count();
        let f = Forcing { acceleration: vec![], drag_k: vec![1e12; n], drag_target: vec![[-1.0, 2.0, 0.5]; n] };
        apply_forces(&g, &mut v, [0.0, -9.81, 0.0], &f, 0.01);
        assert!(v.u[0].iter().all(|x| (x + 1.0).abs() < 1e-6));
        assert!(v.u[1].iter().all(|x| (x - 2.0).abs() < 1e-6));
        // Moderate k: between the start and the target, never overshooting.
        let mut w = FaceField::zeros(&g);
        let f2 = Forcing { acceleration: vec![[1.0, 0.0, 0.0]; n], drag_k: vec![50.0; n], drag_target: vec![[3.0, 0.0, 0.0]; n] };
        apply_forces(&g, &mut w, [0.0; 3], &f2, 0.1);
        let expect = (0.1 * 1.0 + 0.1 * 50.0 * 3.0) / (1.0 + 5.0);
        assert!(w.u[0].iter().all(|x| (x - expect).abs() < 1e-12));
    }
}
