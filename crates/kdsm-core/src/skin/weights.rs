//! Skin weights of the KDSM vertices: transferred from the body surface, smoothed over tets.
use rayon::prelude::*;

/// Weights at points from their closest body-surface points: the barycentric blend of the
/// closest triangle's vertex weights. `body_weights` #N by J (row-major), `triangles` #M by 3,
/// `closest_triangle` #V, `closest_bary` #V by 3. Returns #V by J, rows normalized.
pub fn transfer_weights(
    body_weights: &[f32],
    joints: usize,
    triangles: &[[u32; 3]],
    closest_triangle: &[u32],
    closest_bary: &[[f32; 3]],
) -> Vec<f32> {
    let mut out = vec![0f32; closest_triangle.len() * joints];
    out.par_chunks_mut(joints.max(1)).enumerate().for_each(|(v, row)| {
        let tri = triangles[closest_triangle[v] as usize];
        let b = closest_bary[v];
        for (corner, &bw) in tri.iter().zip(b.iter()) {
            let src = &body_weights[*corner as usize * joints..(*corner as usize + 1) * joints];
            for (o, s) in row.iter_mut().zip(src) {
                *o += bw.max(0.0) * s;
            }
        }
        normalize(row);
    });
    out
}

fn normalize(row: &mut [f32]) {
    let s: f32 = row.iter().sum();
    if s > 0.0 {
        row.iter_mut().for_each(|x| *x /= s);
    }
}

/// Unique undirected edges of a tet mesh as CSR adjacency: (starts #V+1, neighbours).
pub fn vertex_adjacency(vertex_count: usize, tets: &[[u32; 4]]) -> (Vec<u32>, Vec<u32>) {
    let mut lists: Vec<Vec<u32>> = vec![Vec::new(); vertex_count];
    for t in tets {
        for a in 0..4 {
            for b in 0..4 {
                if a != b {
                    lists[t[a] as usize].push(t[b]);
                }
            }
        }
    }
    let mut starts = Vec::with_capacity(vertex_count + 1);
    let mut items = Vec::new();
    starts.push(0u32);
    for l in lists.iter_mut() {
        l.sort_unstable();
        l.dedup();
        items.extend_from_slice(l);
        starts.push(items.len() as u32);
    }
    (starts, items)
}

/// Smooths `weights` (#V by J) over the tet mesh's edges: `iterations` Jacobi steps of
/// `w ← (1 − alpha)·w + alpha·mean(neighbours)`, rows renormalized. Weights then vary
/// smoothly with the distance from the skin instead of jumping where the closest body
/// triangle changes.
pub fn smooth_weights(weights: &mut [f32], joints: usize, tets: &[[u32; 4]], iterations: usize, alpha: f32) {
    if joints == 0 {
        return;
    }
    let n = weights.len() / joints;
    let (starts, items) = vertex_adjacency(n, tets);
    let mut next = vec![0f32; weights.len()];
    for _ in 0..iterations {
        let cur: &[f32] = weights;
        next.par_chunks_mut(joints).enumerate().for_each(|(v, row)| {
            let nb = &items[starts[v] as usize..starts[v + 1] as usize];
            let own = &cur[v * joints..(v + 1) * joints];
            if nb.is_empty() {
                row.copy_from_slice(own);
                return;
            }
            let k = alpha / nb.len() as f32;
            for (j, r) in row.iter_mut().enumerate() {
                let mut s = 0.0;
                for &u in nb {
                    s += cur[u as usize * joints + j];
                }
                *r = (1.0 - alpha) * own[j] + k * s;
            }
            normalize(row);
        });
        weights.copy_from_slice(&next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_blends_triangle_weights() {
        let body = vec![1.0, 0.0, 0.0, 1.0, 0.5, 0.5];
        let tris = vec![[0u32, 1, 2]];
        let w = transfer_weights(&body, 2, &tris, &[0, 0], &[[1.0, 0.0, 0.0], [0.0, 0.5, 0.5]]);
        assert_eq!(&w[..2], &[1.0, 0.0]);
        assert!((w[2] - 0.25).abs() < 1e-7 && (w[3] - 0.75).abs() < 1e-7);
    }

    #[test]
    fn smoothing_keeps_partition_of_unity_and_reduces_jumps() {
        // A chain of tets sharing vertices 0-1-2-...: step weights become graded.
        let tets: Vec<[u32; 4]> = (0..6).map(|i| [i, i + 1, i + 2, i + 3]).collect();
        let n = 9;
        let mut w: Vec<f32> = (0..n).flat_map(|v| if v < 4 { [1.0, 0.0] } else { [0.0, 1.0] }).collect();
        let jump0 = (w[2 * 3] - w[2 * 4]).abs();
        smooth_weights(&mut w, 2, &tets, 3, 0.5);
        for v in 0..n {
            assert!((w[2 * v] + w[2 * v + 1] - 1.0).abs() < 1e-6);
            assert!(w[2 * v] >= 0.0 && w[2 * v + 1] >= 0.0);
        }
        assert!((w[2 * 3] - w[2 * 4]).abs() < jump0);
    }
}
