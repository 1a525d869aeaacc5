//! Signed distance to a closed, welded, outward-oriented triangle mesh (the body).
//!
//! A bounding-volume hierarchy over the triangles answers closest-point queries; the sign
//! comes from angle-weighted pseudonormals of the feature (face, edge or vertex) the
//! closest point lies on (Bærentzen & Aanæs 2005), which is exact for closed manifold
//! meshes. Positions are stored in f32; the triangle closest-point math runs in f64.
use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::self_intersection::triangles_cross;

mod near_grid;
pub use near_grid::{NearAnswer, NearGrid};

/// The closest point on the body to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// Closest point on the surface, metres.
    pub point: [f32; 3],
    /// Distance to `point`, metres, negative inside the body.
    pub signed_distance: f32,
    /// Unit outward direction in which the signed distance increases: ±(p − point)/|p − point|
    /// off the surface, the angle-weighted pseudonormal on it.
    pub normal: [f32; 3],
    /// Index of the triangle holding `point` (into the `triangles` given to `new`).
    pub triangle: u32,
    /// Barycentric coordinates of `point` with respect to that triangle's three vertices.
    pub bary: [f32; 3],
}

/// BVH node; 32 bytes. Leaves hold `count > 0` triangles starting at slot `index`;
/// inner nodes (`count == 0`) have their left child at the next node and the right at `index`.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: [f32; 3],
    index: u32,
    max: [f32; 3],
    count: u32,
}

const LEAF_SIZE: usize = 4;

/// Where on a triangle the closest point lies; edge k joins corners k and (k+1) % 3.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Face,
    Edge(u8),
    Vertex(u8),
}

/// Signed-distance structure of a body mesh: BVH over its triangles plus face, edge and
/// vertex pseudonormals. Build once per topology, `update_vertices` every frame.
#[derive(Clone, Debug)]
pub struct BodyDistance {
    triangles: Vec<[u32; 3]>,
    nodes: Vec<Node>,
    /// Triangle corner positions in BVH leaf order (cache-friendly traversal), #T by 3 by 3.
    slot_positions: Vec<[[f32; 3]; 3]>,
    /// Original triangle index of each leaf slot, #T.
    slot_triangle: Vec<u32>,
    /// Leaf slot of each original triangle, #T (inverse of `slot_triangle`).
    triangle_slot: Vec<u32>,
    /// Edge index of each triangle's three edges, #T by 3.
    triangle_edges: Vec<[u32; 3]>,
    edge_count: usize,
    face_normals: Vec<DVec3>,
    edge_normals: Vec<DVec3>,
    vertex_normals: Vec<DVec3>,
    /// Below this distance (metres) a query point counts as on the surface.
    surface_epsilon: f64,
    /// The near grid of the current pose, when built (`build_near_grid`).
    near: Option<NearGrid>,
}

fn dv(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

fn fv(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Closest point on segment (a, b) as (parameter t in [0, 1], point); zero length gives a.
fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> (f64, DVec3) {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (t, a + ab * t)
}

/// Closest point on triangle (a, b, c) to p: (point, barycentric weights, feature).
/// Voronoi-region classification (as in Ericson, Real-Time Collision Detection);
/// zero-area triangles fall back to their three edges so that nothing divides by zero.
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, [f64; 3], Feature) {
    let ab = b - a;
    let ac = c - a;
    let n2 = ab.cross(ac).length_squared();
    let scale2 = ab.length_squared().max(ac.length_squared()).max((c - b).length_squared());
    if !(n2 > 1e-24 * scale2 * scale2) {
        let corners = [a, b, c];
        let mut best = (f64::INFINITY, a, [1.0, 0.0, 0.0], Feature::Vertex(0));
        for k in 0..3 {
            let (t, q) = closest_on_segment(p, corners[k], corners[(k + 1) % 3]);
            let d2 = (p - q).length_squared();
            if d2 < best.0 {
                let mut w = [0.0; 3];
                w[k] = 1.0 - t;
                w[(k + 1) % 3] += t;
                let f = if t == 0.0 {
                    Feature::Vertex(k as u8)
                } else if t == 1.0 {
                    Feature::Vertex(((k + 1) % 3) as u8)
                } else {
                    Feature::Edge(k as u8)
                };
                best = (d2, q, w, f);
            }
        }
        return (best.1, best.2, best.3);
    }
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0], Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0], Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0], Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0], Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w], Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w], Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w], Feature::Face)
}

