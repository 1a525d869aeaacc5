//! Whether two triangles of a body cross each other: where linear blend skinning folds the
//! body into itself (docs/design.md §3.5), its surface crosses itself along curves, and
//! buried skin is bounded by them. [`super::fast_winding::FastWinding::crossing_triangles`]
//! finds the triangles on those curves; away from them whether skin is buried cannot change.
use glam::DVec3;

/// Relative slack (of the triangles' scale) within which a segment that touches a triangle's
/// boundary still meets it: a body's mirror-symmetric parts cross each other exactly through
/// edges, never strictly through an interior.
const TOUCH: f64 = 1e-9;

/// Whether the segment `p`–`q` meets triangle `t` (its boundary included, by [`TOUCH`]); a
/// segment in the triangle's plane does not.
fn segment_crosses(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    // Möller–Trumbore on the segment's direction, t ∈ (0, 1).
    let d = q - p;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let h = d.cross(e2);
    let det = e1.dot(h);
    let scale = d.length() * e1.length() * e2.length();
    if !(det.abs() > TOUCH * scale) {
        return false;
    }
    let inv = 1.0 / det;
    let s = p - t[0];
    let u = inv * s.dot(h);
    if !(-TOUCH..=1.0 + TOUCH).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = inv * d.dot(qv);
    if v < -TOUCH || u + v > 1.0 + TOUCH {
        return false;
    }
    let along = inv * e2.dot(qv);
    (-TOUCH..=1.0 + TOUCH).contains(&along)
}

/// Whether every corner of `b` lies on one side of `a`'s plane, clear of it (by [`TOUCH`] of
/// the scale): then the two cannot meet. The cheap test that settles most neighbours.
fn apart_from_plane(a: &[DVec3; 3], b: &[DVec3; 3]) -> bool {
    let n = (a[1] - a[0]).cross(a[2] - a[0]);
    let scale = n.length() * (b[0] - a[0]).length().max((b[1] - a[0]).length()).max((b[2] - a[0]).length());
    let side = b.map(|p| n.dot(p - a[0]));
    let slack = TOUCH * scale;
    side.iter().all(|&d| d > slack) || side.iter().all(|&d| d < -slack)
}

/// Whether triangles `a` and `b` (corners, m) cross or touch: an edge of one meets the
/// other. Coplanar overlap does not count (a fold crosses at an angle); neighbours that share
/// a vertex touch there, so callers leave out pairs that share one.
pub fn triangles_cross(a: &[DVec3; 3], b: &[DVec3; 3]) -> bool {
    if apart_from_plane(a, b) || apart_from_plane(b, a) {
        return false;
    }
    (0..3).any(|k| segment_crosses(a[k], a[(k + 1) % 3], b) || segment_crosses(b[k], b[(k + 1) % 3], a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(p: [[f64; 3]; 3]) -> [DVec3; 3] {
        p.map(DVec3::from_array)
    }

    #[test]
    fn crossing_touching_and_apart() {
        let a = tri([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        // Pierced through its interior by a vertical triangle.
        assert!(triangles_cross(&a, &tri([[0.2, 0.2, -1.0], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]])));
        // The same, lifted clear of it.
        assert!(!triangles_cross(&a, &tri([[0.2, 0.2, 0.1], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]])));
        // Mirror images crossing exactly through their edges (no edge strictly through an
        // interior) still cross.
        let m = tri([[0.05, 0.5, -0.5], [-0.3, 0.6, 0.0], [0.05, 0.5, 0.5]]);
        assert!(triangles_cross(&m, &m.map(|p| DVec3::new(-p.x, p.y, p.z))));
        // Touching at a vertex counts; a hair apart does not.
        assert!(triangles_cross(&a, &tri([[1.0, 0.0, 0.0], [2.0, 0.0, 1.0], [2.0, 1.0, -1.0]])));
        assert!(!triangles_cross(&a, &tri([[1.001, 0.0, 0.0], [2.0, 0.0, 1.0], [2.0, 1.0, -1.0]])));
        // Coplanar overlap does not count.
        assert!(!triangles_cross(&a, &tri([[0.1, 0.1, 0.0], [1.0, 0.1, 0.0], [0.1, 1.0, 0.0]])));
        // An edge through the interior, the other triangle's corners all off it.
        assert!(triangles_cross(&a, &tri([[0.25, 0.25, -0.5], [0.25, 0.25, 0.5], [3.0, 3.0, 0.0]])));
    }
}
