//! The water surface as a closed triangle mesh, by the crate's marching tetrahedra.
use crate::geometry::isosurface::marching_tetrahedra;

use super::grid::MacGrid;

/// The zero set of max(φ, -φ_solid) (`phi`, `solid_phi` #cells, m) as a triangle mesh,
/// normals pointing out of the water: (vertices #V by 3 in m, triangles #T by 3). The grid
/// is padded with one layer of air cells so the mesh closes at the domain walls.
pub fn water_mesh(grid: &MacGrid, phi: &[f64], solid_phi: &[f64]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let [nx, ny, nz] = grid.dims;
    let d = [nx + 2, ny + 2, nz + 2];
    // A padding sample mirrors the magnitude of the nearest interior one, so water touching a
    // wall ends exactly on the wall (half way between the two samples) and air stays air.
    let mut values = vec![0.0f32; d[0] * d[1] * d[2]];
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let inner = [i.clamp(1, nx) - 1, j.clamp(1, ny) - 1, k.clamp(1, nz) - 1];
                let c = grid.idx(inner[0], inner[1], inner[2]);
                let v = phi[c].max(-solid_phi[c]) as f32;
                let pad = i == 0 || j == 0 || k == 0 || i == nx + 1 || j == ny + 1 || k == nz + 1;
                values[i + d[0] * (j + d[1] * k)] = if pad { v.abs().max(1e-6 * grid.h as f32) } else { v };
            }
        }
    }
    let o = grid.lattice_origin(None);
    let h = grid.h;
    let origin = [(o[0] - h) as f32, (o[1] - h) as f32, (o[2] - h) as f32];
    marching_tetrahedra(&values, d, origin, h as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::isosurface::{enclosed_volume, is_closed_manifold};
    use crate::water::level_set::box_phi;

    #[test]
    fn a_tank_of_water_meshes_closed_with_its_volume() {
        let g = MacGrid::new([8, 8, 8], 0.125, [0.0; 3]);
        let phi = box_phi(&g, [-1.0; 3], [2.0, 0.4, 2.0]);
        let (v, t) = water_mesh(&g, &phi, &vec![1.0; g.cell_count()]);
        assert!(is_closed_manifold(&t));
        let vol = enclosed_volume(&v, &t);
        assert!((vol - 0.4).abs() < 0.01, "{vol}");
    }
}
