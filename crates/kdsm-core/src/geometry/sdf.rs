//! The signed-distance interface that pushout and KDSM construction query.
//!
//! Implemented by the body mesh distance (`body_distance::BodyDistance`) and, in tests, by
//! analytic shapes, so the hair stages never depend on how the distance is computed.

/// A surface sample near a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// Signed distance of the query point, m (negative inside the body).
    pub signed_distance: f32,
    /// Unit outward direction in which the signed distance increases at the query point.
    pub normal: [f32; 3],
    /// A feature id (e.g. the closest triangle) to pass back as the hint of a nearby query.
    pub hint: u32,
}

/// A signed distance field of a closed body.
pub trait SignedDistance: Sync {
    /// Signed distance of `p`, m (negative inside).
    fn signed_distance(&self, p: [f32; 3]) -> f32;
    /// The sample at `p` when `|signed distance| <= max_distance`, None otherwise.
    fn sample(&self, p: [f32; 3], max_distance: f32) -> Option<SurfaceSample>;
    /// `sample`, given the `hint` of a sample at a nearby point (same answer, found faster).
    fn sample_near(&self, p: [f32; 3], max_distance: f32, hint: Option<u32>) -> Option<SurfaceSample> {
        let _ = hint;
        self.sample(p, max_distance)
    }
}

/// A sphere of `radius` m around `center`: the analytic field used by tests.
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    /// Centre, m.
    pub center: [f32; 3],
    /// Radius, m.
    pub radius: f32,
}

impl SignedDistance for Sphere {
    fn signed_distance(&self, p: [f32; 3]) -> f32 {
        let d = [p[0] - self.center[0], p[1] - self.center[1], p[2] - self.center[2]];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - self.radius
    }
    fn sample(&self, p: [f32; 3], max_distance: f32) -> Option<SurfaceSample> {
        let d = [p[0] - self.center[0], p[1] - self.center[1], p[2] - self.center[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let sd = r - self.radius;
        if sd.abs() > max_distance {
            return None;
        }
        let n = if r > 0.0 { [d[0] / r, d[1] / r, d[2] / r] } else { [0.0, 1.0, 0.0] };
        Some(SurfaceSample { signed_distance: sd, normal: n, hint: 0 })
    }
}

/// An octahedron-subdivided sphere of radius `r` around the origin: closed, outward, welded.
#[cfg(test)]
pub(crate) fn sphere_mesh(r: f32, levels: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut v: Vec<[f32; 3]> = vec![[1., 0., 0.], [-1., 0., 0.], [0., 1., 0.], [0., -1., 0.], [0., 0., 1.], [0., 0., -1.]];
    let mut t: Vec<[u32; 3]> = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut nt = Vec::new();
        for tri in &t {
            let m: Vec<u32> = (0..3)
                .map(|e| {
                    let (a, b) = (tri[e].min(tri[(e + 1) % 3]), tri[e].max(tri[(e + 1) % 3]));
                    *mid.entry((a, b)).or_insert_with(|| {
                        let p: [f32; 3] = std::array::from_fn(|k| 0.5 * (v[a as usize][k] + v[b as usize][k]));
                        v.push(p);
                        (v.len() - 1) as u32
                    })
                })
                .collect();
            nt.extend([[tri[0], m[0], m[2]], [m[0], tri[1], m[1]], [m[2], m[1], tri[2]], [m[0], m[1], m[2]]]);
        }
        t = nt;
    }
    for p in v.iter_mut() {
        let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        *p = p.map(|x| x / l * r);
    }
    (v, t)
}

impl SignedDistance for super::body_distance::BodyDistance {
    fn signed_distance(&self, p: [f32; 3]) -> f32 {
        super::body_distance::BodyDistance::signed_distance(self, p)
    }
    fn sample(&self, p: [f32; 3], max_distance: f32) -> Option<SurfaceSample> {
        self.sample_near(p, max_distance, None)
    }
    fn sample_near(&self, p: [f32; 3], max_distance: f32, hint: Option<u32>) -> Option<SurfaceSample> {
        self.closest_near(p, max_distance, hint)
            .map(|c| SurfaceSample { signed_distance: c.signed_distance, normal: c.normal, hint: c.triangle })
    }
}
