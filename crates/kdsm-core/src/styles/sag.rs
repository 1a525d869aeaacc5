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
    /// Frames of settling.
    pub frames: usize,
    /// Seconds per settling frame.
    pub frame_dt: f64,
    /// Springs, gravity and solver of the dynamic mesh (defaults: the paper's stiffnesses).
    pub mesh: MeshParams,
}

impl Default for SagParams {
    fn default() -> Self {
        SagParams { frames: 48, frame_dt: 1.0 / 24.0, mesh: MeshParams::default() }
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
/// `water` (#V, kg), for `params.frames` frames. Returns the settled vertices (#V by 3, m)
/// and the last frame's report (its `max_offset` is the largest sag, m).
pub fn settle(rest: &[[f32; 3]], tets: &[[u32; 4]], mass: &[f64], water: &[f64], params: &SagParams) -> (Vec<[f32; 3]>, MeshFrameReport) {
    let x0: Vec<[f64; 3]> = rest.iter().map(|p| p.map(|c| c as f64)).collect();
    let mut mesh = DynamicMesh::new(&x0, tets, mass, &x0, params.mesh);
    let mut report = MeshFrameReport::default();
    for _ in 0..params.frames {
        report = mesh.step_frame(&x0, params.frame_dt, water, &[], &[]);
    }
    (mesh.x.iter().map(|p| p.map(|c| c as f32)).collect(), report)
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
            let (x, r) = settle(&v, &t, &mass, &water, &p);
            let drop = (0..8).map(|i| v[i][1] - x[i][1]).sum::<f32>() / 8.0;
            assert!(drop > last, "water {w}: mean drop {drop} (before {last})");
            assert!(r.max_offset < 0.1);
            last = drop;
        }
    }
}
