//! Signed distance to a body in a narrow band: exact (closest point, pseudonormal sign) within
//! `band` of the surface, and beyond it only the side (by the fast winding number) with the
//! band as a lower bound of the distance. A moving solid in the water grid needs no more
//! (docs/design.md §3.8): the solver reads its level set's value near the surface (face
//! fractions, extrapolation, markers pushed out) and only its sign further away, and a
//! closest-point search far from the surface costs most of an exact signed distance field.
use rayon::prelude::*;

use crate::geometry::body_distance::{BodyDistance, ClosestPoint};
use crate::geometry::fast_winding::FastWinding;

/// The signed distance (m, negative inside) at each of `points` (#P by 3, m) to the body
/// (`vertices` #V by 3, m; `triangles` #T by 3), clamped to ±`band` (m) beyond the band, and
/// each point's closest surface point where it lies within the band (None beyond). Parallel
/// over points.
pub fn band_signed_distances(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    points: &[[f32; 3]],
    band: f32,
) -> (Vec<f32>, Vec<Option<ClosestPoint>>) {
    let near = BodyDistance::new(vertices, triangles).closest_many(points, band);
    let winding = FastWinding::new(vertices, triangles);
    let phi = points
        .par_iter()
        .zip(&near)
        .with_min_len(256)
        .map(|(&p, c)| match c {
            Some(c) => c.signed_distance,
            None if winding.winding_number(p) > 0.5 => -band,
            None => band,
        })
        .collect();
    (phi, near)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::body_distance::tests::icosphere;

    #[test]
    fn equals_the_exact_distance_in_the_band_and_keeps_the_side_beyond() {
        let (v, t) = icosphere(1.0, 3);
        let exact = BodyDistance::new(&v, &t);
        let pts: Vec<[f32; 3]> = (0..2000)
            .map(|i| {
                let s = i as f32 * 0.618;
                [1.6 * (s.sin()), 1.6 * ((1.7 * s).cos()), 1.6 * ((2.3 * s).sin())]
            })
            .collect();
        let band = 0.2;
        let (phi, near) = band_signed_distances(&v, &t, &pts, band);
        for ((p, d), c) in pts.iter().zip(&phi).zip(&near) {
            let e = exact.signed_distance(*p);
            if e.abs() <= band {
                assert_eq!(*d, e, "at {p:?}");
                assert!(c.is_some());
            } else {
                assert_eq!(*d, band * e.signum(), "at {p:?}: exact {e}");
                assert!(c.is_none());
            }
        }
        assert!(phi.iter().any(|d| *d == -band) && phi.iter().any(|d| *d == band));
    }
}
