//! Altitude springs on a tet (Selle, Lentine and Fedkiw 2008; McAdams et al.): the four
//! point–face altitudes and the three edge–edge altitudes; the shortest one in the current
//! shape is the active spring. An altitude is a point (weighted combination of the tet's
//! vertices) against its foot, along the face normal or the common normal of two edges, so
//! it is a [`LinearSpring`] with frozen weights and direction.
//!
//! Signs: each altitude's direction comes from the vertex order (face normal `(b−a)×(c−a)`,
//! edge normal `e1×e2`), and the rest tet fixes a sign so that the rest altitude is positive.
//! An inverted tet then has a negative altitude and its spring pushes it back through zero.
//! Degenerate cases: a face of zero area or parallel edges yields no altitude; a flat rest
//! tet (every altitude below `flat` × its longest edge) gets no altitude spring at all.
use super::linear::LinearSpring;
use super::vec3::*;

/// Point–face altitudes: (point, face a, b, c), faces ordered so that a positively oriented
/// tet has a positive altitude.
const POINT_FACE: [[usize; 4]; 4] = [[0, 1, 3, 2], [1, 0, 2, 3], [2, 0, 3, 1], [3, 0, 1, 2]];
/// Edge–edge altitudes: (a, b) against (c, d).
const EDGE_EDGE: [[usize; 4]; 3] = [[0, 1, 2, 3], [0, 2, 3, 1], [0, 3, 1, 2]];

/// One altitude of a tet: `d = Σ w_j x_{tet[j]}`, signed length `dir·d`, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Altitude {
    /// Which of the 7 altitudes (0..4 point–face, 4..7 edge–edge).
    pub kind: usize,
    /// Weight of each tet vertex (+1 on the point side, minus the foot weights).
    pub w: [f64; 4],
    /// Unit direction (sign from the vertex order, not yet from the rest shape).
    pub dir: V3,
    /// Signed altitude `dir·d`, m.
    pub height: f64,
}

