//! The kinematic hair step: reconstruction, length preservation and pushout, per strand.
//!
//! Each strand is swept root to tip. A particle is first reconstructed from its embedding
//! in the deformed KDSM, then put back at its rest distance from the previous (already
//! final) particle, `y_i = y_{i−1} + l_i · (x_i − y_{i−1}) / |x_i − y_{i−1}|`, then, if it is
//! closer than the hair thickness to the body (or inside), pushed out along the body's
//! distance gradient and projected back onto the sphere of radius `l_i` around `y_{i−1}`.
//! Because the sphere projection comes last, every segment keeps its rest length exactly,
//! and because the previous particle is already outside, the pushed particle can always
//! reach the outside on that sphere where the surface allows it.
use rayon::prelude::*;

use super::embedding::TetCorners;
use crate::geometry::body_distance::{BodyDistance, ClosestPoint, NearAnswer};
use crate::geometry::fast_winding::FastWinding;
use super::kdsm_distance::KdsmDistance;

/// Options of the kinematic step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinematicParams {
    /// Distance to keep between hair particles and the body surface, m.
    pub thickness: f32,
    /// Pushout iterations per particle (each a push plus a sphere projection).
    pub pushout_iterations: usize,
}

impl Default for KinematicParams {
    fn default() -> Self {
        KinematicParams { thickness: 1e-3, pushout_iterations: 8 }
    }
}

/// The static data of embedded strands.
#[derive(Clone, Copy, Debug)]
pub struct EmbeddedStrands<'a> {
    /// CSR offsets, #S + 1; strand s is particles `offsets[s]..offsets[s+1]`, root first.
    pub strand_offsets: &'a [u32],
    /// Rest length of the segment ending at each particle, m, #P (ignored at roots).
    pub rest_lengths: &'a [f32],
    /// Embedding tet of each particle, #P.
    pub tet: &'a [u32],
    /// Embedding weights of each particle, #P by 3.
    pub bary: &'a [[f32; 3]],
}

/// The body a frame's hair is pushed out of.
#[derive(Clone, Copy)]
pub struct PushoutBody<'a> {
    /// Signed distance of the deformed body; its near grid (`build_near_grid`, margin at
    /// least the thickness) answers most particles, the BVH the rest.
    pub distance: &'a BodyDistance,
    /// The body triangle each strand is rooted on (#S), the hint of its first closest-point
    /// query (None: unhinted).
    pub root_triangles: Option<&'a [u32]>,
    /// Strands rooted on buried skin (#S; `hair::folds`): swept like the others, but left out
    /// of `max_penetration`, which then covers every other particle (the fold pass treats
    /// and counts them). None: no strand is.
    pub buried_strands: Option<&'a [bool]>,
    /// Where the body folds into itself, the side by the winding number (None: the body has
    /// no fold this frame, and the pseudonormal's side is the winding number's).
    pub folds: Option<FoldSide<'a>>,
}

/// The inside of a body that folds into itself (docs/design.md §3.5): a point is inside when
/// the generalized winding number of the whole deformed body there exceeds ½, and its
/// distance is to the free skin (the body less its buried triangles), the surface of what is
/// inside. Away from folds that is the pseudonormal-signed distance to the body, so only a
/// point whose closest triangle is near a fold asks for it: the near grid answers the rest.
#[derive(Clone, Copy)]
pub struct FoldSide<'a> {
    /// Whether each body triangle (#T) is near a fold (`BuriedSkin::near_fold`).
    pub near_fold: &'a [bool],
    /// Winding numbers of the whole deformed body.
    pub winding: &'a FastWinding,
    /// Distance to the free skin.
    pub free: &'a BodyDistance,
}

impl FoldSide<'_> {
    /// `c`, the body's closest point to `p`, unless its triangle is near a fold: then the
    /// closest point of the free skin, on the side the winding number says, its normal the
    /// way out (the triangle stays the body's, a hint for the next query).
    #[inline]
    fn side(&self, p: [f32; 3], c: ClosestPoint) -> ClosestPoint {
        if !self.near_fold[c.triangle as usize] {
            return c;
        }
        let Some(f) = self.free.closest(p, f32::INFINITY) else { return c };
        let inside = self.winding.winding_number(p) > 0.5;
        let d = f.signed_distance.abs();
        // The free skin's own sign is its pseudonormal's: flip the normal where it disagrees.
        let normal = if (f.signed_distance < 0.0) == inside { f.normal } else { f.normal.map(|x| -x) };
        ClosestPoint { signed_distance: if inside { -d } else { d }, normal, triangle: c.triangle, ..f }
    }
}

