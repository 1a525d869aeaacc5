//! The deformed body made ready for exact pushout, once per frame: its signed distance and
//! the near grid that answers most particles from a short list of triangles.
use crate::geometry::body_distance::BodyDistance;

use super::kinematic::{Pushout, PushoutBody};

/// A frame's body for [`Pushout::Exact`].
#[derive(Clone, Debug)]
pub struct ExactBody {
    /// Signed distance of the deformed body, with its near grid built.
    pub distance: BodyDistance,
}

impl ExactBody {
    /// The body `vertices` #N by 3 (m) and `triangles` #M by 3 of one frame, for hair that
    /// keeps `thickness` m off it.
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]], thickness: f32) -> ExactBody {
        let mut distance = BodyDistance::new(vertices, triangles);
        let (lo, hi) = crate::geometry::bounds(vertices);
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max);
        // The margin must cover the thickness; a zero thickness still gets a small one, so
        // that particles clear of the skin skip the BVH.
        let margin = thickness.max(1e-3 * extent);
        // Cells of twice the margin, or as fine as 254 per axis allows (9 mm on the bear):
        // finer cells list fewer triangles each, at the cost of a bigger grid to rebuild.
        distance.build_near_grid(margin, 2.0 * margin);
        ExactBody { distance }
    }

    /// The pushout of this body; `root_triangles` (#S) the body triangle of each strand's root.
    pub fn pushout<'a>(&'a self, root_triangles: Option<&'a [u32]>) -> Pushout<'a> {
        Pushout::Exact(PushoutBody { distance: &self.distance, root_triangles })
    }
}