/// Squared distance from p to an axis-aligned box.
#[inline]
fn box_distance2(p: [f32; 3], n: &Node) -> f32 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let d = (n.min[k] - p[k]).max(p[k] - n.max[k]).max(0.0);
        d2 += d * d;
    }
    d2
}

/// Squared distance from `p` to segment (a, b), f32; a zero-length segment is its point.
#[inline]
fn segment_distance2(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * t)).length_squared()
}

/// Squared distance from `p` to the triangle in leaf slot `t`, f32, by the same Voronoi
/// regions as `closest_on_triangle`; zero-area triangles use their edges.
#[inline]
fn slot_distance2(p: Vec3, t: &[[f32; 3]; 3]) -> f32 {
    let (a, b, c) = (Vec3::from_array(t[0]), Vec3::from_array(t[1]), Vec3::from_array(t[2]));
    let ab = b - a;
    let ac = c - a;
    let n2 = ab.cross(ac).length_squared();
    let scale2 = ab.length_squared().max(ac.length_squared()).max((c - b).length_squared());
    if !(n2 > 1e-12 * scale2 * scale2) {
        return segment_distance2(p, a, b).min(segment_distance2(p, b, c)).min(segment_distance2(p, c, a));
    }
    regular_distance2(p, a, b, c)
}

/// `slot_distance2` of a triangle known not to be degenerate (past its zero-area test).
#[inline]
fn regular_distance2(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length_squared();
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (ap - ab * (d1 / (d1 - d3))).length_squared();
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (ap - ac * (d2 / (d2 - d6))).length_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (bp - (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))).length_squared();
    }
    let denom = 1.0 / (va + vb + vc);
    (ap - ab * (vb * denom) - ac * (vc * denom)).length_squared()
}

fn triangle_box(t: &[[f32; 3]; 3]) -> ([f32; 3], [f32; 3]) {
    let mut lo = t[0];
    let mut hi = t[0];
    for c in &t[1..] {
        for k in 0..3 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    (lo, hi)
}

fn union(a: ([f32; 3], [f32; 3]), b: ([f32; 3], [f32; 3])) -> ([f32; 3], [f32; 3]) {
    (
        [a.0[0].min(b.0[0]), a.0[1].min(b.0[1]), a.0[2].min(b.0[2])],
        [a.1[0].max(b.1[0]), a.1[1].max(b.1[1]), a.1[2].max(b.1[2])],
    )
}

const EMPTY_BOX: ([f32; 3], [f32; 3]) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);

/// Nodes of the subtree over `n` triangles: one, or one above the two halves.
fn node_count(n: usize) -> usize {
    if n <= LEAF_SIZE { 1 } else { 1 + node_count(n / 2) + node_count(n - n / 2) }
}

/// Triangles below which a subtree is built on one thread.
const PARALLEL_SUBTREE: usize = 4096;

/// Builds the subtree over `slots` (slot indices from `first`) into `nodes` by recursive
/// median split along the longest axis of the centroid bounds: exactly
/// `node_count(slots.len())` nodes, the first being node `at` of the tree, in depth-first
/// order (the node, then its left subtree, then its right, so children follow their parent).
/// Each subtree's size follows from its triangle count alone, so both halves are built at once
/// into their own places, and the tree is the same as a sequential build's.
fn build_node(nodes: &mut [Node], slots: &mut [u32], first: usize, at: usize, centroids: &[[f32; 3]], boxes: &[([f32; 3], [f32; 3])]) {
    let mut bounds = EMPTY_BOX;
    let mut cbounds = EMPTY_BOX;
    for &s in slots.iter() {
        bounds = union(bounds, boxes[s as usize]);
        let c = centroids[s as usize];
        cbounds = union(cbounds, (c, c));
    }
    nodes[0] = Node { min: bounds.0, index: first as u32, max: bounds.1, count: slots.len() as u32 };
    if slots.len() <= LEAF_SIZE {
        return;
    }
    let ext = [0, 1, 2].map(|k| cbounds.1[k] - cbounds.0[k]);
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] { 0 } else if ext[1] >= ext[2] { 1 } else { 2 };
    let mid = slots.len() / 2;
    slots.select_nth_unstable_by(mid, |&i, &j| {
        centroids[i as usize][axis].total_cmp(&centroids[j as usize][axis]).then(i.cmp(&j))
    });
    let on_left = node_count(mid);
    nodes[0].count = 0;
    nodes[0].index = (at + 1 + on_left) as u32;
    let parallel = slots.len() >= PARALLEL_SUBTREE;
    let (left, right) = slots.split_at_mut(mid);
    let (left_nodes, right_nodes) = nodes[1..].split_at_mut(on_left);
    let mut build_left = || build_node(left_nodes, left, first, at + 1, centroids, boxes);
    let mut build_right = || build_node(right_nodes, right, first + mid, at + 1 + on_left, centroids, boxes);
    if parallel {
        rayon::join(build_left, build_right);
    } else {
        build_left();
        build_right();
    }
}

