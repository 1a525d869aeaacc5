//! Fast generalized winding numbers of a deformed body (Barill et al. 2018, order 1).
//!
//! The generalized winding number (Jacobson et al. 2013; [`super::winding`] sums it brute
//! force) says inside (> ½) or outside for self-intersecting, open and non-manifold bodies,
//! where the sign of the pseudonormal distance does not: skin that linear blend skinning has
//! pushed inside another part of the body is inside it by the winding number. A hierarchy
//! over the triangles, built once on the rest pose and refit every frame, answers far
//! clusters by their dipole (area vector at the area-weighted centre) and near ones exactly.
use glam::DVec3;
use rayon::prelude::*;

use super::winding::solid_angle;

/// Triangles per leaf.
const LEAF_SIZE: usize = 8;
/// A cluster is answered by its dipole beyond this many of its radii from the query point;
/// Barill et al.'s β = 2: the order-1 term's error falls as (1/β)², and a far cluster's part
/// of the sum is small (the brute-force comparison in the tests holds to 0.05, far from the ½ that decides).
const FAR: f64 = 2.0;

/// A hierarchy node: triangles `first..first + count` (leaf order) and, for inner nodes,
/// the right child (the left one follows the node).
#[derive(Clone, Copy, Debug)]
struct Node {
    first: u32,
    count: u32,
    right: u32,
    leaf: bool,
}

/// Per-frame data of a node: area vector (Σ ½ (b − a) × (c − a), m²), area-weighted centre
/// (m), radius of a ball about it holding every corner (m) and area (m²).
#[derive(Clone, Copy, Debug, Default)]
struct Fit {
    area_vector: DVec3,
    centre: DVec3,
    radius: f64,
    area: f64,
}

/// Fast winding numbers of one body topology. `new` on the rest pose, `refit` every frame.
#[derive(Clone, Debug)]
pub struct FastWinding {
    triangles: Vec<[u32; 3]>,
    /// Original triangle index of each leaf slot, #T.
    slot_triangle: Vec<u32>,
    nodes: Vec<Node>,
    fits: Vec<Fit>,
    /// Leaf slot of each original triangle, #T (inverse of `slot_triangle`).
    triangle_slot: Vec<u32>,
    /// Vertices the triangles index, #V.
    vertex_count: usize,
    /// Corners of each leaf slot's triangle in the current pose, #T by 3, m.
    corners: Vec<[DVec3; 3]>,
}

/// Rings of triangles (by shared vertex) around the crossing triangles in which every
/// triangle's buried test is asked on its own; beyond them a whole connected region of skin
/// shares one answer (see [`FastWinding::buried_triangles`]).
const CROSSING_RINGS: usize = 2;

fn dv(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

fn build(nodes: &mut Vec<Node>, slots: &mut [u32], first: usize, centroids: &[DVec3]) {
    let me = nodes.len();
    nodes.push(Node { first: first as u32, count: slots.len() as u32, right: 0, leaf: slots.len() <= LEAF_SIZE });
    if slots.len() <= LEAF_SIZE {
        return;
    }
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &s in slots.iter() {
        lo = lo.min(centroids[s as usize]);
        hi = hi.max(centroids[s as usize]);
    }
    let e = hi - lo;
    let axis = if e.x >= e.y && e.x >= e.z { 0 } else if e.y >= e.z { 1 } else { 2 };
    let mid = slots.len() / 2;
    slots.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
    });
    let (l, r) = slots.split_at_mut(mid);
    build(nodes, l, first, centroids);
    nodes[me].right = nodes.len() as u32;
    build(nodes, r, first + mid, centroids);
}

impl FastWinding {
    /// The hierarchy of `triangles` (#T by 3, indices into `vertices`, #V by 3, m) fit to
    /// `vertices`. Panics on an index out of range.
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> FastWinding {
        let nv = vertices.len() as u32;
        assert!(triangles.iter().flatten().all(|&i| i < nv), "triangle vertex index out of range");
        let centroids: Vec<DVec3> =
            triangles.iter().map(|t| (dv(vertices[t[0] as usize]) + dv(vertices[t[1] as usize]) + dv(vertices[t[2] as usize])) / 3.0).collect();
        let mut slot_triangle: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = Vec::new();
        if !triangles.is_empty() {
            build(&mut nodes, &mut slot_triangle, 0, &centroids);
        }
        let mut triangle_slot = vec![0u32; triangles.len()];
        for (slot, &t) in slot_triangle.iter().enumerate() {
            triangle_slot[t as usize] = slot as u32;
        }
        let mut w = FastWinding {
            triangles: triangles.to_vec(),
            slot_triangle,
            triangle_slot,
            vertex_count: vertices.len(),
            fits: vec![Fit::default(); nodes.len()],
            nodes,
            corners: Vec::new(),
        };
        w.refit(vertices);
        w
    }