impl PushoutBody<'_> {
    /// The closest point of the body to `p` (m), starting from triangle `hint`, its side by
    /// the winding number near folds ([`FoldSide`]).
    #[inline]
    fn closest(&self, p: [f32; 3], hint: Option<u32>) -> Option<ClosestPoint> {
        let c = self.distance.closest_near(p, f32::INFINITY, hint)?;
        Some(self.folded(p, c))
    }

    /// `c` (the body's closest point to `p`) on the side the winding number says near folds.
    #[inline]
    fn folded(&self, p: [f32; 3], c: ClosestPoint) -> ClosestPoint {
        match &self.folds {
            Some(f) => f.side(p, c),
            None => c,
        }
    }
}

/// How pushout sees the body.
#[derive(Clone, Copy)]
pub enum Pushout<'a> {
    /// The exact deformed body mesh: nothing is left inside it (the high-fidelity option).
    Exact(PushoutBody<'a>),
    /// The body's distance carried by the KDSM, linear in each particle's embedding tet (the
    /// paper's pushout: fast, as accurate as the KDSM near the skin).
    Kdsm(&'a KdsmDistance),
}

/// What the step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KinematicReport {
    /// Largest |segment length − rest length| / rest length over the output.
    pub max_length_error: f64,
    /// Deepest particle below the body surface after the step, m (0 when none is inside), by
    /// the distance pushout used (the KDSM's in `Pushout::Kdsm`).
    pub max_penetration: f64,
    /// Particles moved by pushout.
    pub pushed: usize,
    /// Particles the exact pushout could not get out of the body: no point of the sphere of
    /// their segment length around the previous particle is outside (`max_penetration`
    /// includes them).
    pub stuck: usize,
}

/// Strands per parallel work item.
const STRANDS_PER_BLOCK: usize = 256;

/// Runs the kinematic step for every strand: `kdsm_vertices` #V by 3 (the deformed KDSM),
/// `tets` #T by 4, `roots` #S by 3 (each strand's root on the deformed body, m), `body` the
/// pushout body (None: no pushout). Writes `out` (#P by 3, m).
pub fn kinematic_step(
    kdsm_vertices: &[[f32; 3]],
    tets: &[[u32; 4]],
    strands: &EmbeddedStrands,
    roots: &[[f32; 3]],
    body: Option<Pushout>,
    params: &KinematicParams,
    out: &mut [[f32; 3]],
) -> KinematicReport {
    let corners = TetCorners::new(kdsm_vertices, tets);
    let target = |i: usize| {
        let t = strands.tet[i];
        (corners.point(t, strands.bary[i]), strands.rest_lengths[i], t)
    };
    kinematic_sweep(strands.strand_offsets, roots, body, params, &target, out)
}