/// Unit face normals, edge pseudonormals (sum of the adjacent face normals, i.e. each
/// weighted by its angle π) and vertex pseudonormals (face normals weighted by the
/// incident angle). Sums run sequentially in triangle order, so they are deterministic.
fn pseudonormals(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    triangle_edges: &[[u32; 3]],
    edge_count: usize,
) -> (Vec<DVec3>, Vec<DVec3>, Vec<DVec3>) {
    let face: Vec<DVec3> = triangles
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| dv(vertices[i as usize]));
            (b - a).cross(c - a).normalize_or_zero()
        })
        .collect();
    let angles: Vec<[f64; 3]> = triangles
        .par_iter()
        .map(|t| {
            let p = t.map(|i| dv(vertices[i as usize]));
            [0, 1, 2].map(|k| {
                let u = p[(k + 1) % 3] - p[k];
                let v = p[(k + 2) % 3] - p[k];
                // atan2 form: exact for tiny angles, 0 (not NaN) for zero-length edges.
                u.cross(v).length().atan2(u.dot(v))
            })
        })
        .collect();
    let mut edge = vec![DVec3::ZERO; edge_count];
    let mut vertex = vec![DVec3::ZERO; vertices.len()];
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            edge[triangle_edges[t][k] as usize] += face[t];
            vertex[tri[k] as usize] += face[t] * angles[t][k];
        }
    }
    (face, edge, vertex)
}

