//! Trilinear sampling of cell-centred water fields (the level set φ, the cell velocity) at
//! arbitrary points: the hair particles and the KDSM vertices.
use rayon::prelude::*;

use crate::water::grid::MacGrid;

/// Cell (lower corner index) and weights of `p` (m) among the cell centres of `grid`, or None
/// when `p` lies outside the domain box. Points between the outermost centres and the walls
/// clamp to the outer centres.
#[inline]
pub(crate) fn stencil(grid: &MacGrid, p: [f64; 3]) -> Option<([usize; 3], [f64; 3])> {
    let mut base = [0usize; 3];
    let mut frac = [0.0; 3];
    for a in 0..3 {
        let x = (p[a] - grid.origin[a]) / grid.h;
        if !(x >= 0.0 && x <= grid.dims[a] as f64) {
            return None;
        }
        let u = (x - 0.5).clamp(0.0, (grid.dims[a] - 1) as f64);
        let i = (u.floor() as usize).min(grid.dims[a].saturating_sub(2));
        base[a] = i;
        frac[a] = if grid.dims[a] > 1 { u - i as f64 } else { 0.0 };
    }
    Some((base, frac))
}

/// Σ over the 8 corners of the stencil of weight · f(cell index).
#[inline]
pub(crate) fn blend<T, F>(grid: &MacGrid, base: [usize; 3], frac: [f64; 3], zero: T, mut f: F) -> T
where
    F: FnMut(usize, f64, T) -> T,
{
    let mut acc = zero;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let idx = [base[0] + dx, base[1] + dy, base[2] + dz];
                if (0..3).any(|a| idx[a] >= grid.dims[a]) {
                    continue;
                }
                let w = (if dx == 1 { frac[0] } else { 1.0 - frac[0] })
                    * (if dy == 1 { frac[1] } else { 1.0 - frac[1] })
                    * (if dz == 1 { frac[2] } else { 1.0 - frac[2] });
                if w != 0.0 {
                    acc = f(grid.idx(idx[0], idx[1], idx[2]), w, acc);
                }
            }
        }
    }
    acc
}

/// A cell-centred scalar field `values` (#cells) at `points` (#P by 3, m), trilinear;
/// `outside` for points outside the domain. (#P)
pub fn sample_scalar(grid: &MacGrid, values: &[f64], points: &[[f32; 3]], outside: f64) -> Vec<f64> {
    points
        .par_iter()
        .with_min_len(1024)
        .map(|p| match stencil(grid, [p[0] as f64, p[1] as f64, p[2] as f64]) {
            None => outside,
            Some((b, f)) => blend(grid, b, f, 0.0, |c, w, acc| acc + w * values[c]),
        })
        .collect()
}

/// A cell-centred vector field `values` (#cells by 3) at `points` (#P by 3, m), trilinear;
/// zero outside the domain. (#P by 3)
pub fn sample_vector(grid: &MacGrid, values: &[[f64; 3]], points: &[[f32; 3]]) -> Vec<[f64; 3]> {
    points
        .par_iter()
        .with_min_len(1024)
        .map(|p| match stencil(grid, [p[0] as f64, p[1] as f64, p[2] as f64]) {
            None => [0.0; 3],
            Some((b, f)) => blend(grid, b, f, [0.0; 3], |c, w, mut acc| {
                for a in 0..3 {
                    acc[a] += w * values[c][a];
                }
                acc
            }),
        })
        .collect()
}