/// The length-preservation and pushout sweep of [`kinematic_step`] on any per-particle
/// target: `target(i)` gives particle i's target position (m), the rest length of the
/// segment ending at it (m; ignored at roots) and its KDSM tet (for `Pushout::Kdsm`).
/// `strand_offsets` #S + 1 CSR offsets, `roots` #S by 3 (m), `out` #P by 3 (m). Parallel over
/// blocks of strands, deterministic.
pub fn kinematic_sweep<F>(
    strand_offsets: &[u32],
    roots: &[[f32; 3]],
    body: Option<Pushout>,
    params: &KinematicParams,
    target: &F,
    out: &mut [[f32; 3]],
) -> KinematicReport
where
    F: Fn(usize) -> ([f32; 3], f32, u32) + Sync,
{
    let offsets = strand_offsets;
    let strand_count = offsets.len().saturating_sub(1);
    assert_eq!(roots.len(), strand_count, "one root per strand");
    if let Some(Pushout::Exact(PushoutBody { buried_strands: Some(m), .. })) = body {
        assert_eq!(m.len(), strand_count, "one buried flag per strand");
    }
    assert_eq!(out.len(), *offsets.last().unwrap_or(&0) as usize, "one output per particle");
    // Split the output into disjoint blocks of whole strands so blocks run in parallel.
    let mut blocks: Vec<(usize, &mut [[f32; 3]])> = Vec::with_capacity(strand_count / STRANDS_PER_BLOCK + 1);
    let mut rest = out;
    let mut s0 = 0;
    while s0 < strand_count {
        let s1 = (s0 + STRANDS_PER_BLOCK).min(strand_count);
        let len = (offsets[s1] - offsets[s0]) as usize;
        let (head, tail) = rest.split_at_mut(len);
        blocks.push((s0, head));
        rest = tail;
        s0 = s1;
    }
    blocks
        .into_par_iter()
        .map(|(s0, block)| {
            let s1 = (s0 + STRANDS_PER_BLOCK).min(strand_count);
            let base = offsets[s0] as usize;
            let mut report = KinematicReport::default();
            for s in s0..s1 {
                let (a, b) = (offsets[s] as usize, offsets[s + 1] as usize);
                let hint = match body {
                    Some(Pushout::Exact(PushoutBody { root_triangles: Some(t), .. })) => t.get(s).copied(),
                    _ => None,
                };
                let buried = match body {
                    Some(Pushout::Exact(PushoutBody { buried_strands: Some(m), .. })) => m[s],
                    _ => false,
                };
                if buried {
                    // Rooted inside the body: swept against the skin alone (the fold pass leads
                    // them out), not searched for a way out of every fold.
                    let plain = match body {
                        Some(Pushout::Exact(b)) => Some(Pushout::Exact(PushoutBody { folds: None, ..b })),
                        other => other,
                    };
                    let mut own = KinematicReport::default();
                    sweep_strand(target, roots[s], hint, a, b, &mut block[a - base..b - base], plain, params, &mut own);
                    report.pushed += own.pushed;
                    report.stuck += own.stuck;
                    report.max_length_error = report.max_length_error.max(own.max_length_error);
                } else {
                    sweep_strand(target, roots[s], hint, a, b, &mut block[a - base..b - base], body, params, &mut report);
                }
            }
            report
        })
        .reduce(KinematicReport::default, |x, y| KinematicReport {
            max_length_error: x.max_length_error.max(y.max_length_error),
            max_penetration: x.max_penetration.max(y.max_penetration),
            pushed: x.pushed + y.pushed,
            stuck: x.stuck + y.stuck,
        })
}

#[inline]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn norm(a: [f32; 3]) -> f32 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// `prev + l · dir/|dir|`; keeps `fallback`'s direction when `dir` is zero.
#[inline]
fn on_sphere(prev: [f32; 3], dir: [f32; 3], l: f32, fallback: [f32; 3]) -> [f32; 3] {
    let n = norm(dir);
    let (d, n) = if n > 1e-30 { (dir, n) } else { (fallback, norm(fallback).max(1e-30)) };
    let k = l / n;
    [prev[0] + k * d[0], prev[1] + k * d[1], prev[2] + k * d[2]]
}

/// The point of the sphere of radius `l` around `prev` nearest to `y` on the plane through
/// `y + push·n` normal to `n` (the body's offset surface, locally flat); the top of the
/// sphere along `n` when the plane is out of reach.
#[inline]
fn onto_offset_plane(prev: [f32; 3], l: f32, y: [f32; 3], n: [f32; 3], push: f32) -> [f32; 3] {
    let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let t = sub(y, prev);
    let h = dot(t, n) + push; // height of the plane above `prev` along n
    if h >= l {
        return [prev[0] + l * n[0], prev[1] + l * n[1], prev[2] + l * n[2]];
    }
    let tn = dot(t, n);
    let mut tan = [t[0] - tn * n[0], t[1] - tn * n[1], t[2] - tn * n[2]];
    if norm(tan) < 1e-12 * l.max(1e-30) {
        // Straight along the normal: any tangent will do; pick one deterministically.
        let a = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let an = dot(a, n);
        tan = [a[0] - an * n[0], a[1] - an * n[1], a[2] - an * n[2]];
    }
    let r = ((l * l - h * h).max(0.0)).sqrt() / norm(tan);
    let p = [prev[0] + h * n[0] + r * tan[0], prev[1] + h * n[1] + r * tan[1], prev[2] + h * n[2] + r * tan[2]];
    // Exact length in f32 regardless of the rounding above.
    on_sphere(prev, sub(p, prev), l, n)
}

/// Directions of the sphere tried by [`nearest_outside_on_sphere`].
const SPHERE_SEARCH: usize = 256;

