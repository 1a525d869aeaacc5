//! Individual mass-spring hair strands (Selle, Lentine and Fedkiw 2008): edge springs
//! (i, i+1), bending springs (i, i+2), torsion springs (i, i+3) and altitude springs on the
//! tets (i..i+3), root kinematic, each particle tied to its target by a zero-length spring.
//! One backward Euler step of a strand is a banded solve (block bandwidth 3: scalar
//! half-bandwidth 11), O(n) per strand.
//!
//! Straight strands: the tet of four collinear particles is flat and carries no altitude
//! spring (see `altitude`); bending and torsion springs still act. Virtual particles are not
//! added (the banded structure would interleave them).
use super::altitude::TetAltitudes;
use super::banded::BandedMatrix;
use super::integrator::{assemble, StepParticle, SystemMatrix};
use super::linear::LinearSpring;
use super::vec3::*;

/// Scalar half-bandwidth of a strand system.
pub const STRAND_BANDWIDTH: usize = 11;

/// Spring stiffnesses of one kind of strand, N (force per unit strain), and damping ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrandStiffness {
    /// Edge springs (i, i+1), N.
    pub edge: f64,
    /// Bending springs (i, i+2), N.
    pub bend: f64,
    /// Torsion springs (i, i+3), N.
    pub twist: f64,
    /// Altitude springs on tets (i..i+3), N.
    pub altitude: f64,
    /// Zero-length springs to the targets, N (per reference length, see `springs`).
    pub anchor: f64,
    /// Damping ratio of every spring (1 = critical).
    pub zeta: f64,
}

impl StrandStiffness {
    /// Simulated individual hair: the paper's zero-length 0.0414 N; edge 0.414 N, bending,
    /// torsion and altitude 0.0414 N (the paper gives only the anchors and the shape
    /// preserving structure; these follow the same scale).
    pub fn simulated() -> StrandStiffness {
        StrandStiffness { edge: 0.414, bend: 0.0414, twist: 0.0414, altitude: 0.0414, anchor: 0.0414, zeta: 1.0 }
    }
    /// The shape preserving structure: edge 0.414 N, altitude 0.0414 N (paper), bending and
    /// torsion 0.414 N, anchors 0.0414 N.
    pub fn shape_preserving() -> StrandStiffness {
        StrandStiffness { edge: 0.414, bend: 0.414, twist: 0.414, altitude: 0.0414, anchor: 0.0414, zeta: 1.0 }
    }
}

/// Rest data of a set of strands (CSR over strands, root first).
#[derive(Clone, Debug)]
pub struct StrandRest {
    /// CSR offsets, #S + 1.
    pub offsets: Vec<u32>,
    /// Particle mass, kg, #P.
    pub mass: Vec<f64>,
    /// Rest length to the previous particle (edge), m, #P (0 at roots).
    pub edge_l0: Vec<f64>,
    /// Rest length to the particle two before (bending), m, #P.
    pub bend_l0: Vec<f64>,
    /// Rest length to the particle three before (torsion), m, #P.
    pub twist_l0: Vec<f64>,
    /// Altitude rest data of the tet (i−3, i−2, i−1, i), #P (None: no tet, or flat).
    pub tets: Vec<Option<TetAltitudes>>,
    /// Reference length of each particle's zero-length spring (mean adjacent segment), m, #P.
    pub anchor_length: Vec<f64>,
}

