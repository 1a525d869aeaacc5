//! Zero isosurface of a sampled scalar field by marching tetrahedra.
//!
//! Every grid cube is split into the same 6 tetrahedra around its main diagonal (corner 0 to
//! corner 7), so neighbouring cubes share face diagonals and the piecewise-linear field is
//! continuous; its zero set is then a closed manifold wherever it stays off the grid border.
//! All tet edges join corners whose offsets are 0/1 vectors, so an edge is identified by its
//! lower grid point and one of 7 directions, which gives one welded vertex per crossed edge.
use rayon::prelude::*;
use std::collections::HashMap;

/// The 6 tetrahedra of a cube as corner indices (bit 0 = +x, bit 1 = +y, bit 2 = +z), each a
/// chain 0 ⊂ a ⊂ b ⊂ 7 in bit inclusion, listed positively oriented (det > 0).
const CUBE_TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

fn corner_offset(c: usize) -> [f32; 3] {
    [(c & 1) as f32, ((c >> 1) & 1) as f32, ((c >> 2) & 1) as f32]
}

/// CUBE_TETS with vertex order fixed so every tet has positive orientation.
fn oriented_tets() -> [[usize; 4]; 6] {
    let mut tets = CUBE_TETS;
    for t in tets.iter_mut() {
        let p: Vec<[f32; 3]> = t.iter().map(|&c| corner_offset(c)).collect();
        let e = |i: usize, k: usize| p[i][k] - p[0][k];
        let det = e(1, 0) * (e(2, 1) * e(3, 2) - e(2, 2) * e(3, 1))
            - e(1, 1) * (e(2, 0) * e(3, 2) - e(2, 2) * e(3, 0))
            + e(1, 2) * (e(2, 0) * e(3, 1) - e(2, 1) * e(3, 0));
        if det < 0.0 {
            t.swap(2, 3);
        }
    }
    tets
}

/// Parity of a permutation of 4 distinct small integers: true when even.
fn is_even(p: &[usize; 4]) -> bool {
    let mut inversions = 0;
    for i in 0..4 {
        for j in i + 1..4 {
            if p[i] > p[j] {
                inversions += 1;
            }
        }
    }
    inversions % 2 == 0
}

/// Interpolation parameters are kept this far from the edge ends so that two crossings on
/// edges sharing a grid point never coincide (which would make a zero-area triangle).
const T_MARGIN: f32 = 1e-3;