    /// Same topology, the vertices of a new pose (#V by 3, m): refits every node.
    pub fn refit(&mut self, vertices: &[[f32; 3]]) {
        let tris = &self.triangles;
        self.corners = self.slot_triangle.par_iter().map(|&t| tris[t as usize].map(|i| dv(vertices[i as usize]))).collect();
        // Children come after their parent, so a reverse sweep sees children first.
        for n in (0..self.nodes.len()).rev() {
            let node = self.nodes[n];
            self.fits[n] = if node.leaf {
                let tri = &self.corners[node.first as usize..(node.first + node.count) as usize];
                let (mut av, mut weighted, mut area, mut mean) = (DVec3::ZERO, DVec3::ZERO, 0.0, DVec3::ZERO);
                for [a, b, c] in tri {
                    let v = 0.5 * (*b - *a).cross(*c - *a);
                    let ar = v.length();
                    av += v;
                    area += ar;
                    weighted += ar * (*a + *b + *c) / 3.0;
                    mean += (*a + *b + *c) / 3.0;
                }
                let centre = if area > 0.0 { weighted / area } else { mean / tri.len().max(1) as f64 };
                let radius = tri.iter().flatten().map(|p| (*p - centre).length()).fold(0.0, f64::max);
                Fit { area_vector: av, centre, radius, area }
            } else {
                let (l, r) = (self.fits[n + 1], self.fits[node.right as usize]);
                let area = l.area + r.area;
                let centre = if area > 0.0 { (l.area * l.centre + r.area * r.centre) / area } else { 0.5 * (l.centre + r.centre) };
                let radius = ((l.centre - centre).length() + l.radius).max((r.centre - centre).length() + r.radius);
                Fit { area_vector: l.area_vector + r.area_vector, centre, radius, area }
            };
        }
    }

    /// Generalized winding number at `p` (m): ≈ 1 inside, ≈ 0 outside, fractional near holes.
    pub fn winding_number(&self, p: [f32; 3]) -> f64 {
        self.winding_number_f64(dv(p))
    }

    fn winding_number_f64(&self, q: DVec3) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let n = stack[top] as usize;
            let (node, fit) = (self.nodes[n], self.fits[n]);
            let d = fit.centre - q;
            let r = d.length();
            if r > FAR * fit.radius {
                sum += fit.area_vector.dot(d) / (r * r * r);
            } else if node.leaf {
                for [a, b, c] in &self.corners[node.first as usize..(node.first + node.count) as usize] {
                    sum += solid_angle(q, *a, *b, *c);
                }
            } else {
                stack[top] = node.right;
                stack[top + 1] = n as u32 + 1;
                top += 2;
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    }

    /// Winding numbers at many points (#P by 3, m), parallel; #P values.
    pub fn winding_numbers(&self, points: &[[f32; 3]]) -> Vec<f64> {
        points.par_iter().with_min_len(256).map(|&p| self.winding_number(p)).collect()
    }

