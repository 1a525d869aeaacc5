//! A tetrahedron's barycentric coordinates, volume and linear-field gradient.
use glam::DVec3;

/// Signed volume of tet (a, b, c, d), positive when (b−a, c−a, d−a) is right-handed.
pub fn signed_volume(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    (b - a).dot((c - a).cross(d - a)) / 6.0
}
