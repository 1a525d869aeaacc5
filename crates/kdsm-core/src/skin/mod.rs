//! Skinning of the KDSM vertices and inversion repair.
pub mod lbs;
pub mod repair;
pub mod weights;
pub mod triangle_frames;