    /// Buried skin: for each triangle (#T, the order given to `new`), whether it lies inside
    /// the rest of the body, i.e. the winding number at the point `offset` (a fraction of
    /// the triangle's longest edge) outside its centroid along its normal exceeds ½. Free
    /// skin sees about 0 there, skin inside another part about 1. Degenerate triangles are
    /// not buried.
    ///
    /// The test point moves with the skin and the winding number only changes where it
    /// crosses the surface, so skin can only turn from free to buried across the curves where
    /// the body crosses itself: `crossing` (#T), the triangles on them
    /// (`BodyDistance::crossing_triangles` of the same pose). Triangles within
    /// [`CROSSING_RINGS`] rings of a crossing triangle are each tested; every other connected
    /// region of skin (by shared vertices, not through those rings) takes the answer of its
    /// largest triangle. A frame without a fold costs one winding number per connected part.
    pub fn buried_triangles(&self, offset: f64, crossing: &[bool]) -> Vec<bool> {
        let nt = self.triangles.len();
        assert_eq!(crossing.len(), nt, "one crossing flag per triangle");
        let mut own = crossing.to_vec();
        for _ in 0..CROSSING_RINGS {
            self.grow_by_a_ring(&mut own);
        }
        // Connected regions of the rest, by union-find over their vertices.
        let mut parent: Vec<u32> = (0..self.vertex_count as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if !own[t] {
                let r = root(&mut parent, tri[0]);
                for &i in &tri[1..] {
                    let q = root(&mut parent, i);
                    parent[q as usize] = r;
                }
            }
        }
        let area = |t: usize| {
            let [a, b, c] = self.corners[self.triangle_slot[t] as usize];
            (b - a).cross(c - a).length()
        };
        // Each region's largest triangle speaks for it.
        let mut speaker: Vec<u32> = vec![u32::MAX; self.vertex_count];
        let mut region = vec![u32::MAX; nt];
        for t in 0..nt {
            if !own[t] {
                let r = root(&mut parent, self.triangles[t][0]);
                region[t] = r;
                let s = speaker[r as usize];
                if s == u32::MAX || area(t) > area(s as usize) {
                    speaker[r as usize] = t as u32;
                }
            }
        }
        let asked: Vec<u32> = (0..nt as u32).filter(|&t| own[t as usize] || speaker[region[t as usize] as usize] == t).collect();
        let answers: Vec<bool> = asked
            .par_iter()
            .with_min_len(64)
            .map(|&t| {
                let [a, b, c] = self.corners[self.triangle_slot[t as usize] as usize];
                buried_at(self, a, b, c, offset)
            })
            .collect();
        let mut out = vec![false; nt];
        for (&t, &b) in asked.iter().zip(&answers) {
            out[t as usize] = b;
        }
        for t in 0..nt {
            if !own[t] {
                out[t] = out[speaker[region[t] as usize] as usize];
            }
        }
        out
    }

    /// Adds to `flags` (#T) every triangle that shares a vertex with a flagged one.
    pub fn grow_by_a_ring(&self, flags: &mut [bool]) {
        let mut touched = vec![false; self.vertex_count];
        for (t, tri) in self.triangles.iter().enumerate() {
            if flags[t] {
                tri.iter().for_each(|&i| touched[i as usize] = true);
            }
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            flags[t] |= tri.iter().any(|&i| touched[i as usize]);
        }
    }

    /// [`Self::buried_triangles`] asked of every triangle on its own (#T): what the regions
    /// stand for, for tests.
    #[cfg(test)]
    pub(crate) fn buried_triangles_one_by_one(&self, offset: f64) -> Vec<bool> {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners[self.triangle_slot[t] as usize];
                buried_at(self, a, b, c, offset)
            })
            .collect()
    }
}

/// The point a triangle's buried test is asked at: `offset` of its longest edge out of its
/// centroid along its unit normal; None for a degenerate triangle.
pub fn probe_point(a: DVec3, b: DVec3, c: DVec3, offset: f64) -> Option<DVec3> {
    let n = (b - a).cross(c - a);
    let len = n.length();
    if !(len > 0.0) {
        return None;
    }
    let edge = (b - a).length().max((c - b).length()).max((a - c).length());
    Some((a + b + c) / 3.0 + (offset * edge / len) * n)
}

