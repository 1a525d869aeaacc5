//! Buried skin (docs/design.md §3.5): skin that linear blend skinning has pushed inside
//! another part of the deformed body (a leg against the torso, a bent neck). Its triangles
//! are found every frame by the generalized winding number just outside them
//! ([`FastWinding::buried_triangles`]); strands rooted there start inside the body, and no
//! pushout toward the nearest skin can take them out, since that skin is itself inside.
//! Their treatment: each leaves the body by the shortest way, straight for the nearest point
//! of free skin (not buried) just outside it, at its rest lengths, and from there follows its
//! swept positions where they are outside (by the winding number), else goes on straight the
//! way out, else is pushed toward the nearest free skin. What is still inside after that is
//! counted, not hidden.
use rayon::prelude::*;

use crate::geometry::body_distance::{BodyDistance, ClosestPoint};
use crate::geometry::fast_winding::FastWinding;

/// Where a buried triangle's test point sits off its centroid, as a fraction of its longest
/// edge: close enough that a fold narrower than that is rare, far enough for f64.
pub const PROBE_OFFSET: f64 = 1e-3;

/// Pushes per particle toward the free skin after the strand has left the body.
const PUSHES: usize = 4;

/// A frame's buried skin.
#[derive(Clone, Debug)]
pub struct BuriedSkin {
    /// Whether each body triangle (#T) is buried.
    pub triangles: Vec<bool>,
    /// Whether each strand (#S) is rooted on a buried triangle.
    pub strands: Vec<bool>,
    /// Whether each body triangle (#T) is buried, crosses another or shares a vertex with one
    /// that does: the skin whose nearest points may lie inside another part of the body, where
    /// the pseudonormal's side is not the body's (pushout asks the winding number there).
    pub near_fold: Vec<bool>,
}

impl BuriedSkin {
    /// The buried triangles of the body `winding` and `distance` are fit to (the same pose)
    /// and the strands rooted on them (`root_triangles` #S, indices into the body's triangles).
    pub fn new(winding: &FastWinding, distance: &BodyDistance, root_triangles: &[u32]) -> BuriedSkin {
        let crossing = distance.crossing_triangles();
        let triangles = winding.buried_triangles(PROBE_OFFSET, &crossing);
        let strands = root_triangles.par_iter().map(|&t| triangles[t as usize]).collect();
        let mut near_fold: Vec<bool> = triangles.iter().zip(&crossing).map(|(&b, &c)| b || c).collect();
        winding.grow_by_a_ring(&mut near_fold);
        BuriedSkin { triangles, strands, near_fold }
    }

    /// Whether any skin is near a fold (else the pseudonormal's side is the body's everywhere).
    pub fn folds(&self) -> bool {
        self.near_fold.iter().any(|&f| f)
    }

    /// Strands rooted on buried skin.
    pub fn root_count(&self) -> usize {
        self.strands.iter().filter(|&&b| b).count()
    }

    /// The free (not buried) triangles of `triangles` (#T by 3).
    pub fn free_triangles(&self, triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
        triangles.iter().zip(&self.triangles).filter(|(_, &b)| !b).map(|(t, _)| *t).collect()
    }
}

#[inline]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn toward(prev: [f32; 3], to: [f32; 3], l: f32, fallback: [f32; 3]) -> [f32; 3] {
    let d = sub(to, prev);
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let (d, n) = if n > 1e-30 { (d, n) } else { (fallback, (fallback[0].powi(2) + fallback[1].powi(2) + fallback[2].powi(2)).sqrt().max(1e-30)) };
    let k = l / n;
    [prev[0] + k * d[0], prev[1] + k * d[1], prev[2] + k * d[2]]
}

/// The point `thickness` m out of the free skin at `c` (the closest free point to `from`):
/// along the skin's normal there, or, where that is inside (the seam where buried skin meets
/// free skin, whose one-sided normal points into the other part), on along the way from
/// `from` through `c` to the first point outside (the way crosses both surfaces outward there).
fn beyond(c: &ClosestPoint, from: [f32; 3], thickness: f32, inside: &impl Fn([f32; 3]) -> bool) -> [f32; 3] {
    let along_normal = [0, 1, 2].map(|k| c.point[k] + thickness * c.normal[k]);
    if !inside(along_normal) {
        return along_normal;
    }
    let d = sub(c.point, from);
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if !(n > 0.0) {
        return along_normal;
    }
    // A triangle straddling the seam is free by its centroid, so `c` itself may lie a little
    // inside: go on, doubling the step, to the first point outside.
    let mut step = thickness.max(1e-6 * n);
    for _ in 0..EXIT_DOUBLINGS {
        let p = [0, 1, 2].map(|k| c.point[k] + step * d[k] / n);
        if !inside(p) {
            return p;
        }
        step *= 2.0;
    }
    along_normal
}

/// Doublings of the step past the nearest free skin in search of the outside.
const EXIT_DOUBLINGS: usize = 24;

