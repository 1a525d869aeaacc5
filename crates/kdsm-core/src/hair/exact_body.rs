//! The deformed body made ready for exact pushout, once per frame: its signed distance and
//! the near grid that answers most particles from a short list of triangles.
use crate::geometry::body_distance::BodyDistance;

use super::kinematic::{FoldSide, Pushout, PushoutBody};

/// A frame's body for [`Pushout::Exact`].
#[derive(Clone, Debug)]
pub struct ExactBody {
    /// Signed distance of the deformed body, with its near grid built.
    pub distance: BodyDistance,
}

impl ExactBody {
    /// The body `vertices` #N by 3 (m) and `triangles` #M by 3 of one frame, for hair of
    /// `particles` particles that keeps `thickness` m off it.
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]], thickness: f32, particles: usize) -> ExactBody {
        let mut distance = BodyDistance::new(vertices, triangles);
        let (lo, hi) = crate::geometry::bounds(vertices);
        let size: [f32; 3] = std::array::from_fn(|k| hi[k] - lo[k]);
        let extent = size.iter().copied().fold(0f32, f32::max);
        // The margin must cover the thickness; a zero thickness still gets a small one, so
        // that particles clear of the skin skip the BVH.
        let margin = thickness.max(1e-3 * extent);
        // Cells of twice the margin where the grid stays within a cell budget that grows with
        // the hair (a quarter cell per particle, 4096 to 4M cells: rebuilding the grid costs
        // about as much per cell as answering a particle); finer cells list fewer triangles.
        let budget = (particles as f64 / 4.0).clamp(4096.0, 4.0e6);
        let volume: f64 = size.iter().map(|&s| (s + 2.0 * margin) as f64).product();
        let cell = (2.0 * margin).max((volume / budget).cbrt() as f32);
        distance.build_near_grid(margin, cell);
        ExactBody { distance }
    }

    /// The pushout of this body; `root_triangles` (#S) the body triangle of each strand's root.
    pub fn pushout<'a>(&'a self, root_triangles: Option<&'a [u32]>) -> Pushout<'a> {
        Pushout::Exact(PushoutBody { distance: &self.distance, root_triangles, buried_strands: None, folds: None })
    }

    /// `pushout` of a body that folds into itself: the side by the winding number near its
    /// folds, and the strands rooted on buried skin (#S) left out of the penetration report.
    pub fn pushout_folded<'a>(&'a self, root_triangles: Option<&'a [u32]>, buried_strands: &'a [bool], folds: FoldSide<'a>) -> Pushout<'a> {
        Pushout::Exact(PushoutBody { distance: &self.distance, root_triangles, buried_strands: Some(buried_strands), folds: Some(folds) })
    }
}
