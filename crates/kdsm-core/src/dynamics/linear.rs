//! "Truly linear" springs: a spring whose direction is frozen at the start of a time step,
//! acting on a weighted combination of up to four particles. Edge springs (weights −1, +1)
//! and altitude springs (a point against its foot on a face, or the closest points of two
//! edges) are both of this form, so one energy, force and Jacobian serve every spring the
//! implicit integrator assembles.
//!
//! With `d = Σ_j w_j x_j` and a frozen unit direction `n`, the energy is
//! `E = ½ ks (n·d − l0)²`, the elastic force on particle j is `−w_j ks (n·d − l0) n`, the
//! damping force is `−w_j kd (n·Σ_m w_m v_m) n`, and the Jacobian blocks are
//! `∂f_j/∂x_m = −ks w_j w_m nnᵀ`, `∂f_j/∂v_m = −kd w_j w_m nnᵀ`: linear in x and v, symmetric
//! negative semi-definite, so backward Euler needs one linear solve and no Newton iteration.
use super::springs::{critical_damping, stiffness_per_length, DEGENERATE_LENGTH};
use super::vec3::*;

/// A linearized spring on up to four particles (unused slots have weight 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSpring {
    /// Particle indices (local to the system being assembled).
    pub idx: [u32; 4],
    /// Weight of each particle in `d = Σ w_j x_j` (edge: −1, +1; altitude: foot weights).
    pub w: [f64; 4],
    /// Frozen unit direction.
    pub dir: V3,
    /// Stiffness `k/l0`, N/m.
    pub ks: f64,
    /// Damping `c/l0`, N·s/m.
    pub kd: f64,
    /// Rest length, m.
    pub l0: f64,
}

impl LinearSpring {
    /// A critically damped (`zeta` = 1) edge spring between `a` and `b` of stiffness `k` N
    /// and rest length `l0`, direction frozen from positions `xa`, `xb` (`fallback` when they
    /// coincide), for particle masses `ma`, `mb` kg (infinite for kinematic particles).
    #[allow(clippy::too_many_arguments)]
    pub fn edge(a: u32, b: u32, xa: V3, xb: V3, fallback: V3, k: f64, l0: f64, ma: f64, mb: f64, zeta: f64) -> LinearSpring {
        let d = sub(xb, xa);
        let l = norm(d);
        let dir = if l > DEGENERATE_LENGTH { scale(d, 1.0 / l) } else { unit_or(fallback) };
        LinearSpring::weighted([a, b, b, b], [-1.0, 1.0, 0.0, 0.0], dir, k, l0, &[ma, mb, f64::INFINITY, f64::INFINITY], zeta)
    }

    /// A spring on weighted particles with stiffness `k` N over rest length `l0` m, damping
    /// `zeta` times critical for the reduced mass `1/Σ w_j²/m_j` of `masses` (kg, per slot).
    pub fn weighted(idx: [u32; 4], w: [f64; 4], dir: V3, k: f64, l0: f64, masses: &[f64; 4], zeta: f64) -> LinearSpring {
        let ks = stiffness_per_length(k, l0);
        let inv: f64 = (0..4).map(|j| if masses[j].is_finite() && masses[j] > 0.0 { w[j] * w[j] / masses[j] } else { 0.0 }).sum();
        let m_hat = if inv > 0.0 { 1.0 / inv } else { 0.0 };
        LinearSpring { idx, w, dir, ks, kd: critical_damping(ks, m_hat, zeta), l0 }
    }

    /// `n·Σ w_j x_j`, m: the spring's current length along its frozen direction.
    pub fn length(&self, x: &[V3]) -> f64 {
        let mut d = [0.0; 3];
        for j in 0..4 {
            if self.w[j] != 0.0 {
                d = axpy(d, self.w[j], x[self.idx[j] as usize]);
            }
        }
        dot(self.dir, d)
    }

    /// Energy `½ ks (n·d − l0)²`, J, at positions `x` (#N by 3).
    pub fn energy(&self, x: &[V3]) -> f64 {
        let e = self.length(x) - self.l0;
        0.5 * self.ks * e * e
    }