/// Treats the strands rooted on buried skin (`buried.strands`) in the swept hair `out`
/// (#P by 3, m; `offsets` #S + 1; its segment lengths are the rest lengths, which it keeps):
/// `free` the signed distance of the body's free triangles, `winding` the whole deformed
/// body's, `thickness` m. Returns the particles of those strands still inside the body
/// (winding number > ½) afterwards. Parallel over strands.
pub fn treat_buried_strands(
    offsets: &[u32],
    buried: &BuriedSkin,
    free: &BodyDistance,
    winding: &FastWinding,
    thickness: f32,
    out: &mut [[f32; 3]],
) -> usize {
    let strands: Vec<usize> = (0..offsets.len() - 1).filter(|&s| buried.strands[s]).collect();
    // Each buried strand rewritten into its own buffer, then copied back (few strands).
    let treated: Vec<(usize, Vec<[f32; 3]>, usize)> = strands
        .par_iter()
        .map(|&s| {
            let (a, b) = (offsets[s] as usize, offsets[s + 1] as usize);
            let swept = &out[a..b];
            let mut y = swept.to_vec();
            let inside = |p: [f32; 3]| winding.winding_number(p) > 0.5;
            let exit = free.closest(swept[0], f32::INFINITY).map(|c| beyond(&c, swept[0], thickness, &inside));
            let mut escaping = exit.is_some();
            let mut left_inside = 0;
            for k in 1..b - a {
                let l = {
                    let d = sub(swept[k], swept[k - 1]);
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                };
                let prev = y[k - 1];
                let fallback = sub(swept[k], swept[k - 1]);
                let mut p = match exit {
                    Some(e) if escaping => toward(prev, e, l, fallback),
                    _ => toward(prev, swept[k], l, fallback),
                };
                if escaping && !inside(p) {
                    escaping = false;
                }
                if !escaping && inside(p) && k >= 2 {
                    // Out of the fold: go on straight the way out rather than back in.
                    let way = sub(prev, y[k - 2]);
                    let straight = toward(prev, [prev[0] + way[0], prev[1] + way[1], prev[2] + way[2]], l, fallback);
                    if !inside(straight) {
                        p = straight;
                    }
                }
                if !escaping {
                    for _ in 0..PUSHES {
                        if !inside(p) {
                            break;
                        }
                        let Some(c) = free.closest(p, f32::INFINITY) else { break };
                        p = toward(prev, beyond(&c, p, thickness, &inside), l, fallback);
                    }
                }
                left_inside += inside(p) as usize;
                y[k] = p;
            }
            (a, y, left_inside)
        })
        .collect();
    let mut total = 0;
    for (a, y, n) in treated {
        out[a..a + y.len()].copy_from_slice(&y);
        total += n;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::fast_winding::tests::overlapping_spheres;

    #[test]
    fn strands_rooted_on_buried_skin_leave_the_body_at_their_rest_lengths() {
        // Two unit spheres overlapping by 0.2 along x: the skin of each inside the other is
        // buried, its way out the seam where they meet, at most about 0.45 m away.
        let (v, t) = overlapping_spheres(0.9);
        let left_triangles = t.len() / 2;
        let winding = FastWinding::new(&v, &t);
        let distance = BodyDistance::new(&v, &t);
        // Strands straight out of the centroid of every triangle of the left sphere, 40 × 2 cm.
        let mut roots = Vec::new();
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        for (k, tri) in t.iter().enumerate().take(left_triangles) {
            let c: [f32; 3] = std::array::from_fn(|j| tri.iter().map(|&i| v[i as usize][j]).sum::<f32>() / 3.0);
            let d = [c[0] + 0.9, c[1], c[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for i in 0..40 {
                let h = 0.02 * i as f32 / r;
                pts.push([c[0] + h * d[0], c[1] + h * d[1], c[2] + h * d[2]]);
            }
            roots.push(k as u32);
            off.push(pts.len() as u32);
        }
        let buried = BuriedSkin::new(&winding, &distance, &roots);
        assert!(buried.root_count() > 10);
        let free = BodyDistance::new(&v, &buried.free_triangles(&t));
        let before: usize = (0..roots.len())
            .filter(|&s| buried.strands[s])
            .map(|s| (off[s] as usize + 1..off[s + 1] as usize).filter(|&i| winding.winding_number(pts[i]) > 0.5).count())
            .sum();
        assert!(before > 100, "the buried strands start inside ({before})");
        let mut out = pts.clone();
        let left = treat_buried_strands(&off, &buried, &free, &winding, 1e-3, &mut out);
        let inside: usize = (0..roots.len())
            .filter(|&s| buried.strands[s])
            .map(|s| (off[s] as usize + 1..off[s + 1] as usize).filter(|&i| winding.winding_number(out[i]) > 0.5).count())
            .sum();
        assert_eq!(left, inside, "the count is of what is left inside");
        // 78 cm of hair, the way out at most about 0.45 m through the fold: the treatment leaves
        // fewer inside than the sweep did, and the count says how many (not all get out: after
        // the seam a strand that follows its swept shape back into the other sphere may stay).
        eprintln!("buried-strand particles inside: {before} before, {left} after");
        assert!(left < before / 3, "{left} of {before} left inside");
        for s in 0..roots.len() {
            let (a, b) = (off[s] as usize, off[s + 1] as usize);
            assert_eq!(out[a], pts[a], "roots stay");
            for i in a + 1..b {
                let l = sub(out[i], out[i - 1]);
                let l = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
                assert!((l - 0.02).abs() < 1e-6, "strand {s} segment {i}: {l}");
            }
            if !buried.strands[s] {
                assert_eq!(&out[a..b], &pts[a..b], "free strands are not touched");
            }
        }
    }
}
