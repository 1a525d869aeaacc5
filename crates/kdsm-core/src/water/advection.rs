//! Semi-Lagrangian advection of cell-centred scalars and face velocities, with BFECC
//! (back and forth error compensation and correction, clamped) as the higher-order option.
use rayon::prelude::*;

use super::grid::{lijk, sample, sample_bounds, FaceField, MacGrid};

/// The advection scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// First-order semi-Lagrangian: trace back (RK2) and interpolate trilinearly.
    SemiLagrangian,
    /// BFECC on top of semi-Lagrangian (second order in smooth regions), the corrected value
    /// clamped to the interpolation stencil's range so that no new extrema appear.
    Bfecc,
}

/// Traces `p` (m) back over `dt` s through `vel` with the midpoint rule (RK2), clamped into
/// the domain.
#[inline]
pub fn trace_back(grid: &MacGrid, vel: &FaceField, p: [f64; 3], dt: f64) -> [f64; 3] {
    let u0 = vel.at(grid, p);
    let mid = grid.clamp([p[0] - 0.5 * dt * u0[0], p[1] - 0.5 * dt * u0[1], p[2] - 0.5 * dt * u0[2]]);
    let u1 = vel.at(grid, mid);
    grid.clamp([p[0] - dt * u1[0], p[1] - dt * u1[1], p[2] - dt * u1[2]])
}

/// Which samples of a lattice a pass computes: `skip(i)` true keeps `keep(i)` instead.
type Skip<'a> = Option<&'a (dyn Fn(usize) -> Option<f64> + Sync)>;

/// One semi-Lagrangian pass over a lattice (`axis` None: cell centres; Some(a): faces of a).
/// With `limit`, returns the value clamped to the stencil range of `clamp_src` instead.
/// With `skip`, a sample for which it returns Some(v) is set to v without tracing.
fn pass(grid: &MacGrid, axis: Option<usize>, src: &[f64], vel: &FaceField, dt: f64, limit: Option<&[f64]>, skip: Skip<'_>) -> Vec<f64> {
    let dims = axis.map_or(grid.dims, |a| grid.face_dims(a));
    let o = grid.lattice_origin(axis);
    let h = grid.h;
    (0..src.len())
        .into_par_iter()
        .with_min_len(512)
        .map(|c| {
            if let Some(v) = skip.and_then(|f| f(c)) {
                return v;
            }
            let q = lijk(dims, c);
            let p = std::array::from_fn(|a| o[a] + h * q[a] as f64);
            let b = trace_back(grid, vel, p, dt);
            match limit {
                None => sample(src, dims, o, h, b),
                Some(orig) => {
                    let (_, lo, hi) = sample_bounds(orig, dims, o, h, b);
                    sample(src, dims, o, h, b).clamp(lo, hi)
                }
            }
        })
        .collect()
}

/// Advects a lattice of values (`axis` as in `MacGrid::lattice_origin`) by `vel` over `dt`.
pub fn advect_lattice(grid: &MacGrid, axis: Option<usize>, q: &[f64], vel: &FaceField, dt: f64, scheme: Scheme) -> Vec<f64> {
    advect_lattice_where(grid, axis, q, vel, dt, scheme, None)
}

/// `advect_lattice` computing only the samples for which `skip` returns None (the others
/// take the value it returns). For BFECC the intermediate passes are complete, so every
/// computed sample equals `advect_lattice`'s.
fn advect_lattice_where(grid: &MacGrid, axis: Option<usize>, q: &[f64], vel: &FaceField, dt: f64, scheme: Scheme, skip: Skip<'_>) -> Vec<f64> {
    match scheme {
        Scheme::SemiLagrangian => pass(grid, axis, q, vel, dt, None, skip),
        Scheme::Bfecc => {
            let fwd = pass(grid, axis, q, vel, dt, None, None);
            let back = pass(grid, axis, &fwd, vel, -dt, None, None);
            let corrected: Vec<f64> = q.par_iter().zip(back.par_iter()).map(|(&a, &b)| a + 0.5 * (a - b)).collect();
            pass(grid, axis, &corrected, vel, dt, Some(q), skip)
        }
    }
}

/// Advects the level set `phi` (#cells, m, close to a signed distance) by `vel` over `dt` s,
/// tracing only cells within `band` m of the interface (|φ| < band); the others keep their
/// value. With band ≥ (max speed)·Δt plus a few cells, the skipped cells keep their sign,
/// which is all that reinitialization uses of them.
pub fn advect_level_set(grid: &MacGrid, phi: &[f64], vel: &FaceField, dt: f64, scheme: Scheme, band: f64) -> Vec<f64> {
    let skip = |c: usize| (phi[c].abs() >= band).then_some(phi[c]);
    advect_lattice_where(grid, None, phi, vel, dt, scheme, Some(&skip))
}

/// Self-advection of the face velocities over `dt` s, computing only the faces for which
/// `needed(axis, face)` is true (the others are set to 0: the caller overwrites them).
pub fn advect_velocity_where(grid: &MacGrid, vel: &FaceField, dt: f64, scheme: Scheme, needed: impl Fn(usize, usize) -> bool + Sync) -> FaceField {
    FaceField {
        u: std::array::from_fn(|a| {
            let skip = |f: usize| (!needed(a, f)).then_some(0.0);
            advect_lattice_where(grid, Some(a), &vel.u[a], vel, dt, scheme, Some(&skip))
        }),
    }
}

/// Advects a cell-centred scalar (#cells) by `vel` over `dt` s.
pub fn advect_scalar(grid: &MacGrid, q: &[f64], vel: &FaceField, dt: f64, scheme: Scheme) -> Vec<f64> {
    advect_lattice(grid, None, q, vel, dt, scheme)
}

/// Self-advection of the face velocities over `dt` s (each component on its lattice).
pub fn advect_velocity(grid: &MacGrid, vel: &FaceField, dt: f64, scheme: Scheme) -> FaceField {
    FaceField { u: std::array::from_fn(|a| advect_lattice(grid, Some(a), &vel.u[a], vel, dt, scheme)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_flow_translates_a_linear_field_exactly_and_bfecc_beats_plain_on_a_bump() {
        let g = MacGrid::new([32, 4, 4], 1.0 / 32.0, [0.0; 3]);
        let mut vel = FaceField::zeros(&g);
        vel.u[0].iter_mut().for_each(|x| *x = 0.3);
        let c = g.centers();
        let lin: Vec<f64> = c.iter().map(|p| 2.0 * p[0]).collect();
        let out = advect_scalar(&g, &lin, &vel, 0.05, Scheme::SemiLagrangian);
        for (i, p) in c.iter().enumerate() {
            if p[0] > 0.1 {
                assert!((out[i] - 2.0 * (p[0] - 0.015)).abs() < 1e-12);
            }
        }
        let bump = |x: f64| (-((x - 0.35) / 0.08f64).powi(2)).exp();
        let mut q: Vec<f64> = c.iter().map(|p| bump(p[0])).collect();
        let mut r = q.clone();
        let dt = 0.6 * g.h / 0.3;
        let steps = 20;
        for _ in 0..steps {
            q = advect_scalar(&g, &q, &vel, dt, Scheme::SemiLagrangian);
            r = advect_scalar(&g, &r, &vel, dt, Scheme::Bfecc);
        }
        let exact: Vec<f64> = c.iter().map(|p| bump(p[0] - 0.3 * dt * steps as f64)).collect();
        let err = |v: &[f64]| v.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err(&r) < 0.5 * err(&q), "bfecc {} plain {}", err(&r), err(&q));
    }
}
