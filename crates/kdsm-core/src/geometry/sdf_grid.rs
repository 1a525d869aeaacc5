//! Conservative bounds on a signed distance from a coarse grid of samples.
//!
//! A signed distance is 1-Lipschitz, so the value at a cell centre bounds the value anywhere
//! in the cell to within half the cell diagonal. Pushout uses these bounds to skip the exact
//! (BVH) query for the particles that are certainly farther than the hair thickness from
//! the body, which is most of them, without ever skipping one that is not.
use rayon::prelude::*;

use super::sdf::SignedDistance;

/// Signed distances sampled at cell centres of a regular grid that covers a body's box.
#[derive(Clone, Debug)]
pub struct DistanceBounds {
    origin: [f32; 3],
    cell: f32,
    dims: [usize; 3],
    /// Signed distance at each cell centre, m; x fastest.
    values: Vec<f32>,
    /// Half the cell diagonal, m.
    half_diagonal: f32,
    /// Every point outside the grid is at least this far outside the body, m.
    outside_margin: f32,
}

impl DistanceBounds {
    /// Samples `sdf` over the box `lo..hi` (the body's bounds, m) grown by `margin` m, with
    /// cubic cells of about `cell` m (at most 256 cells per axis).
    pub fn new(sdf: &dyn SignedDistance, lo: [f32; 3], hi: [f32; 3], margin: f32, cell: f32) -> DistanceBounds {
        let mut cell = cell.max(1e-6);
        for k in 0..3 {
            let extent = hi[k] - lo[k] + 2.0 * margin;
            cell = cell.max(extent / 256.0);
        }
        let origin = [lo[0] - margin, lo[1] - margin, lo[2] - margin];
        let dims: [usize; 3] =
            std::array::from_fn(|k| (((hi[k] - lo[k] + 2.0 * margin) / cell).ceil() as usize).max(1));
        let n = dims[0] * dims[1] * dims[2];
        let values: Vec<f32> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|idx| {
                let i = idx % dims[0];
                let j = (idx / dims[0]) % dims[1];
                let k = idx / (dims[0] * dims[1]);
                let c = [
                    origin[0] + (i as f32 + 0.5) * cell,
                    origin[1] + (j as f32 + 0.5) * cell,
                    origin[2] + (k as f32 + 0.5) * cell,
                ];
                sdf.signed_distance(c)
            })
            .collect();
        DistanceBounds { origin, cell, dims, values, half_diagonal: 0.5 * cell * 3f32.sqrt(), outside_margin: margin }
    }

    /// (lower, upper) bounds of the signed distance at `p`, m. Outside the grid the lower
    /// bound is the margin the grid was grown by and the upper bound is infinite.
    #[inline]
    pub fn bounds(&self, p: [f32; 3]) -> (f32, f32) {
        let mut idx = [0usize; 3];
        for k in 0..3 {
            let u = (p[k] - self.origin[k]) / self.cell;
            if !(u >= 0.0 && u < self.dims[k] as f32) {
                return (self.outside_margin, f32::INFINITY);
            }
            idx[k] = u as usize;
        }
        let v = self.values[idx[0] + self.dims[0] * (idx[1] + self.dims[1] * idx[2])];
        (v - self.half_diagonal, v + self.half_diagonal)
    }

    /// Cell edge length, m.
    pub fn cell_size(&self) -> f32 {
        self.cell
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::sdf::Sphere;

    #[test]
    fn bounds_contain_the_true_distance() {
        let s = Sphere { center: [0.1, -0.2, 0.3], radius: 0.5 };
        let g = DistanceBounds::new(&s, [-0.4, -0.7, -0.2], [0.6, 0.3, 0.8], 0.1, 0.07);
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        for _ in 0..20000 {
            let p = [0.1 + 0.9 * rnd(), -0.2 + 0.9 * rnd(), 0.3 + 0.9 * rnd()];
            let (lo, hi) = g.bounds(p);
            let d = s.signed_distance(p);
            assert!(lo <= d + 1e-6 && d <= hi + 1e-6, "{lo} <= {d} <= {hi} at {p:?}");
        }
    }
}
