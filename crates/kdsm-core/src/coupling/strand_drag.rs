//! Water drag on individually simulated strands (docs/design.md §3.8, "Water → hair"): the
//! same law as the dynamic KDSM's water drag, per hair particle instead of per KDSM vertex.
//!
//! A particle under water (φ < 0 at it) is pulled toward the water velocity there at the
//! drag rate `rate` (1/s): force `rate · m · (u_water − v)` on a particle of mass m, so its
//! velocity relative to still-standing water decays like `e^{−rate·t}` when nothing else
//! acts. The strand solver takes it implicitly (`dynamics::hair::HairSim::drag`), stable at
//! any rate. A particle out of the water (or outside the grid) gets rate 0: no force at all.
use rayon::prelude::*;

use super::sample::{blend, stencil};
use crate::water::grid::MacGrid;

/// Per particle at `points` (#P by 3, m): the drag rate (1/s; `rate` where the water's
/// level set `phi` (#cells, m, negative in water) is negative there, else 0) and the water
/// velocity (m/s) from the cell-centred `velocity` (#cells by 3), both trilinear. (#P)
pub fn strand_water_drag(grid: &MacGrid, phi: &[f64], velocity: &[[f64; 3]], points: &[[f32; 3]], rate: f64) -> Vec<(f64, [f64; 3])> {
    points
        .par_iter()
        .with_min_len(1024)
        .map(|p| {
            let Some((b, f)) = stencil(grid, [p[0] as f64, p[1] as f64, p[2] as f64]) else {
                return (0.0, [0.0; 3]);
            };
            let d = blend(grid, b, f, 0.0, |c, w, acc| acc + w * phi[c]);
            if !(d < 0.0) || !(rate > 0.0) {
                return (0.0, [0.0; 3]);
            }
            let u = blend(grid, b, f, [0.0; 3], |c, w, mut acc| {
                for a in 0..3 {
                    acc[a] += w * velocity[c][a];
                }
                acc
            });
            (rate, u)
        })
        .collect()
}
