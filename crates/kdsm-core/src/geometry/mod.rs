//! Geometric primitives and queries: tets, point location, distances, implicit surfaces.
pub mod band_distance;
pub mod body_distance;
pub mod fast_winding;
pub mod implicit;
pub mod isosurface;
pub mod sdf;
pub mod self_intersection;
pub mod tet;
pub mod tet_locator;
pub mod winding;

/// Axis-aligned bounds (lowest, highest corner) of `points` (#N by 3, m); (0, 0) when empty.
pub fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    if points.is_empty() {
        return ([0.0; 3], [0.0; 3]);
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}
