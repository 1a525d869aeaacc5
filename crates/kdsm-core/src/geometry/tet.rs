//! A tetrahedron's barycentric coordinates, signed volume and the gradient of a linear field.
//!
//! Tets are `[u32; 4]` vertex indices (a, b, c, d), positively oriented when
//! (b − a, c − a, d − a) is right-handed. Barycentric weights `w` satisfy
//! `p = w0·a + w1·b + w2·c + w3·d`, `w0 + w1 + w2 + w3 = 1`.
use glam::{DMat3, DVec3, Vec3};

/// Converts an `[f32; 3]` point to f64.
#[inline]
pub fn dvec(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Converts an `[f32; 3]` point to a glam `Vec3`.
#[inline]
pub fn vec(p: [f32; 3]) -> Vec3 {
    Vec3::from_array(p)
}

/// Signed volume of tet (a, b, c, d), m³, positive when (b−a, c−a, d−a) is right-handed.
#[inline]
pub fn signed_volume(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    (b - a).dot((c - a).cross(d - a)) / 6.0
}

/// The four corner positions of tet `t` of mesh `vertices` (#V by 3), as f64.
#[inline]
pub fn corners(vertices: &[[f32; 3]], t: [u32; 4]) -> [DVec3; 4] {
    [
        dvec(vertices[t[0] as usize]),
        dvec(vertices[t[1] as usize]),
        dvec(vertices[t[2] as usize]),
        dvec(vertices[t[3] as usize]),
    ]
}

/// Barycentric weights of `p` in tet `c` (4 corners); None when the tet is flat.
///
/// Weights may be negative (p outside): the linear extrapolation of the tet's affine map.
#[inline]
pub fn barycentric(c: &[DVec3; 4], p: DVec3) -> Option<[f64; 4]> {
    let m = DMat3::from_cols(c[1] - c[0], c[2] - c[0], c[3] - c[0]);
    let det = m.determinant();
    let scale = (c[1] - c[0]).length_squared().max((c[2] - c[0]).length_squared()).max((c[3] - c[0]).length_squared());
    if !det.is_finite() || det.abs() <= 1e-14 * scale * scale.sqrt() {
        return None;
    }
    let w = m.inverse() * (p - c[0]);
    Some([1.0 - w.x - w.y - w.z, w.x, w.y, w.z])
}

/// Point with barycentric weights `w` (first three; the fourth is 1 − sum) in a tet whose
/// corners are `a, b, c, d`, evaluated in f32 in a fixed order so every caller agrees bit for bit.
#[inline]
pub fn interpolate(a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3], w: [f32; 3]) -> [f32; 3] {
    let w3 = 1.0 - w[0] - w[1] - w[2];
    let mut out = [0.0f32; 3];
    for k in 0..3 {
        out[k] = w[0] * a[k] + w[1] * b[k] + w[2] * c[k] + w3 * d[k];
    }
    out
}

/// Gradient (1/m · field units) of the linear field with values `f` at the corners of tet `c`.
/// Zero for a flat tet.
pub fn linear_gradient(c: &[DVec3; 4], f: [f64; 4]) -> DVec3 {
    let m = DMat3::from_cols(c[1] - c[0], c[2] - c[0], c[3] - c[0]);
    let det = m.determinant();
    if det.abs() < 1e-300 {
        return DVec3::ZERO;
    }
    // f(x) = f0 + g·(x − c0)  ⇒  Mᵀ g = (f1 − f0, f2 − f0, f3 − f0)
    m.transpose().inverse() * DVec3::new(f[1] - f[0], f[2] - f[0], f[3] - f[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> [DVec3; 4] {
        [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]
    }

    #[test]
    fn volume_of_unit_corner_tet_is_one_sixth() {
        let c = unit();
        assert!((signed_volume(c[0], c[1], c[2], c[3]) - 1.0 / 6.0).abs() < 1e-15);
        assert!((signed_volume(c[0], c[2], c[1], c[3]) + 1.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn barycentric_reproduces_point_and_sums_to_one() {
        let c = [DVec3::new(0.1, 0.2, 0.3), DVec3::new(1.3, 0.1, 0.0), DVec3::new(0.2, 1.1, 0.4), DVec3::new(0.0, 0.3, 1.7)];
        let p = DVec3::new(0.4, 0.5, 0.6);
        let w = barycentric(&c, p).unwrap();
        let q = c[0] * w[0] + c[1] * w[1] + c[2] * w[2] + c[3] * w[3];
        assert!((q - p).length() < 1e-12);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn flat_tet_has_no_barycentric_and_zero_gradient() {
        let c = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        assert!(barycentric(&c, DVec3::splat(0.1)).is_none());
        assert_eq!(linear_gradient(&c, [0.0, 1.0, 2.0, 3.0]), DVec3::ZERO);
    }

    #[test]
    fn gradient_of_linear_field_is_exact() {
        let c = [DVec3::new(0.1, 0.2, 0.3), DVec3::new(1.3, 0.1, 0.0), DVec3::new(0.2, 1.1, 0.4), DVec3::new(0.0, 0.3, 1.7)];
        let g = DVec3::new(0.3, -2.0, 1.5);
        let f = c.map(|x| 4.0 + g.dot(x));
        assert!((linear_gradient(&c, f) - g).length() < 1e-12);
    }
}