    /// Adds the elastic and damping forces (N) at positions `x` and velocities `v` (#N by 3) to `f`.
    pub fn add_force(&self, x: &[V3], v: &[V3], f: &mut [V3]) {
        let e = self.length(x) - self.l0;
        let rate = self.length(v);
        let s = -(self.ks * e + self.kd * rate);
        for j in 0..4 {
            if self.w[j] != 0.0 {
                let i = self.idx[j] as usize;
                f[i] = axpy(f[i], s * self.w[j], self.dir);
            }
        }
    }

    /// Calls `visit(j, m, c)` for every pair of used slots: the stiffness block
    /// `∂f_j/∂x_m = −ks·c·nnᵀ` and damping block `−kd·c·nnᵀ` with `c = w_j w_m`.
    pub fn for_each_block(&self, mut visit: impl FnMut(u32, u32, f64)) {
        for j in 0..4 {
            if self.w[j] == 0.0 {
                continue;
            }
            for m in 0..4 {
                if self.w[m] != 0.0 {
                    visit(self.idx[j], self.idx[m], self.w[j] * self.w[m]);
                }
            }
        }
    }
}

/// `a/|a|`, or +y when `a` is zero.
pub fn unit_or(a: V3) -> V3 {
    let l = norm(a);
    if l > 0.0 {
        scale(a, 1.0 / l)
    } else {
        [0.0, 1.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_and_jacobian_of_a_weighted_spring_match_finite_differences() {
        let x: Vec<V3> = vec![[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.2, 0.9, 0.1], [0.3, 0.3, 0.8]];
        let s = LinearSpring::weighted([3, 0, 1, 2], [1.0, -0.2, -0.5, -0.3], unit_or([0.1, 0.2, 1.0]), 4.14, 0.5, &[1.0, 2.0, 1.5, 0.5], 1.0);
        let zero = vec![[0.0; 3]; 4];
        let mut f = vec![[0.0; 3]; 4];
        s.add_force(&x, &zero, &mut f);
        let h = 1e-6;
        let mut k = [[[[0.0; 3]; 3]; 4]; 4];
        s.for_each_block(|j, m, c| k[j as usize][m as usize] = outer(s.dir, s.dir, -s.ks * c));
        for p in 0..4 {
            for a in 0..3 {
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[p][a] += h;
                xm[p][a] -= h;
                let g = (s.energy(&xp) - s.energy(&xm)) / (2.0 * h);
                assert!((f[p][a] + g).abs() < 1e-6, "force vs −grad at {p},{a}");
                let mut fp = vec![[0.0; 3]; 4];
                let mut fm = vec![[0.0; 3]; 4];
                s.add_force(&xp, &zero, &mut fp);
                s.add_force(&xm, &zero, &mut fm);
                for q in 0..4 {
                    for b in 0..3 {
                        let fd = (fp[q][b] - fm[q][b]) / (2.0 * h);
                        assert!((fd - k[q][p][b][a]).abs() < 1e-5 * (1.0 + fd.abs()), "Jacobian ({q},{p})");
                    }
                }
            }
        }
        // Damping Jacobian: the force is linear in v with blocks −kd·c·nnᵀ.
        let mut v = zero.clone();
        v[1] = [0.0, 0.0, 1.0];
        let mut fv = vec![[0.0; 3]; 4];
        s.add_force(&s_rest(&s, &x), &v, &mut fv);
        let mut expect = [0.0; 3];
        s.for_each_block(|j, m, c| {
            if j == 3 && m == 1 {
                expect = mat_vec(&outer(s.dir, s.dir, -s.kd * c), v[1]);
            }
        });
        for a in 0..3 {
            assert!((fv[3][a] - expect[a]).abs() < 1e-9);
        }
    }

    /// Positions moved along the direction so that the spring is at rest.
    fn s_rest(s: &LinearSpring, x: &[V3]) -> Vec<V3> {
        let mut y = x.to_vec();
        let e = s.length(x) - s.l0;
        let j = 0; // slot 0 has weight 1
        let i = s.idx[j] as usize;
        y[i] = axpy(y[i], -e / s.w[j], s.dir);
        assert!(s.energy(&y) < 1e-20);
        y
    }

    #[test]
    fn coincident_edge_uses_the_fallback_direction() {
        let s = LinearSpring::edge(0, 1, [1.0; 3], [1.0; 3], [0.0, 0.0, 2.0], 1.0, 0.1, 1.0, 1.0, 1.0);
        assert_eq!(s.dir, [0.0, 0.0, 1.0]);
        assert!(s.kd > 0.0 && s.ks.is_finite());
    }
}
