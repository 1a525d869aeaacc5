//! Tet-mesh quality report: dihedral angles, aspect ratio, inverted elements.
use glam::DVec3;
use rayon::prelude::*;

/// Summary of a tet mesh's element quality.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TetQuality {
    /// Smallest dihedral angle over all tets, degrees (regular tet: 70.53°; flat tet: 0°).
    /// 180 for an empty mesh.
    pub min_dihedral_deg: f64,
    /// Largest aspect ratio, `longest edge / (2·√6 · inradius)`, dimensionless, 1 for a
    /// regular tet; `f64::INFINITY` for a zero-volume tet. 0 for an empty mesh.
    pub max_aspect_ratio: f64,
    /// Number of tets whose signed volume is <= 0.
    pub inverted: usize,
    /// Number of tets examined.
    pub tet_count: usize,
}

fn dv(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// Signed volume (m³) of tet (a, b, c, d), positive when (b−a, c−a, d−a) is right-handed.
/// Computed in f64 from the f32 coordinates.
pub fn signed_volume(a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3]) -> f64 {
    let a = dv(a);
    (dv(b) - a).dot((dv(c) - a).cross(dv(d) - a)) / 6.0
}

fn tet_volume(vertices: &[[f32; 3]], t: &[u32; 4]) -> f64 {
    let p = |i: usize| vertices[t[i] as usize];
    signed_volume(p(0), p(1), p(2), p(3))
}

/// Number of tets with signed volume <= 0. `vertices` #V by 3, `tets` #T by 4.
pub fn count_inverted(vertices: &[[f32; 3]], tets: &[[u32; 4]]) -> usize {
    tets.par_iter().filter(|t| tet_volume(vertices, t) <= 0.0).count()
}

/// Interior angle (radians) between the two faces meeting at edge (a, b), whose other
/// vertices are c and d. A zero-length edge or a face collapsed onto the edge gives 0.
fn dihedral(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let e = (b - a).normalize_or_zero();
    let u = (c - a) - e * (c - a).dot(e);
    let v = (d - a) - e * (d - a).dot(e);
    let (lu, lv) = (u.length(), v.length());
    if e == DVec3::ZERO || lu == 0.0 || lv == 0.0 {
        return 0.0;
    }
    (u.dot(v) / (lu * lv)).clamp(-1.0, 1.0).acos()
}

/// (min dihedral in radians, aspect ratio) of one tet.
fn one_tet(p: [DVec3; 4]) -> (f64, f64) {
    const EDGES: [(usize, usize, usize, usize); 6] =
        [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2), (1, 2, 0, 3), (1, 3, 0, 2), (2, 3, 0, 1)];
    let mut min_angle = f64::INFINITY;
    let mut longest: f64 = 0.0;
    for &(i, j, k, l) in &EDGES {
        min_angle = min_angle.min(dihedral(p[i], p[j], p[k], p[l]));
        longest = longest.max((p[j] - p[i]).length());
    }
    let vol = ((p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0])) / 6.0).abs();
    let face_area = |a: DVec3, b: DVec3, c: DVec3| 0.5 * (b - a).cross(c - a).length();
    let area = face_area(p[1], p[2], p[3])
        + face_area(p[0], p[3], p[2])
        + face_area(p[0], p[1], p[3])
        + face_area(p[0], p[2], p[1]);
    // inradius = 3V / surface area; a regular tet of edge L has inradius L / (2√6).
    let inradius = if area > 0.0 { 3.0 * vol / area } else { 0.0 };
    let aspect = if inradius > 0.0 {
        longest / (2.0 * 6f64.sqrt() * inradius)
    } else {
        f64::INFINITY
    };
    (min_angle, aspect)
}

/// Quality report of a tet mesh. `vertices` #V by 3 (metres), `tets` #T by 4 (indices
/// into `vertices`, must be in range). Parallel; min/max/count reductions are
/// order-independent, so the result does not depend on the thread count.
pub fn tet_quality(vertices: &[[f32; 3]], tets: &[[u32; 4]]) -> TetQuality {
    let (min_angle, max_aspect, inverted) = tets
        .par_iter()
        .map(|t| {
            let p = [0, 1, 2, 3].map(|i| dv(vertices[t[i] as usize]));
            let (angle, aspect) = one_tet(p);
            (angle, aspect, (tet_volume(vertices, t) <= 0.0) as usize)
        })
        .reduce(
            || (std::f64::consts::PI, 0.0f64, 0usize),
            |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 + b.2),
        );
    TetQuality {
        min_dihedral_deg: min_angle.to_degrees(),
        max_aspect_ratio: max_aspect,
        inverted,
        tet_count: tets.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn regular() -> Vec<[f32; 3]> {
        vec![[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]
    }

    #[test]
    fn regular_tet() {
        let v = regular();
        let q = tet_quality(&v, &[[0, 1, 2, 3]]);
        assert!((q.min_dihedral_deg - (1.0f64 / 3.0).acos().to_degrees()).abs() < 1e-9);
        assert!((q.min_dihedral_deg - 70.5288).abs() < 1e-3);
        assert!((q.max_aspect_ratio - 1.0).abs() < 1e-9, "{q:?}");
        // The edge length is 2√2, so V = L³ / (6√2) = 8/3; orientation of this order is negative.
        let vol = signed_volume(v[0], v[1], v[2], v[3]);
        assert!((vol.abs() - 8.0 / 3.0).abs() < 1e-12);
        assert_eq!(q.inverted, (vol <= 0.0) as usize);
        assert_eq!(q.tet_count, 1);
    }

    #[test]
    fn right_handed_is_positive() {
        let o = [0.0; 3];
        assert_eq!(signed_volume(o, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 1.0 / 6.0);
        assert_eq!(signed_volume(o, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]), -1.0 / 6.0);
    }

    #[test]
    fn flat_and_collapsed_tets_do_not_nan() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        // Flat (all four in z = 0), then all four vertices the same point, then a good one.
        let tets = [[0, 1, 2, 3], [0, 0, 0, 0], [0, 1, 2, 4]];
        let q = tet_quality(&v, &tets);
        assert_eq!(q.min_dihedral_deg, 0.0);
        assert_eq!(q.max_aspect_ratio, f64::INFINITY);
        assert_eq!(q.inverted, 2);
        assert_eq!(q.tet_count, 3);
        let good = tet_quality(&v, &tets[2..]);
        assert!((good.min_dihedral_deg - 54.7356).abs() < 1e-3, "{good:?}");
        assert!(good.max_aspect_ratio.is_finite() && good.max_aspect_ratio > 1.0);
    }

    #[test]
    fn counts_inverted() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let tets = [[0, 1, 2, 3], [0, 2, 1, 3], [1, 0, 2, 3], [1, 2, 0, 3]];
        assert_eq!(count_inverted(&v, &tets), 2);
        assert_eq!(tet_quality(&v, &tets).inverted, 2);
        assert_eq!(count_inverted(&v, &[]), 0);
        let empty = tet_quality(&v, &[]);
        assert_eq!((empty.min_dihedral_deg, empty.max_aspect_ratio, empty.tet_count), (180.0, 0.0, 0));
    }
}