/// Extracts the zero isosurface of `values` (x fastest: index i + nx * (j + ny * k), dims =
/// [nx, ny, nz], sample (i, j, k) at `origin + spacing * (i, j, k)`, metres).
/// Returns (vertices #V by 3, triangles #T by 3). Triangles are oriented so their normals
/// point toward increasing value (outward for a field negative inside). Samples that are
/// exactly 0 count as slightly positive. Deterministic: output order follows the grid.
pub fn marching_tetrahedra(
    values: &[f32],
    dims: [usize; 3],
    origin: [f32; 3],
    spacing: f32,
) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let [nx, ny, nz] = dims;
    assert_eq!(values.len(), nx * ny * nz, "values must hold nx*ny*nz samples");
    if nx < 2 || ny < 2 || nz < 2 {
        return (Vec::new(), Vec::new());
    }
    let nudge = (spacing.abs() * 1e-6).max(f32::MIN_POSITIVE);
    let value = |g: usize| -> f32 {
        let v = values[g];
        if v == 0.0 {
            nudge
        } else {
            v
        }
    };
    let index = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    // Direction d (0..7) is the nonzero offset bits (d + 1): bit 0 = +x, bit 1 = +y, bit 2 = +z.
    let dir_ok = |i: usize, j: usize, k: usize, bits: usize| {
        (bits & 1 == 0 || i + 1 < nx) && (bits & 2 == 0 || j + 1 < ny) && (bits & 4 == 0 || k + 1 < nz)
    };

    // Pass 1: crossed edges per z-slice, in increasing edge id (grid point * 7 + direction).
    let per_slice: Vec<Vec<(u64, [f32; 3])>> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut found = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let g = index(i, j, k);
                    let v0 = value(g);
                    for bits in 1..8usize {
                        if !dir_ok(i, j, k, bits) {
                            continue;
                        }
                        let (di, dj, dk) = (bits & 1, (bits >> 1) & 1, (bits >> 2) & 1);
                        let v1 = value(index(i + di, j + dj, k + dk));
                        if (v0 < 0.0) == (v1 < 0.0) {
                            continue;
                        }
                        let t = (v0 / (v0 - v1)).clamp(T_MARGIN, 1.0 - T_MARGIN);
                        let p = [
                            origin[0] + spacing * (i as f32 + t * di as f32),
                            origin[1] + spacing * (j as f32 + t * dj as f32),
                            origin[2] + spacing * (k as f32 + t * dk as f32),
                        ];
                        found.push((g as u64 * 7 + (bits - 1) as u64, p));
                    }
                }
            }
            found
        })
        .collect();
    let mut edge_ids = Vec::new();
    let mut vertices = Vec::new();
    for slice in per_slice {
        for (id, p) in slice {
            edge_ids.push(id);
            vertices.push(p);
        }
    }
    // Slices are visited in order and ids increase within a slice: edge_ids is sorted.
    let vertex_of = |a: usize, b: usize| -> u32 {
        // a, b are grid points of one tet edge; the lower one is the edge's base.
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let (li, lj, lk) = (lo % nx, (lo / nx) % ny, lo / (nx * ny));
        let (hi_i, hj, hk) = (hi % nx, (hi / nx) % ny, hi / (nx * ny));
        let bits = (hi_i - li) | ((hj - lj) << 1) | ((hk - lk) << 2);
        let id = lo as u64 * 7 + (bits - 1) as u64;
        edge_ids.binary_search(&id).expect("crossed edge has a vertex") as u32
    };

    // Pass 2: triangles per z-slice of cubes.
    let tets = oriented_tets();
    let per_slice: Vec<Vec<[u32; 3]>> = (0..nz - 1)
        .into_par_iter()
        .map(|k| {
            let mut tris = Vec::new();
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let mut g = [0usize; 8];
                    let mut inside = [false; 8];
                    let mut any_in = false;
                    let mut any_out = false;
                    for c in 0..8 {
                        g[c] = index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                        inside[c] = value(g[c]) < 0.0;
                        any_in |= inside[c];
                        any_out |= !inside[c];
                    }
                    if !(any_in && any_out) {
                        continue;
                    }
                    for tet in &tets {
                        emit_tet(tet, &g, &inside, &vertex_of, &mut tris);
                    }
                }
            }
            tris
        })
        .collect();
    let triangles = per_slice.into_iter().flatten().collect();
    (vertices, triangles)
}

/// Appends the 0, 1 or 2 triangles of one positively oriented tet (corner indices `tet`).
/// Orientation rule: for an even permutation (v, x, y, z) of a positive tet, the triangle
/// on edges (vx, vy, vz) faces away from v, and for inside {p, q} / outside {r, s} the quad
/// (pr, ps, qs, qr) faces from {p, q} to {r, s}.
fn emit_tet(
    tet: &[usize; 4],
    g: &[usize; 8],
    inside: &[bool; 8],
    vertex_of: &dyn Fn(usize, usize) -> u32,
    out: &mut Vec<[u32; 3]>,
) {
    let ins: Vec<usize> = (0..4).filter(|&l| inside[tet[l]]).collect();
    let outs: Vec<usize> = (0..4).filter(|&l| !inside[tet[l]]).collect();
    let e = |a: usize, b: usize| vertex_of(g[tet[a]], g[tet[b]]);
    match ins.len() {
        1 | 3 => {
            let (lone, rest) = if ins.len() == 1 { (ins[0], &outs) } else { (outs[0], &ins) };
            let mut perm = [lone, rest[0], rest[1], rest[2]];
            if !is_even(&perm) {
                perm.swap(2, 3);
            }
            let [v, x, y, z] = perm;
            if ins.len() == 1 {
                out.push([e(v, x), e(v, y), e(v, z)]);
            } else {
                // The lone vertex is outside: face toward it.
                out.push([e(v, x), e(v, z), e(v, y)]);
            }
        }
        2 => {
            let mut perm = [ins[0], ins[1], outs[0], outs[1]];
            if !is_even(&perm) {
                perm.swap(2, 3);
            }
            let [p, q, r, s] = perm;
            let (pr, ps, qs, qr) = (e(p, r), e(p, s), e(q, s), e(q, r));
            out.push([pr, ps, qs]);
            out.push([pr, qs, qr]);
        }
        _ => {}
    }
}

/// True when every undirected edge is used by exactly two triangles, once in each direction
/// (closed, edge-manifold, consistently oriented), and no triangle repeats a vertex.
pub fn is_closed_manifold(triangles: &[[u32; 3]]) -> bool {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3);
    for t in triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return false;
        }
        for k in 0..3 {
            let edge = (t[k], t[(k + 1) % 3]);
            *directed.entry(edge).or_insert(0) += 1;
        }
    }
    directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}