impl BodyDistance {
    /// Builds the BVH and pseudonormals. `vertices` #V by 3 (metres), `triangles` #T by 3
    /// (indices into `vertices`; panics when out of range). The mesh should be closed,
    /// welded and outward-oriented for the sign to be right; zero-area triangles are fine.
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> BodyDistance {
        let nv = vertices.len() as u32;
        assert!(triangles.iter().flatten().all(|&i| i < nv), "triangle vertex index out of range");
        let mut keyed: Vec<(u64, u32)> = Vec::with_capacity(triangles.len() * 3);
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (i, j) = (tri[k], tri[(k + 1) % 3]);
                let key = ((i.min(j) as u64) << 32) | i.max(j) as u64;
                keyed.push((key, (t * 3 + k) as u32));
            }
        }
        keyed.par_sort_unstable();
        let mut triangle_edges = vec![[0u32; 3]; triangles.len()];
        let mut edge_count = 0usize;
        for (n, &(key, slot)) in keyed.iter().enumerate() {
            if n > 0 && keyed[n - 1].0 != key {
                edge_count += 1;
            }
            triangle_edges[slot as usize / 3][slot as usize % 3] = edge_count as u32;
        }
        if !keyed.is_empty() {
            edge_count += 1;
        }

        let corners: Vec<[[f32; 3]; 3]> =
            triangles.par_iter().map(|t| t.map(|i| vertices[i as usize])).collect();
        let boxes: Vec<_> = corners.par_iter().map(triangle_box).collect();
        let centroids: Vec<[f32; 3]> =
            boxes.iter().map(|(lo, hi)| [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]))).collect();
        let mut slot_triangle: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = Vec::new();
        if !triangles.is_empty() {
            let empty = Node { min: EMPTY_BOX.0, index: 0, max: EMPTY_BOX.1, count: 0 };
            nodes = vec![empty; node_count(triangles.len())];
            build_node(&mut nodes, &mut slot_triangle, 0, 0, &centroids, &boxes);
        }
        let slot_positions = slot_triangle.iter().map(|&t| corners[t as usize]).collect();
        let mut triangle_slot = vec![0u32; triangles.len()];
        for (slot, &t) in slot_triangle.iter().enumerate() {
            triangle_slot[t as usize] = slot as u32;
        }

        let (face_normals, edge_normals, vertex_normals) =
            pseudonormals(vertices, triangles, &triangle_edges, edge_count);
        let mut body = BodyDistance {
            triangles: triangles.to_vec(),
            nodes,
            slot_positions,
            slot_triangle,
            triangle_slot,
            triangle_edges,
            edge_count,
            face_normals,
            edge_normals,
            vertex_normals,
            surface_epsilon: 0.0,
            near: None,
        };
        body.surface_epsilon = body.epsilon();
        body
    }

    fn epsilon(&self) -> f64 {
        match self.nodes.first() {
            Some(n) => 1e-9 * (dv(n.max) - dv(n.min)).length(),
            None => 0.0,
        }
    }

    /// Same topology, new vertex positions (a deformed frame): refits the BVH boxes and
    /// recomputes the pseudonormals. `vertices` #V by 3, the same #V as in `new` (panics otherwise).
    pub fn update_vertices(&mut self, vertices: &[[f32; 3]]) {
        let nv = self.vertex_normals.len();
        assert_eq!(vertices.len(), nv, "update_vertices: expected {nv} vertices");
        let triangles = &self.triangles;
        self.slot_positions
            .par_iter_mut()
            .zip(self.slot_triangle.par_iter())
            .for_each(|(pos, &t)| *pos = triangles[t as usize].map(|i| vertices[i as usize]));
        // Children follow their parent, so a reverse sweep sees children first.
        for n in (0..self.nodes.len()).rev() {
            let node = self.nodes[n];
            let b = if node.count > 0 {
                let s = node.index as usize;
                self.slot_positions[s..s + node.count as usize]
                    .iter()
                    .fold(EMPTY_BOX, |acc, t| union(acc, triangle_box(t)))
            } else {
                let (l, r) = (&self.nodes[n + 1], &self.nodes[node.index as usize]);
                union((l.min, l.max), (r.min, r.max))
            };
            self.nodes[n].min = b.0;
            self.nodes[n].max = b.1;
        }
        let (f, e, v) = pseudonormals(vertices, &self.triangles, &self.triangle_edges, self.edge_count);
        self.face_normals = f;
        self.edge_normals = e;
        self.vertex_normals = v;
        self.surface_epsilon = self.epsilon();
        if let Some((m, c)) = self.near.as_ref().map(|g| (g.margin(), g.cell_size())) {
            self.build_near_grid(m, c);
        }
    }

    /// Closest point on the body to `p` (metres) if it lies within `max_distance` (metres,
    /// may be infinite); `None` otherwise or for an empty mesh. Points farther than
    /// `max_distance` from the whole body's box are rejected at the root.
    pub fn closest(&self, p: [f32; 3], max_distance: f32) -> Option<ClosestPoint> {
        self.closest_near(p, max_distance, None)
    }

    /// `closest`, starting from triangle `hint` (e.g. the answer for a nearby point): the
    /// hint's distance bounds the search from the start, so coherent queries (consecutive
    /// particles of a strand) visit few BVH nodes. The point, distance and normal are `closest`'s (the triangle may
    /// differ where several are equally close).
    pub fn closest_near(&self, p: [f32; 3], max_distance: f32, hint: Option<u32>) -> Option<ClosestPoint> {
        if self.nodes.is_empty() || !(max_distance >= 0.0) {
            return None;
        }
        let limit2 = (max_distance as f64) * (max_distance as f64);
        let root_d2 = box_distance2(p, &self.nodes[0]);
        if root_d2 as f64 > limit2 {
            return None;
        }
        // The search runs in f32 on squared distances only; the winner is then redone in f64
        // for its exact point, weights and feature (the sign depends on the feature).
        let pf = Vec3::from_array(p);
        let mut best_d2 = if max_distance.is_finite() { max_distance * max_distance * (1.0 + 1e-6) } else { f32::INFINITY };
        let mut best: Option<u32> = None;
        if let Some(&slot) = hint.and_then(|t| self.triangle_slot.get(t as usize)) {
            let d2 = slot_distance2(pf, &self.slot_positions[slot as usize]);
            if d2 <= best_d2 {
                best_d2 = d2;
                best = Some(slot);
            }
        }
        let mut stack = [(0u32, 0f32); 64];
        let mut top = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let s = n.index as usize;
                for slot in s..s + n.count as usize {
                    let t = &self.slot_positions[slot];
                    // Cheap reject by the triangle's own box before the full test.
                    let mut box_d2 = 0f32;
                    for k in 0..3 {
                        let lo = t[0][k].min(t[1][k]).min(t[2][k]);
                        let hi = t[0][k].max(t[1][k]).max(t[2][k]);
                        let d = (lo - p[k]).max(p[k] - hi).max(0.0);
                        box_d2 += d * d;
                    }
                    if box_d2 > best_d2 {
                        continue;
                    }
                    let d2 = slot_distance2(pf, t);
                    if d2 < best_d2 || (best.is_none() && d2 <= best_d2) {
                        best_d2 = d2;
                        best = Some(slot as u32);
                    }
                }
            } else {
                let (l, r) = (node + 1, n.index as usize);
                let (dl, dr) = (box_distance2(p, &self.nodes[l]), box_distance2(p, &self.nodes[r]));
                let (near, dn, far, df) = if dl <= dr { (l, dl, r, dr) } else { (r, dr, l, dl) };
                if df <= best_d2 {
                    stack[top] = (far as u32, df);
                    top += 1;
                }
                if dn <= best_d2 {
                    node = near;
                    continue;
                }
            }
            // Pop the next subtree still closer than the best so far.
            loop {
                if top == 0 {
                    return best.map(|slot| self.finish_slot(p, slot));
                }
                top -= 1;
                if stack[top].1 <= best_d2 {
                    node = stack[top].0 as usize;
                    break;
                }
            }
        }
    }

    /// The closest point of `p` on the triangle in leaf `slot`, redone in f64, with its sign.
    fn finish_slot(&self, p: [f32; 3], slot: u32) -> ClosestPoint {
        let pd = dv(p);
        let [a, b, c] = self.slot_positions[slot as usize].map(dv);
        let (q, w, f) = closest_on_triangle(pd, a, b, c);
        self.finish(pd, slot, q, w, f)
    }

    fn finish(&self, p: DVec3, slot: u32, q: DVec3, w: [f64; 3], f: Feature) -> ClosestPoint {
        let t = self.slot_triangle[slot as usize] as usize;
        let pseudo = match f {
            Feature::Face => self.face_normals[t],
            Feature::Edge(k) => self.edge_normals[self.triangle_edges[t][k as usize] as usize],
            Feature::Vertex(k) => self.vertex_normals[self.triangles[t][k as usize] as usize],
        };
        let diff = p - q;
        let d = diff.length();
        let inside = diff.dot(pseudo) < 0.0;
        let normal = if d > self.surface_epsilon {
            if inside { -diff / d } else { diff / d }
        } else {
            pseudo.normalize_or_zero()
        };
        ClosestPoint {
            point: fv(q),
            signed_distance: if inside { -d as f32 } else { d as f32 },
            normal: fv(normal),
            triangle: t as u32,
            bary: w.map(|x| x as f32),
        }
    }

    /// Signed distance (metres, negative inside) from `p` to the body, unbounded;
    /// `f32::INFINITY` for an empty mesh.
    pub fn signed_distance(&self, p: [f32; 3]) -> f32 {
        self.closest(p, f32::INFINITY).map_or(f32::INFINITY, |c| c.signed_distance)
    }

    /// `closest` for many points, parallel over points. `points` #P by 3; returns #P.
    pub fn closest_many(&self, points: &[[f32; 3]], max_distance: f32) -> Vec<Option<ClosestPoint>> {
        points.par_iter().with_min_len(256).map(|&p| self.closest(p, max_distance)).collect()
    }

    /// Signed distances of many points, parallel over points. `points` #P by 3; returns #P.
    pub fn signed_distances(&self, points: &[[f32; 3]]) -> Vec<f32> {
        points.par_iter().with_min_len(256).map(|&p| self.signed_distance(p)).collect()
    }

    /// Whether each triangle (#T, the order given to `new`) crosses or touches another one that
    /// shares no vertex with it ([`triangles_cross`]): the curves where the body passes through
    /// itself (buried skin is bounded by them, `FastWinding::buried_triangles`). Each
    /// triangle's box against the BVH, parallel over triangles; each pair is tested once,
    /// from its lower leaf slot.
    pub fn crossing_triangles(&self) -> Vec<bool> {
        let pairs: Vec<(u32, u32)> = (0..self.slot_positions.len())
            .into_par_iter()
            .with_min_len(256)
            .flat_map_iter(|slot| {
                let me = &self.slot_positions[slot];
                let (lo, hi) = triangle_box(me);
                let tri = self.triangles[self.slot_triangle[slot] as usize];
                let mut hits = Vec::new();
                let mut stack = [0u32; 64];
                let mut top = usize::from(!self.nodes.is_empty());
                while top > 0 {
                    top -= 1;
                    let at = stack[top];
                    let n = &self.nodes[at as usize];
                    if (0..3).any(|k| n.min[k] > hi[k] || n.max[k] < lo[k]) {
                        continue;
                    }
                    if n.count == 0 {
                        stack[top] = n.index;
                        stack[top + 1] = at + 1;
                        top += 2;
                        continue;
                    }
                    let s = n.index as usize;
                    for other in s.max(slot + 1)..s + n.count as usize {
                        let them = &self.slot_positions[other];
                        let (olo, ohi) = triangle_box(them);
                        if (0..3).any(|k| olo[k] > hi[k] || ohi[k] < lo[k]) {
                            continue;
                        }
                        let theirs = self.triangles[self.slot_triangle[other] as usize];
                        if tri.iter().any(|i| theirs.contains(i)) {
                            continue;
                        }
                        if triangles_cross(&me.map(dv), &them.map(dv)) {
                            hits.push((slot as u32, other as u32));
                        }
                    }
                }
                hits.into_iter()
            })
            .collect();
        let mut out = vec![false; self.triangles.len()];
        for (a, b) in pairs {
            out[self.slot_triangle[a as usize] as usize] = true;
            out[self.slot_triangle[b as usize] as usize] = true;
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::winding::winding_number;

    /// Icosphere of radius `r` centred at the origin, outward-oriented, `levels` subdivisions.
    pub(crate) fn icosphere(r: f32, levels: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v: Vec<DVec3> = [
            [-1.0, g, 0.0], [1.0, g, 0.0], [-1.0, -g, 0.0], [1.0, -g, 0.0],
            [0.0, -1.0, g], [0.0, 1.0, g], [0.0, -1.0, -g], [0.0, 1.0, -g],
            [g, 0.0, -1.0], [g, 0.0, 1.0], [-g, 0.0, -1.0], [-g, 0.0, 1.0],
        ]
        .iter()
        .map(|a| DVec3::from_array(*a).normalize())
        .collect();
        let mut t: Vec<[u32; 3]> = vec![
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
            [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
            [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
            [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut mids = std::collections::HashMap::new();
            let mut mid = |a: u32, b: u32, v: &mut Vec<DVec3>| {
                *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push((v[a as usize] + v[b as usize]).normalize());
                    (v.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(t.len() * 4);
            for &[a, b, c] in &t {
                let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            t = next;
        }
        (v.iter().map(|p| fv(*p * r as f64)).collect(), t)
    }

    pub(crate) fn cube(lo: f32, hi: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let v = (0..8)
            .map(|i: u32| [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { hi } else { lo }))
            .collect();
        let t = vec![
            [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
            [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],
        ];
        (v, t)
    }

    /// Small deterministic pseudo-random generator (xorshift) for test points.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        pub(crate) fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn brute_distance(v: &[[f32; 3]], t: &[[u32; 3]], p: [f32; 3]) -> f64 {
        t.iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|i| dv(v[i as usize]));
                let (q, _, _) = closest_on_triangle(dv(p), a, b, c);
                (dv(p) - q).length()
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn box_sdf(p: DVec3, lo: f64, hi: f64) -> f64 {
        let c = DVec3::splat(0.5 * (lo + hi));
        let q = (p - c).abs() - DVec3::splat(0.5 * (hi - lo));
        q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
    }

    #[test]
    fn sphere_matches_brute_force_and_analytic() {
        let (v, t) = icosphere(2.0, 4);
        let body = BodyDistance::new(&v, &t);
        let mut rng = Rng(0x9e3779b97f4a7c15);
        // Flat facets lie inside the sphere by at most the sagitta of the edge length.
        let sagitta = 2.0 * (1.0 - (0.5 * 0.08f64).cos()) + 1e-3;
        for _ in 0..400 {
            let dir = DVec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
            let radius = 4.0 * rng.uniform();
            let p = fv(dir * radius);
            let c = body.closest(p, f32::INFINITY).unwrap();
            let brute = brute_distance(&v, &t, p);
            assert!((c.signed_distance.abs() as f64 - brute).abs() <= 1e-6 * 4.0, "{c:?} vs {brute}");
            assert!((c.signed_distance as f64 - (radius - 2.0)).abs() <= sagitta, "{c:?} at r {radius}");
            let inside = winding_number(&v, &t, p) > 0.5;
            assert_eq!(inside, c.signed_distance < 0.0);
            let n = dv(c.normal);
            assert!((n.length() - 1.0).abs() < 1e-5);
            if radius > 1.0 && (radius - 2.0).abs() > 0.05 {
                assert!(n.dot(dir) > 0.99, "normal {n:?} dir {dir:?}");
            }
            let tri = t[c.triangle as usize].map(|i| dv(v[i as usize]));
            let from_bary = tri[0] * c.bary[0] as f64 + tri[1] * c.bary[1] as f64 + tri[2] * c.bary[2] as f64;
            assert!((from_bary - dv(c.point)).length() < 1e-5);
        }
    }

    #[test]
    fn cube_signs_near_edges_and_corners() {
        let (v, t) = cube(0.0, 1.0);
        let body = BodyDistance::new(&v, &t);
        let pts: [[f32; 3]; 10] = [
            [1.001, 1.001, 0.5], [0.999, 0.999, 0.5], [1.01, 1.01, 1.01], [0.99, 0.99, 0.995],
            [1e-4, 1e-4, 1e-4], [-1e-4, 0.5, -1e-4], [0.5, 0.5, 0.5], [0.0, 0.0, 2.0],
            [1.0 + 1e-5, 0.5, 0.3], [1.0 - 1e-5, 0.5, 0.3],
        ];
        for p in pts {
            let sd = body.signed_distance(p) as f64;
            let want = box_sdf(dv(p), 0.0, 1.0);
            assert!((sd - want).abs() <= 1e-6, "{p:?}: {sd} vs {want}");
        }
        let mut rng = Rng(12345);
        for _ in 0..2000 {
            let p = fv(DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 1.6 - DVec3::splat(0.3));
            let c = body.closest(p, f32::INFINITY).unwrap();
            let want = box_sdf(dv(p), 0.0, 1.0);
            assert!((c.signed_distance as f64 - want).abs() <= 1e-6, "{p:?}: {c:?} vs {want}");
            // The normal is the gradient of the SDF: stepping along it raises the distance.
            let step = fv(dv(p) + dv(c.normal) * 1e-3);
            assert!(box_sdf(dv(step), 0.0, 1.0) > want);
        }
        // Exactly on an edge and on a corner: zero distance, unit pseudonormal pointing out.
        let on_edge = body.closest([1.0, 1.0, 0.5], 1.0).unwrap();
        assert_eq!(on_edge.signed_distance, 0.0);
        let n = dv(on_edge.normal);
        assert!((n - DVec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6, "{n:?}");
        let corner = body.closest([0.0, 0.0, 0.0], 1.0).unwrap();
        assert!((dv(corner.normal) + DVec3::ONE.normalize()).length() < 1e-6);
    }

    #[test]
    fn max_distance_rejects_far_points() {
        let (v, t) = cube(0.0, 1.0);
        let body = BodyDistance::new(&v, &t);
        assert!(body.closest([3.0, 0.5, 0.5], 1.5).is_none());
        assert!(body.closest([3.0, 0.5, 0.5], 2.5).is_some());
        assert!(body.closest([0.5, 0.5, 0.5], 0.4).is_none());
        assert_eq!(body.closest([0.5, 0.5, 0.5], 0.5).unwrap().signed_distance, -0.5);
        assert!(body.closest([0.5, 0.5, 0.5], -1.0).is_none());
        assert!(body.closest([0.5, 0.5, 0.5], f32::NAN).is_none());
        let empty = BodyDistance::new(&[], &[]);
        assert!(empty.closest([0.0; 3], f32::INFINITY).is_none());
        assert_eq!(empty.signed_distance([0.0; 3]), f32::INFINITY);
    }

    #[test]
    fn update_vertices_follows_translation() {
        let (v, t) = icosphere(1.0, 3);
        let mut body = BodyDistance::new(&v, &t);
        let shift = [0.3f32, -1.2, 2.5];
        let moved: Vec<_> = v.iter().map(|p| [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]).collect();
        let before: Vec<_> = (0..50).map(|i| [0.05 * i as f32 - 1.2, 0.3, -0.02 * i as f32]).collect();
        let sd0 = body.signed_distances(&before);
        body.update_vertices(&moved);
        let after: Vec<_> = before.iter().map(|p| [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]).collect();
        let sd1 = body.signed_distances(&after);
        for (a, b) in sd0.iter().zip(&sd1) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let fresh = BodyDistance::new(&moved, &t);
        assert_eq!(fresh.signed_distances(&after).len(), 50);
        for (p, b) in after.iter().zip(&sd1) {
            assert!((fresh.signed_distance(*p) - b).abs() < 1e-6);
        }
    }

    #[test]
    fn degenerate_triangles_do_not_nan() {
        let (mut v, mut t) = cube(0.0, 1.0);
        // Split the top face's first triangle with a vertex on its edge (a zero-area sliver
        // pair) and add fully collapsed triangles.
        v.push([0.5, 0.5, 1.0]);
        v.push([0.5, 0.5, 1.0]);
        t.push([8, 9, 8]);
        t.push([8, 8, 8]);
        let a = closest_on_triangle(DVec3::new(0.2, 0.3, 0.4), DVec3::ONE, DVec3::ONE, DVec3::ONE);
        assert_eq!(a.0, DVec3::ONE);
        let b = closest_on_triangle(DVec3::new(0.0, 1.0, 0.0), DVec3::ZERO, DVec3::X, DVec3::X * 2.0);
        assert!(b.0.length() < 1e-12 && b.1.iter().all(|w| w.is_finite()));
        let body = BodyDistance::new(&v, &t);
        let mut rng = Rng(777);
        for _ in 0..500 {
            let p = fv(DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 1.6 - DVec3::splat(0.3));
            let c = body.closest(p, f32::INFINITY).unwrap();
            assert!(c.normal.iter().chain(&c.bary).chain(&c.point).all(|x| x.is_finite()));
            assert!((c.signed_distance as f64 - box_sdf(dv(p), 0.0, 1.0)).abs() <= 1e-6, "{p:?} {c:?}");
        }
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let (v, t) = icosphere(1.0, 3);
        let body = BodyDistance::new(&v, &t);
        let mut rng = Rng(5);
        let pts: Vec<_> = (0..5000).map(|_| [0, 1, 2].map(|_| (rng.uniform() * 3.0 - 1.5) as f32)).collect();
        let run = |n| {
            rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| body.signed_distances(&pts))
        };
        let (a, b) = (run(1), run(2));
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn the_bvh_is_the_same_on_any_thread_count_and_well_formed() {
        // Enough triangles for the halves of the top levels to be built in parallel.
        let (v, t) = icosphere(1.0, 5);
        assert!(t.len() >= 4 * PARALLEL_SUBTREE);
        let build = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| BodyDistance::new(&v, &t));
        let (one, two) = (build(1), build(2));
        assert_eq!(one.slot_triangle, two.slot_triangle);
        assert_eq!(one.nodes.len(), node_count(t.len()));
        for (a, b) in one.nodes.iter().zip(&two.nodes) {
            assert_eq!((a.min, a.max, a.index, a.count), (b.min, b.max, b.index, b.count));
        }
        // Preorder: each inner node's left child is the next node, its right child at `index`,
        // and the leaves below it hold its slots, in order.
        fn check(nodes: &[Node], at: usize, first: usize) -> usize {
            let n = nodes[at];
            if n.count > 0 {
                assert_eq!(n.index as usize, first);
                return n.count as usize;
            }
            let left = check(nodes, at + 1, first);
            assert_eq!(n.index as usize, at + 1 + node_count(left));
            left + check(nodes, n.index as usize, first + left)
        }
        assert_eq!(check(&one.nodes, 0, 0), t.len());
        let mut seen = one.slot_triangle.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(i, &s)| s as usize == i));
    }

    #[test]
    fn a_hint_changes_the_speed_not_the_answer() {
        let (v, t) = icosphere(0.5, 3);
        let d = BodyDistance::new(&v, &t);
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        for i in 0..2000 {
            let p = [0.7 * rnd(), 0.7 * rnd(), 0.7 * rnd()];
            let hint = Some((i * 37 % t.len()) as u32);
            for max in [f32::INFINITY, 0.05] {
                let a = d.closest(p, max);
                let b = d.closest_near(p, max, hint);
                assert_eq!(a.is_some(), b.is_some());
                if let (Some(a), Some(b)) = (a, b) {
                    assert!((a.signed_distance - b.signed_distance).abs() <= 1e-7);
                    for k in 0..3 {
                        assert!((a.normal[k] - b.normal[k]).abs() <= 1e-5);
                    }
                }
            }
        }
    }
}
