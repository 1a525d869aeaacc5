//! KDSM skinning of a point-cached body (no skeleton): each KDSM vertex is bound to the local
//! frame of its closest rest body triangle (triangle, barycentric coordinates of the closest
//! point, offset in the triangle's orthonormal frame) and rebuilt from the deformed triangle.
//! A rigid motion of the body moves every bound point rigidly.
use rayon::prelude::*;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn normalize(a: V3) -> Option<V3> {
    let n = dot(a, a).sqrt();
    (n > 0.0 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}
fn load(v: &[[f32; 3]], i: u32) -> V3 {
    v[i as usize].map(|c| c as f64)
}

/// Orthonormal frame (e1 along edge 0→1, e2 in the plane, n the normal) of triangle a, b, c,
/// or None for a degenerate triangle.
pub fn triangle_frame(a: V3, b: V3, c: V3) -> Option<[V3; 3]> {
    let e1 = normalize(sub(b, a))?;
    let n = normalize(cross(sub(b, a), sub(c, a)))?;
    Some([e1, cross(n, e1), n])
}

fn anchor(v: &[[f32; 3]], t: [u32; 3], bary: [f32; 3]) -> (V3, V3, V3, V3) {
    let (a, b, c) = (load(v, t[0]), load(v, t[1]), load(v, t[2]));
    let w = bary.map(|x| x as f64);
    let p = [0, 1, 2].map(|k| w[0] * a[k] + w[1] * b[k] + w[2] * c[k]);
    (p, a, b, c)
}

/// Offsets (in each triangle's rest frame) of `points` from their anchors: the barycentric
/// point `bary` of triangle `triangle[i]` of the rest body. Degenerate rest triangles give a
/// zero offset (the point then follows its anchor).
pub fn bind(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    points: &[[f32; 3]],
    triangle: &[u32],
    bary: &[[f32; 3]],
) -> Vec<[f32; 3]> {
    (0..points.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            let (p, a, b, c) = anchor(vertices, triangles[triangle[i] as usize], bary[i]);
            match triangle_frame(a, b, c) {
                Some(f) => {
                    let d = sub(points[i].map(|x| x as f64), p);
                    [dot(d, f[0]) as f32, dot(d, f[1]) as f32, dot(d, f[2]) as f32]
                }
                None => [0.0; 3],
            }
        })
        .collect()
}

/// Rebuilds bound points from the deformed body `vertices`: anchor + offset in the deformed
/// triangle's frame. A triangle degenerate in this frame keeps only the anchor. Writes `out`.
pub fn deform(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    triangle: &[u32],
    bary: &[[f32; 3]],
    offsets: &[[f32; 3]],
    out: &mut [[f32; 3]],
) {
    out.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, o)| {
        let (p, a, b, c) = anchor(vertices, triangles[triangle[i] as usize], bary[i]);
        let q = match triangle_frame(a, b, c) {
            Some(f) => {
                let d = offsets[i].map(|x| x as f64);
                [0, 1, 2].map(|k| p[k] + d[0] * f[0][k] + d[1] * f[1][k] + d[2] * f[2][k])
            }
            None => p,
        };
        *o = q.map(|x| x as f32);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        (vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
         vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    }

    #[test]
    fn rest_pose_round_trips() {
        let (v, t) = tetra();
        let pts = vec![[0.2f32, 0.3, -0.5], [0.5, -0.4, 0.1]];
        let tri = vec![0u32, 1];
        let bary = vec![[0.5f32, 0.3, 0.2], [0.2, 0.5, 0.3]];
        let off = bind(&v, &t, &pts, &tri, &bary);
        let mut out = vec![[0f32; 3]; 2];
        deform(&v, &t, &tri, &bary, &off, &mut out);
        for (a, b) in out.iter().zip(&pts) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn rigid_motion_moves_points_rigidly() {
        let (v, t) = tetra();
        let pts = vec![[0.3f32, 0.2, -0.7], [2.0, 1.0, 3.0]];
        let tri = vec![0u32, 3];
        let bary = vec![[0.2f32, 0.3, 0.5], [0.3, 0.3, 0.4]];
        let off = bind(&v, &t, &pts, &tri, &bary);
        let (s, c) = (0.6f64.sin(), 0.6f64.cos());
        let rot = |p: [f32; 3]| {
            let p = p.map(|x| x as f64);
            [(c * p[0] - s * p[1] + 1.0) as f32, (s * p[0] + c * p[1] - 2.0) as f32, (p[2] + 0.5) as f32]
        };
        let moved: Vec<[f32; 3]> = v.iter().map(|&p| rot(p)).collect();
        let mut out = vec![[0f32; 3]; 2];
        deform(&moved, &t, &tri, &bary, &off, &mut out);
        for (a, p) in out.iter().zip(&pts) {
            let b = rot(*p);
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-5, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn degenerate_triangle_keeps_the_anchor() {
        let v = vec![[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let t = vec![[0u32, 1, 2]];
        let off = bind(&v, &t, &[[0.5, 1.0, 0.0]], &[0], &[[0.5, 0.5, 0.0]]);
        assert_eq!(off[0], [0.0; 3]);
        let mut out = vec![[9f32; 3]; 1];
        deform(&v, &t, &[0], &[[0.5, 0.5, 0.0]], &[[1.0, 1.0, 1.0]], &mut out);
        assert_eq!(out[0], [0.5, 0.0, 0.0]);
    }
}