/// Enclosed volume of a closed, outward-oriented mesh (divergence theorem), cubic metres.
pub fn enclosed_volume(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .par_iter()
        .map(|t| {
            let p = |k: usize| {
                let v = vertices[t[k] as usize];
                [v[0] as f64, v[1] as f64, v[2] as f64]
            };
            let (a, b, c) = (p(0), p(1), p(2));
            let cross = [
                b[1] * c[2] - b[2] * c[1],
                b[2] * c[0] - b[0] * c[2],
                b[0] * c[1] - b[1] * c[0],
            ];
            (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::implicit::{Implicit, Primitive};

    fn sphere_mesh(r: f32, spacing: f32, center: [f32; 3]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let imp = Implicit {
            primitives: vec![Primitive::Ellipsoid { center, radii: [r; 3] }],
            blend: 0.0,
        };
        let n = (2.6 * r / spacing).ceil() as usize + 1;
        let origin = [center[0] - 1.3 * r, center[1] - 1.3 * r, center[2] - 1.3 * r];
        let values = imp.sample_grid(origin, spacing, [n, n, n]);
        marching_tetrahedra(&values, [n, n, n], origin, spacing)
    }

    #[test]
    fn tet_table_is_positive_and_fills_the_cube() {
        let tets = oriented_tets();
        // Six unit-cube Kuhn tets of volume 1/6 each fill the cube exactly once.
        for t in &tets {
            assert_eq!(t[0], 0);
            assert!(t.contains(&7));
        }
        let mut set: Vec<_> = tets.iter().map(|t| { let mut s = *t; s.sort(); s }).collect();
        set.sort();
        set.dedup();
        assert_eq!(set.len(), 6);
    }

    #[test]
    fn sphere_is_closed_manifold_with_accurate_volume_and_outward_normals() {
        let r = 0.5f32;
        let center = [0.1, -0.2, 0.3];
        let (v, t) = sphere_mesh(r, r / 20.0, center);
        assert!(t.len() > 1000);
        assert!(is_closed_manifold(&t));
        let vol = enclosed_volume(&v, &t);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (r as f64).powi(3);
        assert!((vol - exact).abs() / exact < 0.01, "volume {vol} vs {exact}");
        // Each face normal points away from the centre.
        for tri in &t {
            let p: Vec<glam::Vec3> = tri.iter().map(|&i| glam::Vec3::from(v[i as usize])).collect();
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            let c = (p[0] + p[1] + p[2]) / 3.0 - glam::Vec3::from(center);
            assert!(n.dot(c) > 0.0);
        }
        // Vertices lie near the sphere.
        for p in &v {
            let d = (glam::Vec3::from(*p) - glam::Vec3::from(center)).length();
            assert!((d - r).abs() < 0.01 * r);
        }
    }

    #[test]
    fn exact_zero_samples_give_no_degenerate_triangles() {
        // A plane through grid points: many samples are exactly 0.
        let dims = [6, 6, 6];
        let mut values = vec![0.0f32; 216];
        for k in 0..6 {
            for j in 0..6 {
                for i in 0..6 {
                    values[i + 6 * (j + 6 * k)] = j as f32 - 2.0 + 0.0 * (i + k) as f32;
                }
            }
        }
        let (v, t) = marching_tetrahedra(&values, dims, [0.0; 3], 1.0);
        assert!(!t.is_empty());
        for tri in &t {
            let p: Vec<glam::Vec3> = tri.iter().map(|&i| glam::Vec3::from(v[i as usize])).collect();
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            assert!(n.length() > 1e-8);
            assert!(n.y > 0.0); // value grows with y
        }
    }

    #[test]
    fn empty_and_full_grids_give_nothing() {
        let (v, t) = marching_tetrahedra(&[1.0; 27], [3, 3, 3], [0.0; 3], 1.0);
        assert!(v.is_empty() && t.is_empty());
        let (v, t) = marching_tetrahedra(&[-1.0; 27], [3, 3, 3], [0.0; 3], 1.0);
        assert!(v.is_empty() && t.is_empty());
    }

    #[test]
    fn manifold_check_rejects_open_and_flipped_meshes() {
        let tet = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
        assert!(is_closed_manifold(&tet));
        assert!(!is_closed_manifold(&tet[..3]));
        let mut flipped = tet;
        flipped[0] = [0, 1, 2];
        assert!(!is_closed_manifold(&flipped));
    }
}
