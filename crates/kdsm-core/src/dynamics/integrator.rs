//! Backward Euler on truly linear springs. With spring directions frozen at the start of the
//! step every force is linear in the end-of-step positions and velocities, so
//! `M (v1 − v0) = dt f(x0 + dt v1, v1)` is exactly one symmetric positive definite system
//!
//! `[M + dt (D + (kd_a + c_w) I) + dt² (K + ks_a I)] v1 =
//!     M v0 + dt [m g + f_springs(x0) − ks_a (x0 − t1) + kd_a v_t + c_w v_w]`,
//!
//! with `K`, `D` the springs' stiffness and damping blocks, `ks_a`, `kd_a` the particle's
//! zero-length springs to its target `t1` (end of step) moving at `v_t`, and `c_w` drag
//! toward a flow velocity `v_w`. Unconditionally stable: no Newton iteration, no blow-up at
//! any dt. Prescribed (kinematic) particles take `v1 = (x_prescribed − x0)/dt`; their
//! columns move to the right-hand side.
use super::linear::LinearSpring;
use super::vec3::*;

/// What acts on one particle during a step besides the springs between particles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepParticle {
    /// Mass, kg (water saturation adds to it before the step).
    pub mass: f64,
    /// Zero-length spring stiffness to the target, `k/l_ref`, N/m (sum over springs).
    pub anchor_ks: f64,
    /// Zero-length spring damping, N·s/m.
    pub anchor_kd: f64,
    /// Target at the end of the step, m (stiffness-weighted mean over springs).
    pub target: V3,
    /// Target velocity over the step, m/s.
    pub target_velocity: V3,
    /// Drag coefficient toward the flow velocity, N·s/m.
    pub drag: f64,
    /// Flow (external) velocity, m/s.
    pub flow_velocity: V3,
    /// Prescribed end-of-step position (kinematic particle), m.
    pub prescribed: Option<V3>,
}

impl StepParticle {
    /// A free particle of `mass` kg with nothing attached.
    pub fn free(mass: f64) -> StepParticle {
        StepParticle { mass, anchor_ks: 0.0, anchor_kd: 0.0, target: [0.0; 3], target_velocity: [0.0; 3], drag: 0.0, flow_velocity: [0.0; 3], prescribed: None }
    }

    /// Adds a zero-length spring (`ks` N/m, `kd` N·s/m) to target `t` moving at `vt`,
    /// merging it with the springs already attached (same force for every position).
    pub fn add_anchor(&mut self, ks: f64, kd: f64, t: V3, vt: V3) {
        let (k0, d0) = (self.anchor_ks, self.anchor_kd);
        if ks > 0.0 {
            self.target = scale(axpy(scale(self.target, k0), ks, t), 1.0 / (k0 + ks));
        }
        if kd > 0.0 {
            self.target_velocity = scale(axpy(scale(self.target_velocity, d0), kd, vt), 1.0 / (d0 + kd));
        }
        self.anchor_ks += ks;
        self.anchor_kd += kd;
    }
}

/// A matrix the integrator can assemble into (banded per strand, block CSR per mesh).
pub trait SystemMatrix {
    /// Adds `s·nnᵀ` to block (i, j).
    fn add_outer(&mut self, i: usize, j: usize, n: V3, s: f64);
    /// Adds `s·I` to block (i, i).
    fn add_diagonal(&mut self, i: usize, s: f64);
}

/// Assembles the backward Euler system for end-of-step velocities: `mat` (zeroed by the
/// caller) and `rhs` (#N by 3) from positions `x0`, velocities `v0`, `particles`, `springs`
/// (frozen at `x0`), acceleration `gravity` (m/s²) and step `dt` (s). Prescribed particles
/// get identity rows and their known velocity.
pub fn assemble<M: SystemMatrix>(
    x0: &[V3],
    v0: &[V3],
    particles: &[StepParticle],
    springs: &[LinearSpring],
    gravity: V3,
    dt: f64,
    mat: &mut M,
    rhs: &mut [V3],
) {
    let n = x0.len();
    let known: Vec<Option<V3>> = particles.iter().zip(x0).map(|(p, x)| p.prescribed.map(|q| scale(sub(q, *x), 1.0 / dt))).collect();
    let mut f = vec![[0.0; 3]; n];
    let zero = vec![[0.0; 3]; n];
    for s in springs {
        s.add_force(x0, &zero, &mut f);
    }
    for i in 0..n {
        let p = &particles[i];
        if let Some(v1) = known[i] {
            mat.add_diagonal(i, 1.0);
            rhs[i] = v1;
            continue;
        }
        mat.add_diagonal(i, p.mass + dt * (p.anchor_kd + p.drag) + dt * dt * p.anchor_ks);
        let mut r = scale(v0[i], p.mass);
        let mut fi = axpy(f[i], p.mass, gravity);
        fi = axpy(fi, -p.anchor_ks, sub(x0[i], p.target));
        fi = axpy(fi, p.anchor_kd, p.target_velocity);
        fi = axpy(fi, p.drag, p.flow_velocity);
        r = axpy(r, dt, fi);
        rhs[i] = r;
    }
    for s in springs {
        let coeff = dt * s.kd + dt * dt * s.ks;
        s.for_each_block(|j, m, c| {
            let (j, m) = (j as usize, m as usize);
            if known[j].is_some() {
                return;
            }
            match known[m] {
                Some(vm) => rhs[j] = axpy(rhs[j], -coeff * c * dot(s.dir, vm), s.dir),
                None => mat.add_outer(j, m, s.dir, coeff * c),
            }
        });
    }
}

/// Kinetic energy Σ ½ m |v|², J, of velocities `v` with masses `m` (#N).
pub fn kinetic_energy(m: &[f64], v: &[V3]) -> f64 {
    m.iter().zip(v).map(|(m, v)| 0.5 * m * dot(*v, *v)).sum()
}
