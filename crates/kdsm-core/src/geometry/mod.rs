//! Geometric primitives and queries: tets, point location, distances.
pub mod tet;
