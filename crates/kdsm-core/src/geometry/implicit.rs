//! Smooth implicit solids: primitives and their smooth union as an approximate signed
//! distance (metres, negative inside). Procedural bodies are modelled with these and
//! meshed by marching tetrahedra; per-primitive distances also give smooth skin weights.
use glam::Vec3;
use rayon::prelude::*;

/// One solid primitive; all coordinates and lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    /// Axis-aligned ellipsoid with semi-axes `radii` (x, y, z).
    Ellipsoid { center: [f32; 3], radii: [f32; 3] },
    /// Segment `a`–`b` swept by a sphere of `radius`.
    Capsule { a: [f32; 3], b: [f32; 3], radius: f32 },
    /// Convex hull of a sphere of radius `ra` at `a` and one of radius `rb` at `b`.
    RoundCone { a: [f32; 3], b: [f32; 3], ra: f32, rb: f32 },
}

/// A smooth union of primitives.
#[derive(Clone, Debug, Default)]
pub struct Implicit {
    /// The primitives, united in this order.
    pub primitives: Vec<Primitive>,
    /// Smooth-min radius, metres: how far from a junction the blend reaches (0 = sharp union).
    pub blend: f32,
}

/// Signed distance to the convex hull of two spheres, in the 2D frame of their axis.
/// `y` is the coordinate along the axis from `a`, `x` the distance from the axis, `len` the
/// axis length. Derivation: the side is a line with unit normal (s, c), s = (ra - rb) / len,
/// touching sphere a at (ra s, ra c); the tangent coordinate y c - x s splits the plane into
/// the region closest to sphere a, to the side line, and to sphere b.
fn round_cone_2d(y: f32, x: f32, len: f32, ra: f32, rb: f32) -> f32 {
    let dr = ra - rb;
    if dr.abs() >= len {
        // One sphere contains the other: the hull is the bigger sphere.
        return if ra >= rb {
            (y * y + x * x).sqrt() - ra
        } else {
            ((y - len) * (y - len) + x * x).sqrt() - rb
        };
    }
    let s = dr / len;
    let c = (1.0 - s * s).sqrt();
    let tangent = y * c - x * s;
    if tangent < 0.0 {
        (y * y + x * x).sqrt() - ra
    } else if tangent > len * c {
        ((y - len) * (y - len) + x * x).sqrt() - rb
    } else {
        y * s + x * c - ra
    }
}

impl Primitive {
    /// Approximate signed distance from `p` (metres) to this primitive, negative inside.
    /// Exact for capsules and round cones; for ellipsoids the first-order estimate
    /// f / |∇f| of f = |q| - 1, q = (p - c) / r, which is exact on the surface.
    pub fn distance(&self, p: [f32; 3]) -> f32 {
        let p = Vec3::from(p);
        match *self {
            Primitive::Ellipsoid { center, radii } => {
                let r = Vec3::from(radii);
                let d = p - Vec3::from(center);
                let k0 = (d / r).length();
                let k1 = (d / (r * r)).length();
                if k1 <= f32::MIN_POSITIVE {
                    -r.min_element()
                } else {
                    k0 * (k0 - 1.0) / k1
                }
            }
            Primitive::Capsule { a, b, radius } => {
                Primitive::RoundCone { a, b, ra: radius, rb: radius }.distance(p.into())
            }
            Primitive::RoundCone { a, b, ra, rb } => {
                let a = Vec3::from(a);
                let axis = Vec3::from(b) - a;
                let len = axis.length();
                let d = p - a;
                if len <= 1e-9 {
                    return d.length() - ra.max(rb);
                }
                let u = axis / len;
                let y = d.dot(u);
                let x = (d - u * y).length();
                round_cone_2d(y, x, len, ra, rb)
            }
        }
    }
}

