//! Substep count of a frame: enough that no kinematic target moves more than a fraction of
//! the shortest rest length per substep (so frozen spring directions stay accurate), and that
//! the strain rate seen at the start of the frame stays below a limit per substep.

/// How substeps are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepParams {
    /// Largest target motion per substep, as a fraction of the characteristic rest length.
    pub target_motion_fraction: f64,
    /// Largest strain change per substep (|Δl|/l), from the current strain rate.
    pub max_strain_per_substep: f64,
    /// Lower and upper bounds on the count.
    pub min_substeps: usize,
    /// Upper bound on the count.
    pub max_substeps: usize,
}

impl Default for SubstepParams {
    fn default() -> Self {
        SubstepParams { target_motion_fraction: 0.5, max_strain_per_substep: 0.1, min_substeps: 1, max_substeps: 16 }
    }
}

/// Substeps for a frame in which targets move at most `max_target_motion` m, particles
/// strain at most at `max_strain_rate` 1/s, over a frame of `frame_dt` s, for springs of
/// characteristic rest length `rest_length` m.
pub fn substep_count(max_target_motion: f64, max_strain_rate: f64, rest_length: f64, frame_dt: f64, p: &SubstepParams) -> usize {
    let by_motion = max_target_motion / (p.target_motion_fraction * rest_length.max(1e-12));
    let by_strain = max_strain_rate * frame_dt / p.max_strain_per_substep;
    if by_motion.is_nan() || by_strain.is_nan() {
        return p.max_substeps.max(1);
    }
    let n = by_motion.max(by_strain).ceil();
    let n = if n.is_finite() { n as usize } else { p.max_substeps };
    n.clamp(p.min_substeps.max(1), p.max_substeps.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faster_targets_take_more_substeps_within_bounds() {
        let p = SubstepParams::default();
        let slow = substep_count(0.001, 0.0, 0.01, 1.0 / 24.0, &p);
        let fast = substep_count(0.03, 0.0, 0.01, 1.0 / 24.0, &p);
        assert_eq!(slow, 1);
        assert_eq!(fast, 6);
        assert_eq!(substep_count(100.0, 0.0, 0.01, 1.0 / 24.0, &p), p.max_substeps);
        assert_eq!(substep_count(0.0, 48.0, 0.01, 1.0 / 24.0, &p), 20.min(p.max_substeps));
        assert_eq!(substep_count(f64::NAN, 0.0, 0.01, 1.0 / 24.0, &p), p.max_substeps);
    }
}
