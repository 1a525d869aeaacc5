//! Hair–water coupling through the KDSM (docs/design.md §3.8, second half).
//!
//! The KDSM is a fine tet mesh close to the hair that moves with it, so it carries the
//! hair's porosity and velocity to the water, and brings the water's wetness, drag and mass
//! back to the hair; around a body without hair it drags the water along (`hairless`).
//!
//! Layout: `porosity` (hair volume fraction per tet), `cells` (per water cell drag rate and
//! target velocity from the tets holding hair: the water solver's drag hook), `sample`
//! (trilinear sampling of cell-centred water fields at hair particles and KDSM vertices),
//! `wetness` (per-particle absorption, spreading along the strand, retention, drip and dry;
//! the style look that lags it), `transfer` (particle fields gathered at the KDSM vertices:
//! the dynamic mesh's water mass and its drag toward the water velocity), `hairless` (the
//! drag the water feels from a body moving through it), `strand_drag` (the water's drag on
//! individually simulated strands, per particle, the dynamic mesh's law).
//! Units are SI (m, s, kg).

pub mod cells;
pub mod hairless;
pub mod porosity;
pub mod sample;
pub mod strand_drag;
pub mod transfer;
pub mod wetness;

#[cfg(test)]
mod tests;
