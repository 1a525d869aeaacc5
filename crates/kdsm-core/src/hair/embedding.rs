//! Embedding: each hair particle's tet and barycentric weights in the reference KDSM.
use glam::{Vec3, Vec4};
use rayon::prelude::*;

use crate::geometry::tet::interpolate;
use crate::geometry::tet_locator::TetLocator;

/// Per-particle embedding in a tet mesh (struct of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Embedding {
    /// Tet of each particle, #P.
    pub tet: Vec<u32>,
    /// First three barycentric weights of each particle, #P by 3 (the fourth is 1 − sum).
    pub bary: Vec<[f32; 3]>,
    /// Number of particles outside every tet (embedded with extrapolated weights).
    pub outside: usize,
}

/// Embeds `points` (#P by 3, m) in the tet mesh (`vertices` #V by 3, `tets` #T by 4):
/// the containing tet with the largest minimum weight, or for a point outside the mesh the
/// nearest tet found with extrapolated weights. Panics on an empty mesh.
pub fn embed(vertices: &[[f32; 3]], tets: &[[u32; 4]], points: &[[f32; 3]]) -> Embedding {
    assert!(!tets.is_empty(), "embedding needs at least one tet");
    let locator = TetLocator::new(vertices, tets);
    let located: Vec<(u32, [f32; 3], bool)> = points
        .par_iter()
        .with_min_len(1024)
        .map(|p| {
            let l = locator.locate(*p).expect("non-empty mesh");
            (l.tet, [l.bary[0] as f32, l.bary[1] as f32, l.bary[2] as f32], l.inside)
        })
        .collect();
    let outside = located.iter().filter(|l| !l.2).count();
    let (tet, bary) = located.into_iter().map(|(t, b, _)| (t, b)).unzip();
    Embedding { tet, bary, outside }
}

/// Positions of embedded particles in the (deformed) tet mesh, #P by 3: `x_p = Σ w_i v_i`.
pub fn reconstruct(vertices: &[[f32; 3]], tets: &[[u32; 4]], tet: &[u32], bary: &[[f32; 3]], out: &mut [[f32; 3]]) {
    out.par_iter_mut().with_min_len(4096).zip(tet.par_iter().zip(bary.par_iter())).for_each(|(o, (&t, &w))| {
        *o = reconstruct_one(vertices, tets[t as usize], w);
    });
}

/// Position of one particle with weights `w` in tet `t`.
#[inline]
pub fn reconstruct_one(vertices: &[[f32; 3]], t: [u32; 4], w: [f32; 3]) -> [f32; 3] {
    interpolate(vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize], vertices[t[3] as usize], w)
}

/// A deformed tet mesh's corners gathered tet by tet (each corner x, y, z, 0), for the
/// per-frame reconstruction of millions of particles: one read of a tet's row instead of its
/// four vertex indices and then the four vertices, and the weighted sum in lanes.
#[derive(Clone, Debug)]
pub struct TetCorners(Vec<[Vec4; 4]>);

impl TetCorners {
    /// The corners of `tets` (#T by 4) in `vertices` (#V by 3, m); panics on an index out of
    /// range.
    pub fn new(vertices: &[[f32; 3]], tets: &[[u32; 4]]) -> TetCorners {
        TetCorners(tets.par_iter().with_min_len(1024).map(|t| t.map(|i| Vec3::from_array(vertices[i as usize]).extend(0.0))).collect())
    }

    /// `reconstruct_one` of weights `w` in tet `t`, bit for bit (the same products and sums,
    /// coordinate by coordinate).
    #[inline]
    pub fn point(&self, t: u32, w: [f32; 3]) -> [f32; 3] {
        let [a, b, c, d] = &self.0[t as usize];
        let w3 = 1.0 - w[0] - w[1] - w[2];
        (*a * w[0] + *b * w[1] + *c * w[2] + *d * w3).truncate().to_array()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathered_corners_reconstruct_bit_for_bit() {
        let v: Vec<[f32; 3]> = (0..8).map(|i| [0.3 + (i & 1) as f32 * 1.7, -2.1 + ((i >> 1) & 1) as f32 * 0.9, 4.0 + ((i >> 2) & 1) as f32 * 1.3]).collect();
        let t = vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]];
        let corners = TetCorners::new(&v, &t);
        for i in 0..2000 {
            let f = i as f32;
            // Inside and outside (extrapolated) weights.
            let w = [(f * 0.618).fract() * 1.6 - 0.3, (f * 0.414).fract() - 0.1, (f * 0.732).fract() * 0.8];
            let k = i % t.len();
            assert_eq!(corners.point(k as u32, w), reconstruct_one(&v, t[k], w), "tet {k}, weights {w:?}");
        }
    }

    #[test]
    fn embed_then_reconstruct_returns_the_points() {
        let v: Vec<[f32; 3]> = (0..8).map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32]).collect();
        let t = vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]];
        let pts: Vec<[f32; 3]> = (0..500).map(|i| {
            let f = i as f32;
            [(f * 0.618).fract(), (f * 0.414).fract(), (f * 0.732).fract()]
        }).collect();
        let e = embed(&v, &t, &pts);
        assert_eq!(e.outside, 0);
        let mut out = vec![[0.0; 3]; pts.len()];
        reconstruct(&v, &t, &e.tet, &e.bary, &mut out);
        for (a, b) in out.iter().zip(&pts) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6);
            }
        }
        let far = embed(&v, &t, &[[2.0, 0.5, 0.5]]);
        assert_eq!(far.outside, 1);
    }
}
