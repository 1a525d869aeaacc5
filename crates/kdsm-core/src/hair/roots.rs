//! Hair roots bound to the body surface by (triangle, barycentric) pairs.
use rayon::prelude::*;

/// The point with barycentric weights `b` in triangle (v0, v1, v2), in f32 and in this exact
/// order (`b0·v0 + b1·v1 + b2·v2`), so roots computed anywhere agree bit for bit.
#[inline]
pub fn triangle_point(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|k| b[0] * v0[k] + b[1] * v1[k] + b[2] * v2[k])
}

/// Root positions on a (deformed) body: `vertices` #N by 3, `triangles` #M by 3,
/// `root_triangle` #S, `root_bary` #S by 3. Writes `out` (#S by 3, m).
pub fn root_positions(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    root_triangle: &[u32],
    root_bary: &[[f32; 3]],
    out: &mut [[f32; 3]],
) {
    out.par_iter_mut().with_min_len(4096).zip(root_triangle.par_iter().zip(root_bary.par_iter())).for_each(|(o, (&t, &b))| {
        let [a, c, d] = triangles[t as usize];
        *o = triangle_point(vertices[a as usize], vertices[c as usize], vertices[d as usize], b);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_follow_their_triangle() {
        let v = vec![[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        let mut out = vec![[0.0; 3]; 2];
        root_positions(&v, &[[0, 1, 2]], &[0, 0], &[[1.0, 0.0, 0.0], [0.25, 0.25, 0.5]], &mut out);
        assert_eq!(out[0], [0.0, 0.0, 0.0]);
        assert_eq!(out[1], [0.25, 1.0, 0.0]);
    }
}
