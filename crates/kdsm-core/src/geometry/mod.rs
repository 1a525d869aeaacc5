//! Geometric primitives and queries: tets, point location, distances, implicit surfaces.
pub mod body_distance;
pub mod implicit;
pub mod isosurface;
pub mod sdf;
pub mod sdf_grid;
pub mod tet;
pub mod tet_locator;
pub mod winding;
