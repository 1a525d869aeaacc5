//! Matting: hair plastered onto the skin. Each strand is walked root to tip; a particle
//! continues the strand's own direction from the previous (already matted) particle, is
//! projected onto the body's offset surface at `offset` m (the closest body point plus
//! `offset` along the outward normal), blended toward that projection by `strength`, and put
//! back at its rest distance from the previous particle, so the strand keeps its length and
//! lies along the skin. Run on a clumped groom for the heavier wetting of matted fur.
use super::{for_each_strand_mut, lerp3, norm, sub};
use crate::geometry::body_distance::BodyDistance;

/// How the hair lies on the skin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatteParams {
    /// Distance of the matted hair from the skin, m.
    pub offset: f32,
    /// Fraction of the way onto the offset surface, [0, 1].
    pub strength: f32,
    /// Projection + length restoration passes per particle.
    pub iterations: usize,
    /// Direction a strand standing straight out of the skin falls along (unit; gravity).
    pub fall: [f32; 3],
}

impl Default for MatteParams {
    fn default() -> Self {
        MatteParams { offset: 2e-3, strength: 1.0, iterations: 3, fall: [0.0, -1.0, 0.0] }
    }
}

/// Mattes a rest-pose groom (`points` #P by 3, m; `offsets` #S + 1) onto the rest body
/// `body`. Roots stay; segment lengths are kept. Writes `out` #P by 3 (m).
pub fn matte(points: &[[f32; 3]], offsets: &[u32], body: &BodyDistance, params: &MatteParams, out: &mut [[f32; 3]]) {
    // Far enough to find the skin from any hair particle; fur is short next to the body.
    let reach = f32::INFINITY;
    for_each_strand_mut(offsets, out, |_, a, b, o| {
        if a == b {
            return;
        }
        let own = &points[a..b];
        o[0] = own[0];
        for k in 1..own.len() {
            let d = sub(own[k], own[k - 1]);
            let l = norm(d);
            let prev = o[k - 1];
            // Start along the strand's direction laid into the skin's tangent plane (falling
            // along `fall` where the strand stands straight out), then project.
            let mut y = [prev[0] + d[0], prev[1] + d[1], prev[2] + d[2]];
            if let Some(c) = body.closest(prev, reach) {
                let n = c.normal;
                let tangent = |v: [f32; 3]| {
                    let vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
                    [v[0] - vn * n[0], v[1] - vn * n[1], v[2] - vn * n[2]]
                };
                let mut tan = tangent(d);
                if norm(tan) < 0.2 * l {
                    tan = tangent(params.fall);
                }
                let tl = norm(tan);
                if tl > 1e-12 && l > 0.0 {
                    let dir = lerp3([d[0] / l, d[1] / l, d[2] / l], [tan[0] / tl, tan[1] / tl, tan[2] / tl], params.strength);
                    let dl = norm(dir).max(1e-12);
                    y = [prev[0] + l * dir[0] / dl, prev[1] + l * dir[1] / dl, prev[2] + l * dir[2] / dl];
                }
            }
            for _ in 0..params.iterations.max(1) {
                let Some(c) = body.closest(y, reach) else { break };
                let on = [c.point[0] + params.offset * c.normal[0], c.point[1] + params.offset * c.normal[1], c.point[2] + params.offset * c.normal[2]];
                let q = lerp3(y, on, params.strength);
                let dq = sub(q, prev);
                let n = norm(dq);
                y = if n > 1e-12 { [prev[0] + l * dq[0] / n, prev[1] + l * dq[1] / n, prev[2] + l * dq[2] / n] } else { y };
            }
            o[k] = y;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::sdf::sphere_mesh;

    #[test]
    fn matted_strands_lie_near_the_skin_and_keep_their_length() {
        let (v, t) = sphere_mesh(1.0, 4);
        let body = BodyDistance::new(&v, &t);
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        for s in 0..30 {
            let th = 0.4 + 2.3 * s as f32 / 30.0;
            let ph = 2.4 * s as f32;
            let n = [th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()];
            let root = body.closest(n, 10.0).unwrap().point;
            for i in 0..8 {
                let r = 0.02 * i as f32; // straight out along the normal
                pts.push([root[0] + r * n[0], root[1] + r * n[1], root[2] + r * n[2]]);
            }
            off.push(pts.len() as u32);
        }
        let mut out = vec![[0.0; 3]; pts.len()];
        let p = MatteParams { offset: 0.005, strength: 1.0, iterations: 4, fall: [0.0, -1.0, 0.0] };
        matte(&pts, &off, &body, &p, &mut out);
        for s in 0..30 {
            let (a, b) = (off[s] as usize, off[s + 1] as usize);
            assert_eq!(out[a], pts[a]);
            for i in a + 1..b {
                let l0 = norm(sub(pts[i], pts[i - 1]));
                assert!((norm(sub(out[i], out[i - 1])) - l0).abs() < 1e-5);
            }
            let d_before = body.signed_distance(pts[b - 1]);
            let d_after = body.signed_distance(out[b - 1]);
            assert!(d_before > 0.13 && d_after < 0.02 && d_after > -1e-4, "strand {s}: {d_before} -> {d_after}");
        }
    }
}
