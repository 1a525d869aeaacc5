//! KDSM construction and tet-mesh quality.
pub mod bcc;
pub mod quality;
