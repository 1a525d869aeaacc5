//! The water level set φ at cell centres (m, negative in water) and the quantities read from
//! it: the water region clipped by solids, its volume, and normals.
use rayon::prelude::*;

use super::grid::{sample, MacGrid};

/// The level set of water clipped by solids: max(φ, -φ_solid), m (negative where there is
/// water outside every solid). `phi` and `solid_phi` are #cells (solid_phi negative inside).
pub fn clipped(phi: &[f64], solid_phi: &[f64]) -> Vec<f64> {
    phi.par_iter().zip(solid_phi.par_iter()).map(|(&p, &s)| p.max(-s)).collect()
}

/// Fraction of a cell of edge `h` that is inside (φ < 0), a linear ramp of width h across
/// the interface: clamp(½ - φ/h, 0, 1).
#[inline]
pub fn inside_fraction(phi: f64, h: f64) -> f64 {
    (0.5 - phi / h).clamp(0.0, 1.0)
}

/// Volume of water, m³: Σ over cells of `inside_fraction(max(φ, -φ_solid))` h³, summed in
/// fixed chunk order (deterministic). `phi`, `solid_phi` #cells.
pub fn water_volume(grid: &MacGrid, phi: &[f64], solid_phi: &[f64]) -> f64 {
    let h = grid.h;
    let f: Vec<f64> = phi.par_iter().zip(solid_phi.par_iter()).map(|(&p, &s)| inside_fraction(p.max(-s), h)).collect();
    super::det_sum(&f) * h * h * h
}

/// Unit normal of φ (direction of increasing φ) at `p` (m), by central differences of the
/// trilinear interpolant with step h; [0, 1, 0] where the gradient vanishes.
pub fn normal(grid: &MacGrid, phi: &[f64], p: [f64; 3]) -> [f64; 3] {
    let (d, o, h) = (grid.dims, grid.lattice_origin(None), grid.h);
    let mut g = [0.0; 3];
    for a in 0..3 {
        let mut lo = p;
        let mut hi = p;
        lo[a] -= 0.5 * h;
        hi[a] += 0.5 * h;
        g[a] = (sample(phi, d, o, h, hi) - sample(phi, d, o, h, lo)) / h;
    }
    let l = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    if l > 1e-12 {
        [g[0] / l, g[1] / l, g[2] / l]
    } else {
        [0.0, 1.0, 0.0]
    }
}

/// φ of an axis-aligned box [lo, hi] (m) sampled at the cell centres of `grid`: a signed
/// distance (exact outside and inside), #cells.
pub fn box_phi(grid: &MacGrid, lo: [f64; 3], hi: [f64; 3]) -> Vec<f64> {
    grid.centers().par_iter().map(|&p| box_distance(p, lo, hi)).collect()
}

/// Signed distance from `p` to the box [lo, hi], m (negative inside).
pub fn box_distance(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let mut out = 0.0f64;
    let mut inside = f64::NEG_INFINITY;
    for a in 0..3 {
        let c = 0.5 * (lo[a] + hi[a]);
        let e = 0.5 * (hi[a] - lo[a]);
        let q = (p[a] - c).abs() - e;
        out += q.max(0.0).powi(2);
        inside = inside.max(q);
    }
    if inside > 0.0 { out.sqrt() } else { inside }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_of_a_box_of_water_is_exact_for_grid_aligned_faces() {
        let g = MacGrid::new([10, 10, 10], 0.1, [0.0; 3]);
        let phi = box_phi(&g, [-1.0, -1.0, -1.0], [2.0, 0.43, 2.0]);
        let solid = vec![1.0; g.cell_count()];
        let v = water_volume(&g, &phi, &solid);
        assert!((v - 0.43).abs() < 1e-9, "{v}");
        // A solid occupying the lower half removes its share of the water.
        let s: Vec<f64> = phi.iter().zip(g.centers()).map(|(_, c)| c[1] - 0.2).collect();
        let v2 = water_volume(&g, &phi, &s);
        assert!((v2 - 0.23).abs() < 1e-9, "{v2}");
    }
}
