//! Water: a particle level set (Enright, Fedkiw, Ferziger, Mitchell 2002) on a MAC grid, with
//! a free surface (ghost fluid pressure), moving solids given by a signed distance and a
//! velocity, and a per-cell force / implicit drag hook for hair–water coupling.
//!
//! Layout: `grid` (MAC grid, walls, interpolation), `level_set` (volume, sign, normals),
//! `particles` (escaped marker particles), `advection` (semi-Lagrangian, BFECC),
//! `reinit` (parallel fast sweeping), `extrapolation` (layered extension), `pcg`
//! (preconditioned conjugate gradients, MIC(0)), `multigrid` (the MGPCG V-cycle
//! preconditioner), `projection` (pressure projection), `forces` (gravity, external forces,
//! implicit drag), `sources` (pours: nozzles that make water over a time window), `solver` (the step), `surface` (triangle mesh), `volume` (the volume
//! budget of a step by phase and cause, and the volume correction).
//! Units are SI (m, s, kg/m³); all solver state is f64.

pub mod advection;
pub mod extrapolation;
pub mod forces;
pub mod grid;
pub mod level_set;
pub mod multigrid;
pub mod particles;
pub mod pcg;
pub mod projection;
pub mod reinit;
pub mod solver;
pub mod sources;
pub mod surface;
pub mod volume;

/// Sums `values` in fixed 4096-element chunks (parallel per chunk, chunk sums added in
/// order), so the result does not depend on the number of threads or their scheduling.
pub(crate) fn det_sum(values: &[f64]) -> f64 {
    use rayon::prelude::*;
    values.par_chunks(4096).map(|c| c.iter().sum::<f64>()).collect::<Vec<f64>>().iter().sum()
}

/// A raw pointer shared by the workers of a wavefront loop, each writing distinct indices.
#[derive(Clone, Copy)]
pub(crate) struct SharedMut(pub *mut f64);
unsafe impl Send for SharedMut {}
unsafe impl Sync for SharedMut {}
impl SharedMut {
    /// Writes `v` at `i`. Safety: no other worker reads or writes `i` during the same pass.
    #[inline]
    pub unsafe fn write(self, i: usize, v: f64) {
        *self.0.add(i) = v;
    }
    /// Reads `i`. Safety: no worker writes `i` during the same pass.
    #[inline]
    pub unsafe fn read(self, i: usize) -> f64 {
        *self.0.add(i)
    }
}