/// The point of the sphere of radius `l` around `prev` (outside the body) nearest to `y`
/// among `SPHERE_SEARCH` points spread evenly over it (a Fibonacci lattice) that are
/// outside the body, with its signed distance (m); None when none is. For the rare particle
/// the pushes leave inside a fold: every point is a full closest-point query.
fn nearest_outside_on_sphere(body: &PushoutBody, prev: [f32; 3], l: f32, y: [f32; 3]) -> Option<([f32; 3], f32)> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut best: Option<([f32; 3], f32, f32)> = None;
    for k in 0..SPHERE_SEARCH {
        let z = 1.0 - 2.0 * (k as f32 + 0.5) / SPHERE_SEARCH as f32;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let a = golden * k as f32;
        let p = on_sphere(prev, [r * a.cos(), r * a.sin(), z], l, [0.0, 1.0, 0.0]);
        let gap = norm(sub(p, y));
        if best.is_some_and(|(_, _, g)| gap >= g) {
            continue;
        }
        let sd = body.closest(p, None).map_or(f32::INFINITY, |c| c.signed_distance);
        if sd > 0.0 {
            best = Some((p, sd, gap));
        }
    }
    best.map(|(p, sd, _)| (p, sd))
}

/// Particles whose targets are computed ahead of the sweep, at most.
const TARGET_RUN: usize = 64;