/// Polynomial smooth minimum with radius `k`: equals min(a, b) when |a - b| >= k and
/// rounds the crease otherwise, so united primitives get fillets of about `k`.
pub fn smooth_min(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

impl Implicit {
    /// Approximate signed distance of the smooth union at `p` (metres), negative inside.
    /// An empty union is empty space: +infinity.
    pub fn distance(&self, p: [f32; 3]) -> f32 {
        let mut it = self.primitives.iter();
        let Some(first) = it.next() else { return f32::INFINITY };
        let mut d = first.distance(p);
        for prim in it {
            d = smooth_min(d, prim.distance(p), self.blend);
        }
        d
    }

    /// Writes each primitive's own signed distance at `p` into `out` (length K = primitive count).
    pub fn primitive_distances(&self, p: [f32; 3], out: &mut [f32]) {
        assert_eq!(out.len(), self.primitives.len(), "out must hold one distance per primitive");
        for (o, prim) in out.iter_mut().zip(&self.primitives) {
            *o = prim.distance(p);
        }
    }

    /// Smooth-union distances of many points: `points` #N by 3 → #N, parallel.
    pub fn distance_many(&self, points: &[[f32; 3]]) -> Vec<f32> {
        points.par_iter().map(|p| self.distance(*p)).collect()
    }

    /// Per-primitive distances of many points: `points` #N by 3 → #N by K, row-major.
    pub fn primitive_distances_many(&self, points: &[[f32; 3]]) -> Vec<f32> {
        let k = self.primitives.len();
        let mut out = vec![0.0f32; points.len() * k];
        if k == 0 {
            return out;
        }
        out.par_chunks_mut(k).zip(points.par_iter()).for_each(|(row, p)| {
            self.primitive_distances(*p, row);
        });
        out
    }

    /// Samples the distance on a regular grid: point (i, j, k) is
    /// `origin + spacing * (i, j, k)`; result has dims[0]*dims[1]*dims[2] values with x
    /// fastest (index i + nx * (j + ny * k)). Parallel over z-slices.
    pub fn sample_grid(&self, origin: [f32; 3], spacing: f32, dims: [usize; 3]) -> Vec<f32> {
        let [nx, ny, nz] = dims;
        let mut out = vec![0.0f32; nx * ny * nz];
        if out.is_empty() {
            return out;
        }
        out.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slice)| {
            let z = origin[2] + spacing * k as f32;
            for j in 0..ny {
                let y = origin[1] + spacing * j as f32;
                for i in 0..nx {
                    let x = origin[0] + spacing * i as f32;
                    slice[i + nx * j] = self.distance([x, y, z]);
                }
            }
        });
        debug_assert_eq!(out.len(), nx * ny * nz);
        out
    }

    /// Smooth skin weights from proximity to primitives: each primitive is bound to a bone
    /// (`primitive_bone` #K, values < `bone_count`); a bone's distance is the smallest of its
    /// primitives' distances d_b, its raw weight exp(-(d_b - d_min) / falloff) (falloff in
    /// metres), of which the `max_influences` largest are kept and normalized to sum 1.
    /// `points` #N by 3 → #N by bone_count, row-major. Ties keep the lower bone index, so the
    /// result does not depend on thread count.
    pub fn proximity_weights(
        &self,
        points: &[[f32; 3]],
        primitive_bone: &[u32],
        bone_count: usize,
        falloff: f32,
        max_influences: usize,
    ) -> Vec<f32> {
        assert_eq!(primitive_bone.len(), self.primitives.len(), "one bone per primitive");
        assert!(primitive_bone.iter().all(|&b| (b as usize) < bone_count), "bone out of range");
        assert!(falloff > 0.0 && max_influences >= 1);
        let mut out = vec![0.0f32; points.len() * bone_count];
        if bone_count == 0 {
            return out;
        }
        out.par_chunks_mut(bone_count).zip(points.par_iter()).for_each(|(row, p)| {
            let mut bone_d = vec![f32::INFINITY; bone_count];
            for (prim, &b) in self.primitives.iter().zip(primitive_bone) {
                let d = prim.distance(*p);
                bone_d[b as usize] = bone_d[b as usize].min(d);
            }
            let d_min = bone_d.iter().cloned().fold(f32::INFINITY, f32::min);
            let mut order: Vec<usize> = (0..bone_count).filter(|&b| bone_d[b].is_finite()).collect();
            // Stable sort: equal distances keep ascending bone order.
            order.sort_by(|&x, &y| bone_d[x].partial_cmp(&bone_d[y]).unwrap());
            order.truncate(max_influences);
            let mut sum = 0.0f32;
            for &b in &order {
                let w = (-(bone_d[b] - d_min) / falloff).exp();
                row[b] = w;
                sum += w;
            }
            for &b in &order {
                row[b] /= sum;
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn approx(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn ellipsoid_is_exact_on_axes_surface_and_negative_inside() {
        let e = Primitive::Ellipsoid { center: [1.0, 2.0, 3.0], radii: [0.5, 1.0, 2.0] };
        assert!(approx(e.distance([1.5, 2.0, 3.0]), 0.0, 1e-6));
        assert!(approx(e.distance([1.0, 3.0, 3.0]), 0.0, 1e-6));
        assert!(approx(e.distance([1.0, 2.0, 5.0]), 0.0, 1e-6));
        // Along an axis the estimate is exact.
        assert!(approx(e.distance([1.0, 2.0, 13.0]), 8.0, 1e-5));
        assert!(e.distance([1.0, 2.0, 3.0]) < -0.4);
    }

    #[test]
    fn capsule_matches_segment_distance() {
        let c = Primitive::Capsule { a: [0.0, 0.0, 0.0], b: [0.0, 1.0, 0.0], radius: 0.25 };
        assert!(approx(c.distance([1.0, 0.5, 0.0]), 0.75, 1e-6));
        assert!(approx(c.distance([0.0, 2.0, 0.0]), 0.75, 1e-6));
        assert!(approx(c.distance([0.0, -1.0, 0.0]), 0.75, 1e-6));
        assert!(approx(c.distance([0.0, 0.5, 0.0]), -0.25, 1e-6));
    }

    #[test]
    fn round_cone_touches_both_spheres_and_the_side() {
        let rc = Primitive::RoundCone { a: [0.0; 3], b: [0.0, 0.0, 1.0], ra: 0.4, rb: 0.1 };
        // Beyond each end cap the distance is the distance to that sphere.
        assert!(approx(rc.distance([0.0, 0.0, -1.0]), 0.6, 1e-6));
        assert!(approx(rc.distance([0.0, 0.0, 2.0]), 0.9, 1e-6));
        // On the side line (tangent points) the distance is zero.
        let s = 0.3f32;
        let c = (1.0 - s * s).sqrt();
        let tangent_a = [0.4 * c, 0.0, 0.4 * s];
        let tangent_b = [0.1 * c, 0.0, 1.0 + 0.1 * s];
        assert!(approx(rc.distance(tangent_a), 0.0, 1e-6));
        assert!(approx(rc.distance(tangent_b), 0.0, 1e-6));
        // Moving along the side normal by 0.2 gives 0.2.
        assert!(approx(rc.distance([0.4 * c + 0.2 * c, 0.0, 0.4 * s + 0.2 * s]), 0.2, 1e-5));
    }

    #[test]
    fn smooth_union_is_below_both_and_equals_min_far_from_junction() {
        let imp = Implicit {
            primitives: vec![
                Primitive::Ellipsoid { center: [0.0; 3], radii: [1.0; 3] },
                Primitive::Ellipsoid { center: [1.5, 0.0, 0.0], radii: [1.0; 3] },
            ],
            blend: 0.3,
        };
        let p = [0.75, 0.8, 0.0];
        let mut d = [0.0; 2];
        imp.primitive_distances(p, &mut d);
        assert!(imp.distance(p) < d[0].min(d[1]));
        let far = [-2.0, 0.0, 0.0];
        imp.primitive_distances(far, &mut d);
        assert_eq!(imp.distance(far), d[0].min(d[1]));
    }

    #[test]
    fn sample_grid_is_x_fastest() {
        let imp = Implicit {
            primitives: vec![Primitive::Ellipsoid { center: [0.0; 3], radii: [1.0; 3] }],
            blend: 0.0,
        };
        let g = imp.sample_grid([-1.0, -1.0, -1.0], 0.5, [5, 4, 3]);
        assert_eq!(g.len(), 60);
        let (i, j, k) = (3, 2, 1);
        let expect = imp.distance([-1.0 + 1.5, -1.0 + 1.0, -1.0 + 0.5]);
        assert_eq!(g[i + 5 * (j + 4 * k)], expect);
    }

    #[test]
    fn proximity_weights_are_normalized_sparse_and_favor_the_nearest_bone() {
        let imp = Implicit {
            primitives: vec![
                Primitive::Capsule { a: [0.0; 3], b: [1.0, 0.0, 0.0], radius: 0.2 },
                Primitive::Capsule { a: [1.0, 0.0, 0.0], b: [2.0, 0.0, 0.0], radius: 0.2 },
                Primitive::Capsule { a: [2.0, 0.0, 0.0], b: [3.0, 0.0, 0.0], radius: 0.2 },
            ],
            blend: 0.05,
        };
        let pts = [[0.2, 0.2, 0.0], [1.0, 0.2, 0.0], [2.8, 0.2, 0.0]];
        let w = imp.proximity_weights(&pts, &[0, 1, 2], 3, 0.1, 2);
        for row in w.chunks(3) {
            assert!(approx(row.iter().sum::<f32>(), 1.0, 1e-6));
            assert!(row.iter().all(|&x| x >= 0.0));
            assert!(row.iter().filter(|&&x| x > 0.0).count() <= 2);
        }
        assert!(w[0] > 0.99);
        assert!(approx(w[3], w[4], 1e-6)); // at the joint between bones 0 and 1
        assert!(w[8] > 0.99);
    }
}
