//! The deformed body made ready for exact pushout, once per frame: its signed distance and
//! the bounds grid that lets particles far from it skip the query.
use crate::geometry::body_distance::BodyDistance;
use crate::geometry::sdf_grid::DistanceBounds;

use super::kinematic::{Pushout, PushoutBody};

/// A frame's body for [`Pushout::Exact`].
#[derive(Clone, Debug)]
pub struct ExactBody {
    /// Signed distance of the deformed body.
    pub distance: BodyDistance,
    /// Conservative distance bounds on a grid over the body's box.
    pub bounds: DistanceBounds,
}

impl ExactBody {
    /// The body `vertices` #N by 3 (m) and `triangles` #M by 3 of one frame, for hair that
    /// keeps `thickness` m off it; `particles` (the hair's particle count) sizes the bounds grid.
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]], thickness: f32, particles: usize) -> ExactBody {
        let distance = BodyDistance::new(vertices, triangles);
        let (lo, hi) = crate::geometry::bounds(vertices);
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max);
        // Finer cells skip more particles but cost more exact queries at the band: scale
        // the grid with the particle count (16 to 256 cells along the longest axis).
        let per_axis = ((particles as f64).cbrt() * 1.5).round().clamp(16.0, 256.0) as f32;
        let bounds = DistanceBounds::new(&distance, vertices, triangles, 2.0 * thickness + 0.02 * extent, extent / per_axis);
        ExactBody { distance, bounds }
    }

    /// The pushout of this body; `root_triangles` (#S) the body triangle of each strand's root.
    pub fn pushout<'a>(&'a self, root_triangles: Option<&'a [u32]>) -> Pushout<'a> {
        Pushout::Exact(PushoutBody { distance: &self.distance, bounds: &self.bounds, root_triangles })
    }
}