impl StrandRest {
    /// Rest data from rest positions `rest` (#P by 3, m), `offsets` (#S + 1) and particle
    /// masses `mass` (#P, kg).
    pub fn new(offsets: &[u32], rest: &[V3], mass: &[f64]) -> StrandRest {
        let p = rest.len();
        let mut edge_l0 = vec![0.0; p];
        let mut bend_l0 = vec![0.0; p];
        let mut twist_l0 = vec![0.0; p];
        let mut tets = vec![None; p];
        let mut anchor_length = vec![0.0; p];
        for s in 0..offsets.len().saturating_sub(1) {
            let (a, b) = (offsets[s] as usize, offsets[s + 1] as usize);
            for i in a..b {
                let k = i - a;
                if k >= 1 {
                    edge_l0[i] = norm(sub(rest[i], rest[i - 1]));
                }
                if k >= 2 {
                    bend_l0[i] = norm(sub(rest[i], rest[i - 2]));
                }
                if k >= 3 {
                    twist_l0[i] = norm(sub(rest[i], rest[i - 3]));
                    tets[i] = TetAltitudes::new(&[rest[i - 3], rest[i - 2], rest[i - 1], rest[i]], 1e-3);
                }
            }
            for i in a..b {
                let prev = if i > a { edge_l0[i] } else { 0.0 };
                let next = if i + 1 < b { edge_l0[i + 1] } else { 0.0 };
                let cnt = (i > a) as u32 + (i + 1 < b) as u32;
                anchor_length[i] = if cnt > 0 { (prev + next) / cnt as f64 } else { 1.0 };
            }
        }
        StrandRest { offsets: offsets.to_vec(), mass: mass.to_vec(), edge_l0, bend_l0, twist_l0, tets, anchor_length }
    }

    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

impl SystemMatrix for BandedMatrix {
    fn add_outer(&mut self, i: usize, j: usize, n: V3, s: f64) {
        for a in 0..3 {
            for b in 0..3 {
                self.add_lower(3 * i + a, 3 * j + b, s * n[a] * n[b]);
            }
        }
    }
    fn add_diagonal(&mut self, i: usize, s: f64) {
        for a in 0..3 {
            self.add(3 * i + a, 3 * i + a, s);
        }
    }
}

/// Reusable buffers of one strand solve.
#[derive(Clone, Debug)]
pub struct StrandWorkspace {
    matrix: BandedMatrix,
    rhs: Vec<V3>,
    springs: Vec<LinearSpring>,
}

impl Default for StrandWorkspace {
    fn default() -> Self {
        StrandWorkspace { matrix: BandedMatrix::zeros(0, STRAND_BANDWIDTH), rhs: Vec::new(), springs: Vec::new() }
    }
}

/// The springs of strand particles `a..b` at positions `x` (local, #n by 3), frozen now.
pub fn strand_springs(rest: &StrandRest, a: usize, b: usize, x: &[V3], k: &StrandStiffness, particles: &[StepParticle], out: &mut Vec<LinearSpring>) {
    out.clear();
    let m = |i: usize| if particles[i].prescribed.is_some() { f64::INFINITY } else { particles[i].mass };
    let n = b - a;
    let mut last_dir = [0.0, 1.0, 0.0];
    for i in 1..n {
        let g = a + i;
        let d = sub(x[i], x[i - 1]);
        if norm(d) > 0.0 {
            last_dir = d;
        }
        if k.edge > 0.0 {
            out.push(LinearSpring::edge((i - 1) as u32, i as u32, x[i - 1], x[i], last_dir, k.edge, rest.edge_l0[g], m(i - 1), m(i), k.zeta));
        }
        if i >= 2 && k.bend > 0.0 {
            out.push(LinearSpring::edge((i - 2) as u32, i as u32, x[i - 2], x[i], last_dir, k.bend, rest.bend_l0[g], m(i - 2), m(i), k.zeta));
        }
        if i >= 3 {
            if k.twist > 0.0 {
                out.push(LinearSpring::edge((i - 3) as u32, i as u32, x[i - 3], x[i], last_dir, k.twist, rest.twist_l0[g], m(i - 3), m(i), k.zeta));
            }
            if let (Some(t), true) = (rest.tets[g], k.altitude > 0.0) {
                let idx = [(i - 3) as u32, (i - 2) as u32, (i - 1) as u32, i as u32];
                let masses = [m(i - 3), m(i - 2), m(i - 1), m(i)];
                if let Some(s) = t.active_spring(&[x[i - 3], x[i - 2], x[i - 1], x[i]], idx, k.altitude, &masses, k.zeta) {
                    out.push(s);
                }
            }
        }
    }
}

/// One backward Euler step of strand particles `a..b` of `rest`: positions `x` and
/// velocities `v` (local slices, #n by 3, updated in place), per-particle forces and targets
/// `particles` (#n; the root is normally prescribed), stiffnesses `k`, gravity (m/s²), `dt` s.
/// Returns false (leaving x, v unchanged) if the system was not positive definite.
#[allow(clippy::too_many_arguments)]
pub fn step_strand(
    rest: &StrandRest,
    a: usize,
    b: usize,
    x: &mut [V3],
    v: &mut [V3],
    particles: &[StepParticle],
    k: &StrandStiffness,
    gravity: V3,
    dt: f64,
    ws: &mut StrandWorkspace,
) -> bool {
    let n = b - a;
    if n == 0 {
        return true;
    }
    strand_springs(rest, a, b, x, k, particles, &mut ws.springs);
    ws.matrix.reset(3 * n);
    ws.rhs.clear();
    ws.rhs.resize(n, [0.0; 3]);
    assemble(x, v, particles, &ws.springs, gravity, dt, &mut ws.matrix, &mut ws.rhs);
    if ws.matrix.factor().is_err() {
        return false;
    }
    let flat: &mut [f64] = unsafe { std::slice::from_raw_parts_mut(ws.rhs.as_mut_ptr() as *mut f64, 3 * n) };
    ws.matrix.solve(flat);
    for i in 0..n {
        v[i] = ws.rhs[i];
        x[i] = axpy(x[i], dt, v[i]);
    }
    true
}

/// Strand energy, J, at positions `x` (local #n): nonlinear edge, bending and torsion
/// springs (see `springs::spring_energy`) plus gravity potential `−m g·x`.
pub fn strand_potential(rest: &StrandRest, a: usize, b: usize, x: &[V3], k: &StrandStiffness, gravity: V3) -> f64 {
    use super::springs::{spring_energy, stiffness_per_length};
    let mut e = 0.0;
    for i in 0..b - a {
        let g = a + i;
        e -= rest.mass[g] * dot(gravity, x[i]);
        for (lag, kk, l0) in [(1, k.edge, rest.edge_l0[g]), (2, k.bend, rest.bend_l0[g]), (3, k.twist, rest.twist_l0[g])] {
            if i >= lag && kk > 0.0 {
                e += spring_energy(x[i - lag], x[i], stiffness_per_length(kk, l0), l0);
            }
        }
    }
    e
}