fn buried_at(w: &FastWinding, a: DVec3, b: DVec3, c: DVec3, offset: f64) -> bool {
    probe_point(a, b, c, offset).is_some_and(|q| w.winding_number_f64(q) > 0.5)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::body_distance::BodyDistance;
    use crate::geometry::sdf::sphere_mesh;
    use crate::geometry::winding::winding_number;

    /// Two unit spheres centred at ∓`x` on the x axis, one self-intersecting mesh (a fold).
    pub(crate) fn overlapping_spheres(x: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (v, t) = sphere_mesh(1.0, 4);
        let n = v.len() as u32;
        let mut verts: Vec<[f32; 3]> = v.iter().map(|p| [p[0] - x, p[1], p[2]]).collect();
        verts.extend(v.iter().map(|p| [p[0] + x, p[1], p[2]]));
        let mut tris = t.clone();
        tris.extend(t.iter().map(|f| f.map(|i| i + n)));
        (verts, tris)
    }

    #[test]
    fn the_hierarchy_agrees_with_the_brute_force_sum() {
        let (v, t) = overlapping_spheres(0.7);
        let w = FastWinding::new(&v, &t);
        let mut worst = 0f64;
        for i in 0..400 {
            let a = i as f32 * 0.7548777;
            let b = i as f32 * 0.5698403;
            let r = 2.4 * ((i as f32 * 0.618034).fract());
            let p = [r * a.cos() * b.sin(), r * a.sin() * b.sin(), r * b.cos()];
            let (fast, exact) = (w.winding_number(p), winding_number(&v, &t, p));
            worst = worst.max((fast - exact).abs());
        }
        // Inside the overlap the exact sum is 2, inside one sphere 1, outside 0.
        assert!(worst < 0.05, "worst |fast − exact| = {worst}");
        assert!((w.winding_number([0.0, 0.0, 0.0]) - 2.0).abs() < 0.05);
        assert!((w.winding_number([-1.2, 0.0, 0.0]) - 1.0).abs() < 0.05);
        assert!(w.winding_number([3.0, 0.5, 0.0]).abs() < 0.05);
    }

    #[test]
    fn skin_inside_the_other_sphere_is_buried_and_refit_follows_the_pose() {
        let (v, t) = overlapping_spheres(0.7);
        let mut w = FastWinding::new(&v, &t);
        let buried = w.buried_triangles(1e-3, &BodyDistance::new(&v, &t).crossing_triangles());
        let n = t.len() / 2;
        let mut disagree = 0;
        for (k, tri) in t.iter().enumerate() {
            let c: [f32; 3] = std::array::from_fn(|j| tri.iter().map(|&i| v[i as usize][j]).sum::<f32>() / 3.0);
            let other = if k < n { 0.7 } else { -0.7 };
            let d = ((c[0] - other).powi(2) + c[1] * c[1] + c[2] * c[2]).sqrt();
            // Triangles straddling the other sphere may go either way.
            if (d - 1.0).abs() > 0.05 {
                disagree += (buried[k] != (d < 1.0)) as usize;
            }
        }
        assert_eq!(disagree, 0);
        assert!(buried.iter().filter(|&&b| b).count() > t.len() / 10);
        // Pulled apart, nothing is buried.
        let apart: Vec<[f32; 3]> = v.iter().enumerate().map(|(i, p)| [p[0] + if i < v.len() / 2 { -1.0 } else { 1.0 }, p[1], p[2]]).collect();
        w.refit(&apart);
        assert!(w.buried_triangles(1e-3, &BodyDistance::new(&apart, &t).crossing_triangles()).iter().all(|&b| !b));
    }

    #[test]
    fn regions_answer_as_each_of_their_triangles_would() {
        // Overlapping spheres (crossing curves), a small sphere wholly inside a big one (no
        // crossing at all: the region's one answer buries it) and spheres apart.
        let (v, t) = overlapping_spheres(0.7);
        let (sv, st) = sphere_mesh(1.0, 3);
        let mut nested: Vec<[f32; 3]> = sv.iter().map(|p| p.map(|x| 2.0 * x)).collect();
        nested.extend(sv.iter().map(|p| [0.3 * p[0] + 0.5, 0.3 * p[1], 0.3 * p[2]]));
        let n = sv.len() as u32;
        let mut nt = st.clone();
        nt.extend(st.iter().map(|f| f.map(|i| i + n)));
        let apart: Vec<[f32; 3]> = v.iter().enumerate().map(|(i, p)| [p[0] + if i < v.len() / 2 { -1.0 } else { 1.0 }, p[1], p[2]]).collect();
        for (name, v, t) in [("overlapping", &v, &t), ("nested", &nested, &nt), ("apart", &apart, &t)] {
            let w = FastWinding::new(v, t);
            let flags = BodyDistance::new(v, t).crossing_triangles();
            let crossing = flags.iter().filter(|&&c| c).count();
            let (fast, each) = (w.buried_triangles(1e-3, &flags), w.buried_triangles_one_by_one(1e-3));
            let buried = each.iter().filter(|&&b| b).count();
            eprintln!("{name}: {crossing} crossing, {buried} buried of {}", t.len());
            let wrong = fast.iter().zip(&each).filter(|(a, b)| a != b).count();
            assert_eq!(wrong, 0, "{name}: {wrong} regions answer otherwise");
            match name {
                "overlapping" => assert!(crossing > 20 && buried > t.len() / 10),
                "nested" => assert!(crossing == 0 && buried == st.len()),
                _ => assert!(crossing == 0 && buried == 0),
            }
        }
    }
}
