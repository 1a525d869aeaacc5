//! Sagging: the dynamic mesh (`dynamics::mesh::DynamicMesh`, a spring copy of the KDSM tied
//! to its reference pose by zero-length springs) settled under gravity with water-saturated
//! mass. The settled vertices are a deformed KDSM; the dry hair reconstructed through them
//! and swept by the kinematic step against the rest body (roots on the skin, dry rest lengths,
//! pushout) is the sagged groom, which is then embedded in the reference KDSM as a style.
use rayon::prelude::*;

use crate::dynamics::mesh::{DynamicMesh, MeshFrameReport, MeshParams};

/// How the mesh is settled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SagParams {
    /// Frames of settling at most (default 48).
    pub frames: usize,
    /// Settled: the frame after which no vertex moved more than this, m (default 1e-6). The
    /// settle stops there: the springs converge long before `frames` (the bear's KDSM moves
    /// under 1e-6 m a frame after about a dozen frames), and each frame costs a CG solve.
    pub tolerance: f64,
    /// Seconds per settling frame.
    pub frame_dt: f64,
    /// Springs, gravity and solver of the dynamic mesh (defaults: the paper's stiffnesses).
    pub mesh: MeshParams,
}

impl Default for SagParams {
    fn default() -> Self {
        SagParams { frames: 48, tolerance: 1e-6, frame_dt: 1.0 / 24.0, mesh: MeshParams::default() }
    }
}

/// The hair mass carried by each KDSM vertex, kg, #V: every particle's mass `particle_mass`
/// (kg) spread over its tet's four vertices by its barycentric weights (clamped to [0, 1]).
/// `tets` #T by 4, `tet` #P, `bary` #P by 3. Parallel, deterministic (fixed chunking).
pub fn hair_mass_at_vertices(vertex_count: usize, tets: &[[u32; 4]], tet: &[u32], bary: &[[f32; 3]], particle_mass: f64) -> Vec<f64> {
    const CHUNK: usize = 1 << 16;
    let parts: Vec<Vec<f64>> = tet
        .par_chunks(CHUNK)
        .zip(bary.par_chunks(CHUNK))
        .map(|(tc, bc)| {
            let mut m = vec![0.0; vertex_count];
            for (&t, b) in tc.iter().zip(bc) {
                let w = [b[0], b[1], b[2], 1.0 - b[0] - b[1] - b[2]].map(|x| x.clamp(0.0, 1.0) as f64);
                let sum: f64 = w.iter().sum::<f64>().max(1e-12);
                for k in 0..4 {
                    m[tets[t as usize][k] as usize] += particle_mass * w[k] / sum;
                }
            }
            m
        })
        .collect();
    let mut total = vec![0.0; vertex_count];
    for m in parts {
        for (t, x) in total.iter_mut().zip(m) {
            *t += x;
        }
    }
    total
}

/// Settles the dynamic mesh of the KDSM (`rest` #V by 3, m; `tets` #T by 4) held at its
/// reference pose, with dry vertex masses `mass` (#V, kg, all positive) and water mass
/// `water` (#V, kg), until no vertex moves more than `params.tolerance` in a frame or for
/// `params.frames` frames. Returns the settled vertices (#V by 3, m), the last frame's report
/// (its `max_offset` is the largest sag, m) and the frames run.
pub fn settle(rest: &[[f32; 3]], tets: &[[u32; 4]], mass: &[f64], water: &[f64], params: &SagParams) -> (Vec<[f32; 3]>, MeshFrameReport, usize) {
    let x0: Vec<[f64; 3]> = rest.iter().map(|p| p.map(|c| c as f64)).collect();
    let mut mesh = DynamicMesh::new(&x0, tets, mass, &x0, params.mesh);
    let mut report = MeshFrameReport::default();
    let mut frames = 0;
    while frames < params.frames {
        let before = mesh.x.clone();
        report = mesh.step_frame(&x0, params.frame_dt, water, &[], &[]);
        frames += 1;
        let moved = before
            .par_iter()
            .zip(&mesh.x)
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
            .reduce(|| 0.0, f64::max);
        if moved <= params.tolerance {
            break;
        }
    }
    (mesh.x.iter().map(|p| p.map(|c| c as f32)).collect(), report, frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heavier_water_sags_further_down() {
        let v: Vec<[f32; 3]> = (0..8).map(|i| [0.1 * (i & 1) as f32, 0.1 * ((i >> 1) & 1) as f32, 0.1 * ((i >> 2) & 1) as f32]).collect();
        let t = vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]];
        let tet = vec![4u32; 100];
        let bary = vec![[0.25f32; 3]; 100];
        let m = hair_mass_at_vertices(8, &t, &tet, &bary, 0.01);
        assert!((m.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        let mass: Vec<f64> = m.iter().map(|x| x + 1e-3).collect();
        let p = SagParams { frames: 24, ..Default::default() };
        let mut last = 0.0;
        for w in [0.0, 1.0, 4.0] {
            let water: Vec<f64> = mass.iter().map(|x| w * x).collect();
            let (x, r, _) = settle(&v, &t, &mass, &water, &p);
            let drop = (0..8).map(|i| v[i][1] - x[i][1]).sum::<f32>() / 8.0;
            assert!(drop > last, "water {w}: mean drop {drop} (before {last})");
            assert!(r.max_offset < 0.1);
            last = drop;
        }
    }

    #[test]
    fn the_settle_stops_once_settled_and_agrees_with_a_longer_one() {
        let v: Vec<[f32; 3]> = (0..8).map(|i| [0.1 * (i & 1) as f32, 0.1 * ((i >> 1) & 1) as f32, 0.1 * ((i >> 2) & 1) as f32]).collect();
        let t = vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]];
        let mass = vec![1e-3; 8];
        let water = vec![3e-3; 8];
        let short = SagParams { frames: 400, tolerance: 1e-7, ..Default::default() };
        let (x, _, n) = settle(&v, &t, &mass, &water, &short);
        assert!(n < 400, "never settled in {n} frames");
        let long = SagParams { frames: n + 200, tolerance: 0.0, ..Default::default() };
        let (y, _, m) = settle(&v, &t, &mass, &water, &long);
        assert_eq!(m, n + 200);
        let d = x.iter().zip(&y).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs())).fold(0.0f32, f32::max);
        assert!(d < 1e-5, "settled {n} frames vs {m}: {d} m apart");
    }
}
