//! The style ramp: wetness w ∈ [0, 1] → weights of the styles along it.
//!
//! Styles sit at increasing knots `k_0 < k_1 < … < k_{S−1}` (default dry 0, sagged 0.5,
//! matted 1). Below `k_0` the weight is all on style 0, above `k_{S−1}` all on the last, and
//! between `k_s` and `k_{s+1}` it moves linearly from style s to style s + 1. At most two
//! styles have non-zero weight, so a blend costs two reconstructions per particle.

/// Style `s` and the fraction `t ∈ [0, 1)` of the weight on style `s + 1` at wetness `w`:
/// weights `α_s = 1 − t`, `α_{s+1} = t`, all others 0. `t` is exactly 0 at and beyond the
/// end knots and on every knot. `knots` must be non-empty and strictly increasing.
#[inline]
pub fn ramp(knots: &[f32], w: f32) -> (usize, f32) {
    let last = knots.len() - 1;
    if !(w > knots[0]) {
        return (0, 0.0); // also NaN
    }
    if w >= knots[last] {
        return (last, 0.0);
    }
    // Few styles: a linear scan beats a binary search.
    let mut s = 0;
    while w >= knots[s + 1] {
        s += 1;
    }
    (s, (w - knots[s]) / (knots[s + 1] - knots[s]))
}

/// Whether `knots` is a usable ramp (non-empty, finite, strictly increasing).
pub fn valid_knots(knots: &[f32]) -> bool {
    !knots.is_empty() && knots.iter().all(|k| k.is_finite()) && knots.windows(2).all(|w| w[1] > w[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_knots_are_exact_and_the_middle_is_linear() {
        let k = [0.0, 0.5, 1.0];
        assert_eq!(ramp(&k, 0.0), (0, 0.0));
        assert_eq!(ramp(&k, -1.0), (0, 0.0));
        assert_eq!(ramp(&k, 0.5), (1, 0.0));
        assert_eq!(ramp(&k, 1.0), (2, 0.0));
        assert_eq!(ramp(&k, 7.0), (2, 0.0));
        assert_eq!(ramp(&k, 0.25), (0, 0.5));
        let (s, t) = ramp(&k, 0.875);
        assert_eq!(s, 1);
        assert!((t - 0.75).abs() < 1e-6);
        assert!(valid_knots(&k) && !valid_knots(&[0.0, 0.0]) && !valid_knots(&[]));
    }
}
