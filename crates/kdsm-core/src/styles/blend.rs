//! The per-frame blend: `x_p = Σ_s α_ps · X_s(p)`, `X_s(p)` particle p through style s's
//! embedding in the deformed KDSM, `α_p` from its wetness along the ramp; the rest length of
//! each segment blends by the same weights. The blended targets then go through the
//! kinematic sweep (`hair::kinematic::kinematic_sweep`): root on the body, blended rest
//! lengths restored root to tip, pushout of the body.
use super::ramp::ramp;
use crate::hair::embedding::TetCorners;
use crate::hair::kinematic::{kinematic_sweep, KinematicParams, KinematicReport, Pushout};

/// One style's per-particle data (all #P, the dry groom's particle order).
#[derive(Clone, Copy, Debug)]
pub struct StyleEmbedding<'a> {
    /// Embedding tet of each particle in the reference KDSM.
    pub tet: &'a [u32],
    /// First three barycentric weights of each particle, #P by 3.
    pub bary: &'a [[f32; 3]],
    /// Rest length of the segment ending at each particle in this style's groom, m.
    pub rest_lengths: &'a [f32],
}

/// The blended target of particle `i`, its blended rest length (m) and the KDSM tet it is
/// reconstructed in (that of the style it is nearer on the ramp), `corners` the deformed
/// KDSM's: exactly style s's when the ramp puts all the weight on s.
#[inline]
pub fn blended_target(corners: &TetCorners, styles: &[StyleEmbedding], knots: &[f32], w: f32, i: usize) -> ([f32; 3], f32, u32) {
    let (s, t) = ramp(knots, w);
    let a = &styles[s];
    if t == 0.0 {
        return (corners.point(a.tet[i], a.bary[i]), a.rest_lengths[i], a.tet[i]);
    }
    let b = &styles[s + 1];
    let la = a.rest_lengths[i];
    let l = la + t * (b.rest_lengths[i] - la);
    if a.tet[i] == b.tet[i] {
        // One tet for both: reconstruction is linear in the weights, so blend those instead
        // (the same point up to f32 rounding, for one reconstruction instead of two).
        let w = super::lerp3(a.bary[i], b.bary[i], t);
        return (corners.point(a.tet[i], w), l, a.tet[i]);
    }
    let xa = corners.point(a.tet[i], a.bary[i]);
    let xb = corners.point(b.tet[i], b.bary[i]);
    (super::lerp3(xa, xb, t), l, if t < 0.5 { a.tet[i] } else { b.tet[i] })
}

/// One frame of blendshape hair: `kdsm_vertices` #V by 3 (deformed KDSM), `tets` #T by 4,
/// `strand_offsets` #S + 1, `styles` along the ramp `knots` (#S styles, strictly increasing),
/// `wetness` #P (the lagged look, [0, 1]), `roots` #S by 3 (m), `body` the pushout body.
/// Writes `out` #P by 3 (m). Parallel over strands, deterministic.
#[allow(clippy::too_many_arguments)]
pub fn blend_step(
    kdsm_vertices: &[[f32; 3]],
    tets: &[[u32; 4]],
    strand_offsets: &[u32],
    styles: &[StyleEmbedding],
    knots: &[f32],
    wetness: &[f32],
    roots: &[[f32; 3]],
    body: Option<Pushout>,
    params: &KinematicParams,
    out: &mut [[f32; 3]],
) -> KinematicReport {
    assert_eq!(styles.len(), knots.len(), "one knot per style");
    assert!(!styles.is_empty(), "at least one style");
    let p = out.len();
    assert_eq!(wetness.len(), p, "one wetness per particle");
    for s in styles {
        assert!(s.tet.len() == p && s.bary.len() == p && s.rest_lengths.len() == p, "style arrays are #P");
    }
    let corners = TetCorners::new(kdsm_vertices, tets);
    let target = |i: usize| blended_target(&corners, styles, knots, wetness[i], i);
    kinematic_sweep(strand_offsets, roots, body, params, &target, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hair::embedding::embed;
    use crate::hair::kinematic::{kinematic_step, EmbeddedStrands};

    fn cube() -> (Vec<[f32; 3]>, Vec<[u32; 4]>) {
        let v = (0..8).map(|i| [2.0 * (i & 1) as f32 - 1.0, 2.0 * ((i >> 1) & 1) as f32 - 1.0, 2.0 * ((i >> 2) & 1) as f32 - 1.0]).collect();
        (v, vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]])
    }

    fn strands(bend: f32) -> (Vec<[f32; 3]>, Vec<u32>, Vec<f32>) {
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        for s in 0..12 {
            let x = -0.6 + 0.1 * s as f32;
            for i in 0..8 {
                let h = 0.08 * i as f32;
                pts.push([x + bend * h * h, -0.5 + h, 0.1 * (s % 3) as f32]);
            }
            off.push(pts.len() as u32);
        }
        let mut rest = vec![0f32; pts.len()];
        for s in 0..off.len() - 1 {
            for i in off[s] as usize + 1..off[s + 1] as usize {
                rest[i] = super::super::norm(super::super::sub(pts[i], pts[i - 1]));
            }
        }
        (pts, off, rest)
    }

    #[test]
    fn the_end_knots_reproduce_the_end_styles_exactly() {
        let (v, t) = cube();
        let (dry, off, dry_rest) = strands(0.0);
        let (wet, _, wet_rest) = strands(1.5);
        let ed = embed(&v, &t, &dry);
        let ew = embed(&v, &t, &wet);
        let styles = [
            StyleEmbedding { tet: &ed.tet, bary: &ed.bary, rest_lengths: &dry_rest },
            StyleEmbedding { tet: &ew.tet, bary: &ew.bary, rest_lengths: &wet_rest },
        ];
        let roots: Vec<[f32; 3]> = (0..off.len() - 1).map(|s| dry[off[s] as usize]).collect();
        // A sheared KDSM, so reconstruction is not the identity.
        let moved: Vec<[f32; 3]> = v.iter().map(|p| [p[0] + 0.2 * p[1], p[1], p[2]]).collect();
        let params = KinematicParams::default();
        for (w, e, rest) in [(0.0, &ed, &dry_rest), (1.0, &ew, &wet_rest)] {
            let mut out = vec![[0.0; 3]; dry.len()];
            blend_step(&moved, &t, &off, &styles, &[0.0, 1.0], &vec![w; dry.len()], &roots, None, &params, &mut out);
            let mut want = vec![[0.0; 3]; dry.len()];
            let es = EmbeddedStrands { strand_offsets: &off, rest_lengths: rest, tet: &e.tet, bary: &e.bary };
            kinematic_step(&moved, &t, &es, &roots, None, &params, &mut want);
            assert_eq!(out, want, "w = {w}");
        }
        // Halfway: the blended rest lengths hold.
        let mut out = vec![[0.0; 3]; dry.len()];
        let r = blend_step(&moved, &t, &off, &styles, &[0.0, 1.0], &vec![0.5; dry.len()], &roots, None, &params, &mut out);
        assert!(r.max_length_error < 1e-5);
        let i = 5;
        let l = super::super::norm(super::super::sub(out[i], out[i - 1]));
        assert!((l - 0.5 * (dry_rest[i] + wet_rest[i])).abs() < 1e-5);
    }
}
