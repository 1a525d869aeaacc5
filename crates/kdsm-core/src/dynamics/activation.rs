//! Adaptive activation: which strands are simulated, and the analytic return of a
//! deactivated strand to its kinematic target.
//!
//! Return curve: at the switch a particle is at offset `o = x − target` from its target with
//! relative velocity `u = v − v_target`. Over the time scale T the offset follows the cubic
//! Hermite curve `h(τ) = o·(2s³ − 3s² + 1) + T·u·(s³ − 2s² + s)`, `s = τ/T`, so that
//! `h(0) = o`, `h'(0) = u` (position and velocity continuous at the switch) and
//! `h(T) = 0`, `h'(T) = 0` (on the target with zero relative velocity at T); after T the
//! particle is the target.
use super::vec3::*;

/// Offset from the target, m, and relative velocity, m/s, of a returning particle `tau` s
/// after the switch, for switch offset `o` (m), relative velocity `u` (m/s), time scale `t` s.
pub fn return_offset(o: V3, u: V3, tau: f64, t: f64) -> (V3, V3) {
    if !(t > 0.0) || tau >= t {
        return ([0.0; 3], [0.0; 3]);
    }
    let s = (tau / t).max(0.0);
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    // d/dτ = (1/T) d/ds
    let d00 = (6.0 * s2 - 6.0 * s) / t;
    let d10 = 3.0 * s2 - 4.0 * s + 1.0;
    (axpy(scale(o, h00), t * h10, u), axpy(scale(o, d00), d10, u))
}

/// Triggers that activate a strand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triggers {
    /// Activate on contact: a particle within this gap (m) of a trigger collider (None: off).
    pub contact_margin: Option<f64>,
    /// Activate strands with a particle inside this box (lo, hi), m.
    pub region: Option<(V3, V3)>,
    /// Keep a strand active while a particle deviates from its target by more than this, m.
    pub deviation: Option<f64>,
}

/// How strands switch between kinematic and simulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivationParams {
    /// Every strand simulated all the time (no adaptivity).
    pub always_active: bool,
    /// Most strands simulated at once.
    pub max_active: usize,
    /// Seconds without a trigger before an active strand is deactivated.
    pub settle_time: f64,
    /// Return time scale T, s.
    pub return_time: f64,
    /// The triggers.
    pub triggers: Triggers,
    /// Strands are simulated only on frames that end inside this time window (start, end),
    /// s on the simulation's clock, bounds included (to within `WINDOW_SLACK`); on the other
    /// frames none is, and a strand active when the window closes returns analytically
    /// (None: no window).
    pub window: Option<(f64, f64)>,
}

/// Slack of the window's bounds, s: frame times computed as k / fps land on a bound written
/// in decimal.
pub const WINDOW_SLACK: f64 = 1e-9;

impl ActivationParams {
    /// Whether a frame ending at `t` s lies inside the activation window (always without one).
    pub fn window_open(&self, t: f64) -> bool {
        self.window.is_none_or(|(a, b)| t >= a - WINDOW_SLACK && t <= b + WINDOW_SLACK)
    }
}

impl Default for ActivationParams {
    fn default() -> Self {
        ActivationParams {
            always_active: true,
            max_active: usize::MAX,
            settle_time: 0.25,
            return_time: 0.5,
            triggers: Triggers { contact_margin: None, region: None, deviation: None },
            window: None,
        }
    }
}

/// The state of one strand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StrandMode {
    /// On its kinematic target.
    Kinematic,
    /// Simulated; `quiet` s since a trigger last fired.
    Active {
        /// Seconds since the last trigger.
        quiet: f64,
    },
    /// Returning analytically; `since` s after the switch.
    Returning {
        /// Seconds since deactivation.
        since: f64,
    },
}

/// Chooses the strands to simulate this frame: every strand whose trigger fires (priority
/// `score[s]`, smaller first, ties by index) plus active strands not yet settled, at most
/// `max_active` in all, preferring strands already active (so a simulated strand is not cut
/// off mid-motion by a newcomer). `fired[s]`: trigger fired; returns the new active flags.
pub fn select_active(modes: &[StrandMode], fired: &[bool], score: &[f64], p: &ActivationParams) -> Vec<bool> {
    let n = modes.len();
    if p.always_active {
        return vec![true; n];
    }
    let mut cand: Vec<(u8, f64, usize)> = (0..n)
        .filter_map(|s| {
            let active = matches!(modes[s], StrandMode::Active { .. });
            let keep = match modes[s] {
                StrandMode::Active { quiet } => fired[s] || quiet < p.settle_time,
                _ => fired[s],
            };
            keep.then_some((if active { 0 } else { 1 }, score[s], s))
        })
        .collect();
    cand.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut out = vec![false; n];
    for &(_, _, s) in cand.iter().take(p.max_active) {
        out[s] = true;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn return_curve_matches_at_the_switch_and_is_exact_at_t() {
        let (o, u, t) = ([0.01, -0.02, 0.005], [0.3, 0.1, -0.2], 0.5);
        let (h0, d0) = return_offset(o, u, 0.0, t);
        assert!(norm(sub(h0, o)) < 1e-15 && norm(sub(d0, u)) < 1e-12);
        let (h1, d1) = return_offset(o, u, t, t);
        assert_eq!((h1, d1), ([0.0; 3], [0.0; 3]));
        let eps = 1e-7;
        let (hn, dn) = return_offset(o, u, t - eps, t);
        assert!(norm(hn) < 1e-6 && norm(dn) < 1e-5, "continuous into T: {hn:?} {dn:?}");
        // The velocity is the derivative of the offset.
        for tau in [0.05, 0.2, 0.4] {
            let (hp, _) = return_offset(o, u, tau + eps, t);
            let (hm, _) = return_offset(o, u, tau - eps, t);
            let (_, d) = return_offset(o, u, tau, t);
            for k in 0..3 {
                assert!(((hp[k] - hm[k]) / (2.0 * eps) - d[k]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn selection_respects_the_cap_and_prefers_active_strands() {
        let p = ActivationParams { always_active: false, max_active: 2, ..Default::default() };
        let modes = [StrandMode::Kinematic, StrandMode::Active { quiet: 0.0 }, StrandMode::Kinematic, StrandMode::Active { quiet: 1.0 }];
        let fired = [true, false, true, false];
        let score = [0.5, 0.0, 0.1, 0.0];
        let a = select_active(&modes, &fired, &score, &p);
        assert_eq!(a, vec![false, true, true, false]);
        assert_eq!(a.iter().filter(|x| **x).count(), 2);
    }

    #[test]
    fn the_window_holds_its_bounds_and_nothing_outside() {
        let p = ActivationParams { window: Some((0.5, 1.0)), ..Default::default() };
        assert!(p.window_open(0.5) && p.window_open(1.0) && p.window_open(0.75));
        assert!(p.window_open(0.5 - 0.5 * WINDOW_SLACK) && p.window_open(1.0 + 0.5 * WINDOW_SLACK));
        assert!(!p.window_open(0.5 - 1e-6) && !p.window_open(1.0 + 1e-6) && !p.window_open(0.0));
        assert!(ActivationParams::default().window_open(-1e300));
    }
}