#[allow(clippy::too_many_arguments)]
fn sweep_strand<F: Fn(usize) -> ([f32; 3], f32, u32)>(
    target: &F,
    root: [f32; 3],
    root_hint: Option<u32>,
    a: usize,
    b: usize,
    out: &mut [[f32; 3]],
    body: Option<Pushout>,
    params: &KinematicParams,
    report: &mut KinematicReport,
) {
    if a == b {
        return;
    }
    out[0] = root;
    // Carried in registers rather than read back from `out`.
    let mut prev = root;
    let mut last_dir = [0.0f32, 1.0, 0.0];
    // A lower bound of the previous particle's signed distance: particle i is within l_i of
    // it, so its distance is at least this minus l_i (the root sits on the skin).
    let mut prev_lower = 0.0f32;
    // An upper bound of it: y_i can be no farther out than this plus l_i, so when that is
    // short of the thickness (a root on the skin and a segment shorter than the thickness)
    // the pushes settle for 0.9999 of the reachable distance instead of iterating in vain.
    let mut prev_upper = 0.0f32;
    // The last closest triangle along this strand (first the root's): the next particle's is usually nearby.
    let mut hint = root_hint;
    let mut max_length_error = report.max_length_error as f32;
    // Distance within which the exact body's near grid lists every triangle, m.
    let margin = match body {
        Some(Pushout::Exact(b)) => b.distance.near_grid().map_or(0.0, |g| g.margin()),
        _ => 0.0,
    };
    // The targets of a run of particles first: they do not depend on the sweep, so their
    // gathers and arithmetic overlap instead of waiting behind each particle's square root.
    let mut targets = [([0.0f32; 3], 0.0f32, 0u32); TARGET_RUN];
    for c0 in (a + 1..b).step_by(TARGET_RUN) {
        let c1 = (c0 + TARGET_RUN).min(b);
        for (slot, i) in targets.iter_mut().zip(c0..c1) {
            *slot = target(i);
        }
        for i in c0..c1 {
            let k = i - a;
            let (x, l, tet) = targets[i - c0];
            let mut y = on_sphere(prev, sub(x, prev), l, last_dir);
            let goal = params.thickness.min(0.9999 * (prev_upper + l));
            if let Some(Pushout::Kdsm(field)) = body {
                let mut moved = false;
                let mut it = 0;
                let phi = loop {
                    let (phi, n) = field.sample(tet, y);
                    if phi >= goal * 0.999 || it == params.pushout_iterations || n == [0.0; 3] {
                        break phi;
                    }
                    y = onto_offset_plane(prev, l, y, n, params.thickness - phi);
                    moved = true;
                    it += 1;
                };
                report.pushed += moved as usize;
                report.max_penetration = report.max_penetration.max((-phi).max(0.0) as f64);
                prev_upper = phi;
            }
            if let Some(Pushout::Exact(body)) = body {
                let distance = body.distance;
                // The signed distance at the final y when a query already told it (a lower bound
                // where the near grid only proved it far enough out).
                let mut known = None;
                let mut upper = f32::INFINITY;
                let mut moved = false;
                // Every y tried lies on the sphere of radius l around prev: this bounds its
                // distance from below.
                let chained = prev_lower - l;
                // The outermost position tried, for a crease where the pushes do not converge.
                let mut best: Option<([f32; 3], f32)> = None;
                for it in 0..params.pushout_iterations {
                    if it == 0 && chained >= params.thickness {
                        known = Some(chained);
                        break;
                    }
                    let s = match distance.closest_in_grid(y, hint) {
                        // No triangle within the margin (≥ the thickness): far enough out, when
                        // the side is known or follows from the chained bound. An outside bound
                        // beyond the thickness also spares the next particles their queries.
                        Some(NearAnswer::Outside(at_least)) => {
                            known = Some(at_least);
                            break;
                        }
                        Some(NearAnswer::Clear) if chained > -margin => {
                            known = Some(margin);
                            break;
                        }
                        Some(NearAnswer::Closest(c)) => body.folded(y, c),
                        _ => match body.closest(y, hint) {
                            Some(c) => c,
                            None => break,
                        },
                    };
                    hint = Some(s.triangle);
                    if s.signed_distance >= goal * 0.999 {
                        known = Some(s.signed_distance);
                        upper = s.signed_distance;
                        break;
                    }
                    if best.is_none_or(|(_, sd)| s.signed_distance > sd) {
                        best = Some((y, s.signed_distance));
                    }
                    y = onto_offset_plane(prev, l, y, s.normal, params.thickness - s.signed_distance);
                    moved = true;
                }
                if moved {
                    report.pushed += 1;
                }
                let lower = match known {
                    Some(sd) => sd,
                    None => {
                        // The pushes ran out: keep the final y or the outermost one tried.
                        let last = body.closest(y, hint).map_or(f32::INFINITY, |c| c.signed_distance);
                        upper = last;
                        match best {
                            Some((b, sd)) if sd > last => {
                                y = b;
                                upper = sd;
                                sd
                            }
                            _ => last,
                        }
                    }
                };
                // Still inside (a fold of free skin the pushes along the distance gradient
                // cannot leave): the nearest outside point of the sphere, else counted stuck.
                let lower = if lower < 0.0 && params.pushout_iterations > 0 {
                    match nearest_outside_on_sphere(&body, prev, l, y) {
                        Some((p, sd)) => {
                            y = p;
                            upper = sd;
                            sd
                        }
                        None => {
                            report.stuck += 1;
                            lower
                        }
                    }
                } else {
                    lower
                };
                report.max_penetration = report.max_penetration.max((-lower).max(0.0) as f64);
                prev_lower = lower;
                prev_upper = upper;
            }
            let d = sub(y, prev);
            if l > 0.0 {
                // In f32 (the difference of two nearby f32 positions is exact, so this is the
                // stored segment's length to ~1e-7): squared lengths against the band the maximum
                // so far allows, a square root and a division only when it grows.
                let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let (lo, hi) = (l * (1.0 - max_length_error), l * (1.0 + max_length_error));
                if len2 < lo * lo || len2 > hi * hi {
                    max_length_error = max_length_error.max((len2.sqrt() - l).abs() / l);
                }
                last_dir = d;
            }
            out[k] = y;
            prev = y;
        }
    }
    report.max_length_error = report.max_length_error.max(max_length_error as f64);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hair::embedding::embed;
    use crate::hair::exact_body::ExactBody;

    /// A box of 5 tets around [-2, 2]³.
    fn big_box() -> (Vec<[f32; 3]>, Vec<[u32; 4]>) {
        let v = (0..8).map(|i| [4.0 * (i & 1) as f32 - 2.0, 4.0 * ((i >> 1) & 1) as f32 - 2.0, 4.0 * ((i >> 2) & 1) as f32 - 2.0]).collect();
        (v, vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]])
    }

    /// The unit sphere's own signed distance, m: the oracle the pushout is judged by (not the
    /// `BodyDistance` it pushes against).
    fn unit_sphere_sdf(p: [f32; 3]) -> f64 {
        let p = p.map(f64::from);
        (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 1.0
    }

    /// How far inside the unit sphere a mesh with vertices on it reaches at most, m: the mesh is
    /// the convex hull of its vertices, inscribed in the sphere, so every face lies at least
    /// `n · a` from the centre and the analytic distance is at most `1 − min n · a` below the
    /// mesh's. Computed from the vertices alone, in f64.
    fn inscribed_gap(v: &[[f32; 3]], t: &[[u32; 3]]) -> f64 {
        let d = |i: u32| v[i as usize].map(f64::from);
        crate::test_util::worst(t.iter().map(|f| {
            let (a, b, c) = (d(f[0]), d(f[1]), d(f[2]));
            let (e1, e2) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
            let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            1.0 - (n[0] * a[0] + n[1] * a[1] + n[2] * a[2]).abs() / len
        }))
    }

    fn strands_through_sphere() -> (Vec<[f32; 3]>, Vec<u32>) {
        // Strands rooted on a unit sphere, pointing through it (the worst case for pushout).
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        for s in 0..40 {
            let th = 0.3 + 2.5 * (s as f32 / 40.0);
            let ph = s as f32 * 2.4;
            let n = [th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()];
            for i in 0..10 {
                let r = 1.0 - 0.08 * i as f32; // inward
                pts.push([n[0] * r + 0.02 * i as f32, n[1] * r, n[2] * r]);
            }
            off.push(pts.len() as u32);
        }
        (pts, off)
    }

    #[test]
    fn lengths_hold_and_nothing_is_left_inside() {
        let (v, t) = big_box();
        let (pts, off) = strands_through_sphere();
        let e = embed(&v, &t, &pts);
        let mut rest = vec![0f32; pts.len()];
        for s in 0..off.len() - 1 {
            for i in off[s] as usize + 1..off[s + 1] as usize {
                rest[i] = norm(sub(pts[i], pts[i - 1]));
            }
        }
        let roots: Vec<[f32; 3]> = (0..off.len() - 1).map(|s| pts[off[s] as usize]).collect();
        let (sv, st) = crate::geometry::sdf::sphere_mesh(1.0, 4);
        let sphere = ExactBody::new(&sv, &st, 0.01, pts.len());
        let strands = EmbeddedStrands { strand_offsets: &off, rest_lengths: &rest, tet: &e.tet, bary: &e.bary };
        let mut out = vec![[0.0; 3]; pts.len()];
        let params = KinematicParams { thickness: 0.01, pushout_iterations: 8 };
        let r = kinematic_step(&v, &t, &strands, &roots, Some(sphere.pushout(None)), &params, &mut out);
        // Lengths, measured here in f64: the step writes each particle on the f32 sphere of
        // radius l around the previous one, so a segment is off by a few ulps of the ~1 m
        // coordinates (6e-8 m each) over a 0.08 m segment: ~4 ulps / 0.08 = 3e-6 relative.
        let mut worst = 0.0f64;
        for s in 0..off.len() - 1 {
            for i in off[s] as usize + 1..off[s + 1] as usize {
                let d: [f64; 3] = std::array::from_fn(|k| out[i][k] as f64 - out[i - 1][k] as f64);
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                worst = worst.max((len - rest[i] as f64).abs() / rest[i] as f64);
            }
        }
        assert!(worst < 3e-6 && r.max_length_error < 3e-6, "length error {worst}, {r:?}");
        assert!(r.pushed > 0);
        // Judged by the sphere itself: the pushout keeps 0.999 of the thickness from the mesh,
        // which lies at most `gap` inside the sphere (3.9 mm at 4 levels), less 1e-6 m for f32.
        let gap = inscribed_gap(&sv, &st);
        assert!(gap > 0.0 && gap < 5e-3, "gap {gap}");
        let want = 0.999 * 0.01 - gap - 1e-6;
        for (i, p) in out.iter().enumerate() {
            if off.contains(&(i as u32)) {
                continue;
            }
            let d = unit_sphere_sdf(*p);
            assert!(d >= want, "particle {i} at {d} from the sphere, want {want}");
        }
        assert!(r.max_penetration < 1e-6);
    }

    /// A closed L-shaped prism (outward triangles): the cross-section [0,2]×[0,1] ∪ [0,1]×[0,2]
    /// extruded over z ∈ [0, 2], with a concave edge along (1, 1, z).
    fn l_prism() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let ring = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0f32]];
        let mut v: Vec<[f32; 3]> = ring.iter().map(|p| [p[0], p[1], 0.0]).collect();
        v.extend(ring.iter().map(|p| [p[0], p[1], 2.0]));
        let mut t = Vec::new();
        for k in 1..5u32 {
            t.push([0, k + 1, k]); // bottom, facing −z
            t.push([6, 6 + k, 6 + k + 1]); // top, facing +z
        }
        for a in 0..6u32 {
            let b = (a + 1) % 6;
            t.push([a, b, b + 6]);
            t.push([a, b + 6, a + 6]);
        }
        (v, t)
    }

    /// The L-prism's signed distance, m: the smaller of its two boxes' (exact outside the union,
    /// and of the right sign inside it) — the oracle, not the mesh's `BodyDistance`.
    fn l_prism_sdf(p: [f32; 3]) -> f64 {
        let p = p.map(f64::from);
        let cuboid = |lo: [f64; 3], hi: [f64; 3]| {
            let q: [f64; 3] = std::array::from_fn(|k| (p[k] - 0.5 * (lo[k] + hi[k])).abs() - 0.5 * (hi[k] - lo[k]));
            let out = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
            out + q[0].max(q[1]).max(q[2]).min(0.0)
        };
        cuboid([0.0; 3], [2.0, 1.0, 2.0]).min(cuboid([0.0; 3], [1.0, 2.0, 2.0]))
    }

    #[test]
    fn the_l_prism_oracle_is_the_prism() {
        // Spot values of the oracle itself: inside the notch's corner, in the solid, beyond an edge.
        assert!((l_prism_sdf([1.5, 1.5, 1.0]) - 0.5).abs() < 1e-12);
        assert!((l_prism_sdf([0.5, 0.5, 1.0]) + 0.5).abs() < 1e-12);
        assert!((l_prism_sdf([3.0, 0.5, 3.0]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((l_prism_sdf([1.2, 1.1, 1.0]) - 0.1).abs() < 1e-7);
    }

    #[test]
    fn nothing_is_left_inside_a_concave_crease() {
        // Strands rooted on the notch's floor next to its inner edge, pointing into the wall: the
        // pushes off one face meet the other. From 2 iterations on, none is left inside (with
        // 1, a particle ends 6 mm inside the wall). Pushes that started off the root's triangle
        // rather than the closest once left 1.4 mm inside here at 2 iterations.
        let (v, t) = big_box();
        let (bv, bt) = l_prism();
        let body = ExactBody::new(&bv, &bt, 0.01, 600);
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        let mut root_triangles = Vec::new();
        for s in 0..60 {
            let (x, z) = (1.004 + 0.003 * (s % 10) as f32, 0.3 + 0.025 * s as f32);
            let dir = [-1.0, 0.05 + 0.1 * (s % 4) as f32, 0.2 * ((s % 3) as f32 - 1.0)];
            let n = norm(dir);
            for i in 0..10 {
                let h = 0.012 * i as f32;
                pts.push([x + h * dir[0] / n, 1.0 + h * dir[1] / n, z + h * dir[2] / n]);
            }
            off.push(pts.len() as u32);
            root_triangles.push(body.distance.closest(pts[off[s] as usize], f32::INFINITY).unwrap().triangle);
        }
        let e = embed(&v, &t, &pts);
        let rest: Vec<f32> = (0..pts.len()).map(|i| if off.contains(&(i as u32)) { 0.0 } else { norm(sub(pts[i], pts[i - 1])) }).collect();
        let roots: Vec<[f32; 3]> = (0..off.len() - 1).map(|s| pts[off[s] as usize]).collect();
        let strands = EmbeddedStrands { strand_offsets: &off, rest_lengths: &rest, tet: &e.tet, bary: &e.bary };
        for iterations in [2, 3, 4, 8] {
            let params = KinematicParams { thickness: 0.01, pushout_iterations: iterations };
            let mut out = vec![[0.0; 3]; pts.len()];
            let r = kinematic_step(&v, &t, &strands, &roots, Some(body.pushout(Some(&root_triangles))), &params, &mut out);
            assert!(r.max_length_error < 1e-5, "{iterations} iterations: {r:?}");
            assert!(r.pushed > 100, "{iterations} iterations: {r:?}");
            // Judged by the prism itself (f64): the mesh is the prism exactly, so only f32
            // rounding of ~1 m coordinates (6e-8 m) separates the two; 1e-6 m is ~16 ulps.
            let deepest = out.iter().map(|p| l_prism_sdf(*p)).fold(f64::INFINITY, |m, d| if d.is_nan() { f64::NAN } else { m.min(d) });
            assert!(deepest >= -1e-6 && r.max_penetration < 1e-6, "{iterations} iterations: deepest {deepest}, {r:?}");
        }
    }

    #[test]
    fn without_body_a_rest_pose_returns_the_input() {
        let (v, t) = big_box();
        let (pts, off) = strands_through_sphere();
        let e = embed(&v, &t, &pts);
        let rest: Vec<f32> = (0..pts.len()).map(|i| if i == 0 { 0.0 } else { norm(sub(pts[i], pts[i - 1])) }).collect();
        let roots: Vec<[f32; 3]> = (0..off.len() - 1).map(|s| pts[off[s] as usize]).collect();
        let strands = EmbeddedStrands { strand_offsets: &off, rest_lengths: &rest, tet: &e.tet, bary: &e.bary };
        let mut out = vec![[0.0; 3]; pts.len()];
        let r = kinematic_step(&v, &t, &strands, &roots, None, &KinematicParams::default(), &mut out);
        for (a, b) in out.iter().zip(&pts) {
            assert!(norm(sub(*a, *b)) < 1e-5);
        }
        assert!(r.max_length_error < 1e-5);
    }

    /// Fur on a unit sphere mesh: `count` strands of 12 segments of `seg` m leaning by `lean`
    /// from the normal, plus the strands that point through the sphere.
    fn fur_on_sphere(count: usize, seg: f32, lean: f32) -> (Vec<[f32; 3]>, Vec<u32>, Vec<f32>) {
        let (mut pts, mut off) = strands_through_sphere();
        for s in 0..count {
            let th = 0.2 + 2.7 * (s as f32 + 0.5) / count as f32;
            let ph = s as f32 * 2.399_963;
            let n = [th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()];
            let t = [-ph.sin(), 0.0, ph.cos()];
            let dir = std::array::from_fn::<f32, 3, _>(|k| lean.cos() * n[k] + lean.sin() * t[k]);
            for i in 0..13 {
                let h = seg * i as f32;
                pts.push(std::array::from_fn(|k| n[k] + h * dir[k]));
            }
            off.push(pts.len() as u32);
        }
        let mut rest = vec![0f32; pts.len()];
        for s in 0..off.len() - 1 {
            for i in off[s] as usize + 1..off[s + 1] as usize {
                rest[i] = norm(sub(pts[i], pts[i - 1]));
            }
        }
        (pts, off, rest)
    }

    #[test]
    fn fur_clears_the_thickness_or_stands_a_full_segment_out() {
        let (v, t) = big_box();
        let (sv, st) = crate::geometry::sdf::sphere_mesh(1.0, 5);
        for (seg, lean, thickness) in [(0.02f32, 1.3f32, 0.01f32), (0.004, 0.2, 0.01), (0.01, 1.5, 0.012)] {
            let (pts, off, rest) = fur_on_sphere(400, seg, lean);
            let e = embed(&v, &t, &pts);
            let roots: Vec<[f32; 3]> = (0..off.len() - 1).map(|s| pts[off[s] as usize]).collect();
            let strands = EmbeddedStrands { strand_offsets: &off, rest_lengths: &rest, tet: &e.tet, bary: &e.bary };
            let params = KinematicParams { thickness, pushout_iterations: 8 };
            let mut out = vec![[0.0; 3]; pts.len()];
            let exact = ExactBody::new(&sv, &st, thickness, pts.len());
            let gap = inscribed_gap(&sv, &st);
            let a = kinematic_step(&v, &t, &strands, &roots, Some(exact.pushout(None)), &params, &mut out);
            // f32 positions near 1 m: a few ulps of a 4 mm segment.
            assert!(a.max_length_error < 1e-4 && a.max_penetration < 1e-6, "{a:?}");
            for s in 0..off.len() - 1 {
                let (i0, i1) = (off[s] as usize, off[s + 1] as usize);
                let mut prev = 0.0;
                for i in i0 + 1..i1 {
                    // Every particle clears the thickness, or, where the strand so far is too
                    // short for that, stands (almost) a full segment farther out than the last.
                    // Judged by the sphere: the mesh lies up to `gap` inside it, so the
                    // sphere's distance is at most `gap` below the mesh's (the reach, taken
                    // from the sphere's distance of the previous particle, only shrinks).
                    let reach = (thickness as f64).min(prev + rest[i] as f64);
                    let d = unit_sphere_sdf(out[i]);
                    assert!(d >= 0.998 * reach - gap, "strand {s} particle {}: {d} < {reach} - {gap}", i - i0);
                    prev = d.max(0.0);
                }
            }
        }
    }
}
