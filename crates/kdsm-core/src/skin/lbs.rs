//! Linear blend skinning of points (KDSM vertices or body vertices).
use rayon::prelude::*;

/// A joint's skinning matrix: row-major 4×4, `x' = M · [x, 1]` (the joint's current world
/// transform times the inverse of its rest world transform).
pub type SkinMatrix = [f64; 16];

/// Skins `rest` (#V by 3, m) with dense `weights` (#V by J, row-major, rows sum to 1) and
/// `matrices` (J): `x'_v = Σ_j w_vj · M_j · [x_v, 1]`, evaluated in f64. Writes `out` (#V by 3).
pub fn skin_points(rest: &[[f32; 3]], weights: &[f32], matrices: &[SkinMatrix], out: &mut [[f32; 3]]) {
    let j = matrices.len();
    assert_eq!(weights.len(), rest.len() * j, "weights must be #V by J");
    assert_eq!(out.len(), rest.len());
    out.par_iter_mut().with_min_len(512).enumerate().for_each(|(v, o)| {
        let x = rest[v].map(|c| c as f64);
        let mut acc = [0f64; 3];
        for (k, m) in matrices.iter().enumerate() {
            let w = weights[v * j + k] as f64;
            if w == 0.0 {
                continue;
            }
            for r in 0..3 {
                acc[r] += w * (m[4 * r] * x[0] + m[4 * r + 1] * x[1] + m[4 * r + 2] * x[2] + m[4 * r + 3]);
            }
        }
        *o = acc.map(|c| c as f32);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn translation(t: [f64; 3]) -> SkinMatrix {
        [1.0, 0.0, 0.0, t[0], 0.0, 1.0, 0.0, t[1], 0.0, 0.0, 1.0, t[2], 0.0, 0.0, 0.0, 1.0]
    }

    #[test]
    fn blends_transforms_by_weight() {
        let rest = vec![[0.0f32, 0.0, 0.0], [1.0, 2.0, 3.0]];
        let w = vec![1.0f32, 0.0, 0.25, 0.75];
        let m = vec![translation([1.0, 0.0, 0.0]), translation([0.0, 4.0, 0.0])];
        let mut out = vec![[0.0; 3]; 2];
        skin_points(&rest, &w, &m, &mut out);
        assert_eq!(out[0], [1.0, 0.0, 0.0]);
        assert_eq!(out[1], [1.25, 5.0, 3.0]);
    }
}