/// Altitude `kind` (0..7) of the tet with vertices `x` (4 by 3, m); None when degenerate
/// (a face of area below `eps`·scale², or edges parallel within `eps`).
pub fn altitude(x: &[V3; 4], kind: usize, eps: f64) -> Option<Altitude> {
    let scale2 = (0..4).flat_map(|i| (i + 1..4).map(move |j| (i, j))).map(|(i, j)| dot(sub(x[i], x[j]), sub(x[i], x[j]))).fold(0.0, f64::max);
    if scale2 <= 0.0 {
        return None;
    }
    if kind < 4 {
        let [p, a, b, c] = POINT_FACE[kind];
        let (e1, e2) = (sub(x[b], x[a]), sub(x[c], x[a]));
        let n = cross(e1, e2);
        let area2 = norm(n);
        if area2 <= eps * scale2 {
            return None;
        }
        let n = scale(n, 1.0 / area2);
        let h = dot(sub(x[p], x[a]), n);
        // Foot q = p − h n in barycentric coordinates of (a, b, c).
        let q = sub(sub(x[p], x[a]), scale(n, h));
        let (d11, d12, d22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let (q1, q2) = (dot(q, e1), dot(q, e2));
        let det = d11 * d22 - d12 * d12;
        let u = (d22 * q1 - d12 * q2) / det;
        let v = (d11 * q2 - d12 * q1) / det;
        let mut w = [0.0; 4];
        w[p] = 1.0;
        w[a] = -(1.0 - u - v);
        w[b] = -u;
        w[c] = -v;
        Some(Altitude { kind, w, dir: n, height: h })
    } else {
        let [a, b, c, d] = EDGE_EDGE[kind - 4];
        let (e1, e2, r) = (sub(x[b], x[a]), sub(x[d], x[c]), sub(x[c], x[a]));
        let n = cross(e1, e2);
        let ln = norm(n);
        if ln <= eps * scale2 {
            return None;
        }
        let n = scale(n, 1.0 / ln);
        // Closest points of the two lines: a + s e1 and c + t e2.
        let (d11, d12, d22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let (r1, r2) = (dot(r, e1), dot(r, e2));
        let det = d11 * d22 - d12 * d12;
        let s = (d22 * r1 - d12 * r2) / det;
        let t = (d12 * r1 - d11 * r2) / det;
        let mut w = [0.0; 4];
        w[a] = -(1.0 - s);
        w[b] = -s;
        w[c] = 1.0 - t;
        w[d] = t;
        let h = dot(r, n);
        Some(Altitude { kind, w, dir: n, height: h })
    }
}

/// The rest data of one tet's altitude springs: each altitude's rest length and sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TetAltitudes {
    /// Rest altitude |h| of each kind, m (0 = degenerate, never active).
    pub rest: [f64; 7],
    /// Sign that makes each rest altitude positive.
    pub sign: [f64; 7],
}

impl TetAltitudes {
    /// Rest data of the tet `x` (4 by 3, m); None when the tet is flat (every altitude below
    /// `flat` times its longest edge).
    pub fn new(x: &[V3; 4], flat: f64) -> Option<TetAltitudes> {
        let longest = (0..4).flat_map(|i| (i + 1..4).map(move |j| (i, j))).map(|(i, j)| norm(sub(x[i], x[j]))).fold(0.0, f64::max);
        let mut rest = [0.0; 7];
        let mut sign = [1.0; 7];
        let mut any = false;
        for k in 0..7 {
            if let Some(a) = altitude(x, k, 1e-12) {
                if a.height.abs() > flat * longest {
                    rest[k] = a.height.abs();
                    sign[k] = a.height.signum();
                    any = true;
                }
            }
        }
        any.then_some(TetAltitudes { rest, sign })
    }

    /// The active altitude spring at the current shape `x` (4 by 3, m): the shortest
    /// non-degenerate altitude, direction and weights frozen now, on particles `idx`, with
    /// stiffness `k` N, damping `zeta` × critical for `masses` (kg, per vertex).
    pub fn active_spring(&self, x: &[V3; 4], idx: [u32; 4], k: f64, masses: &[f64; 4], zeta: f64) -> Option<LinearSpring> {
        let mut best: Option<(f64, Altitude)> = None;
        for kind in 0..7 {
            if self.rest[kind] == 0.0 {
                continue;
            }
            if let Some(a) = altitude(x, kind, 1e-12) {
                let h = a.height.abs();
                if best.as_ref().is_none_or(|(bh, _)| h < *bh) {
                    best = Some((h, a));
                }
            }
        }
        let (_, a) = best?;
        let s = self.sign[a.kind];
        Some(LinearSpring::weighted(idx, a.w, scale(a.dir, s), k, self.rest[a.kind], masses, zeta))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tet() -> [V3; 4] {
        [[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.2, 0.9, 0.1], [0.3, 0.2, 0.8]]
    }

    #[test]
    fn altitude_weights_give_the_height_and_its_gradient() {
        let x = tet();
        for k in 0..7 {
            let a = altitude(&x, k, 1e-12).unwrap();
            // d = Σ w x is along dir with length height.
            let mut d = [0.0; 3];
            for j in 0..4 {
                d = axpy(d, a.w[j], x[j]);
            }
            assert!(norm(sub(d, scale(a.dir, a.height))) < 1e-12, "kind {k}");
            assert!((a.w.iter().sum::<f64>()).abs() < 1e-12, "translation invariant");
            // ∂h/∂x_j = w_j dir: finite differences of the height.
            let h = 1e-6;
            for j in 0..4 {
                for c in 0..3 {
                    let mut p = x;
                    let mut m = x;
                    p[j][c] += h;
                    m[j][c] -= h;
                    let fd = (altitude(&p, k, 1e-12).unwrap().height - altitude(&m, k, 1e-12).unwrap().height) / (2.0 * h);
                    assert!((fd - a.w[j] * a.dir[c]).abs() < 1e-6, "kind {k} vertex {j} axis {c}: {fd} vs {}", a.w[j] * a.dir[c]);
                }
            }
        }
    }

    #[test]
    fn positive_tet_has_positive_point_face_altitudes() {
        let x = tet();
        for k in 0..4 {
            assert!(altitude(&x, k, 1e-12).unwrap().height > 0.0, "kind {k}");
        }
    }

    #[test]
    fn inversion_flips_the_active_spring_length() {
        let x = tet();
        let rest = TetAltitudes::new(&x, 1e-6).unwrap();
        let idx = [0, 1, 2, 3];
        let m = [1.0; 4];
        let s = rest.active_spring(&x, idx, 4.14, &m, 1.0).unwrap();
        assert!((s.length(&x) - s.l0).abs() < 1e-12, "at rest");
        // Push vertex 3 through the opposite face.
        let mut y = x;
        y[3][2] = -0.3;
        let s = rest.active_spring(&y, idx, 4.14, &m, 1.0).unwrap();
        assert!(s.length(&y) < 0.0, "inverted tet has a negative altitude");
        let mut f = vec![[0.0; 3]; 4];
        s.add_force(&y, &[[0.0; 3]; 4], &mut f);
        assert!(f[3][2] > 0.0, "the spring pushes vertex 3 back up: {f:?}");
    }

    #[test]
    fn flat_and_degenerate_tets_are_handled() {
        // A flat rest tet gets no altitude springs.
        let flat = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        assert!(TetAltitudes::new(&flat, 1e-6).is_none());
        // All points coincide: nothing, no NaN.
        assert!(altitude(&[[0.5; 3]; 4], 0, 1e-12).is_none());
        // A tet that collapses to a plane during the step still yields a finite spring.
        let rest = TetAltitudes::new(&tet(), 1e-6).unwrap();
        let s = rest.active_spring(&flat, [0, 1, 2, 3], 4.14, &[1.0; 4], 1.0);
        let s = s.expect("some altitude stays defined on a flattened tet");
        assert!(s.dir.iter().all(|v| v.is_finite()) && s.length(&flat).abs() < 1e-12);
        // Parallel edges: the edge-edge altitude is degenerate.
        let par = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5], [1.0, 1.0, 0.5]];
        assert!(altitude(&par, 4, 1e-12).is_none());
    }
}
