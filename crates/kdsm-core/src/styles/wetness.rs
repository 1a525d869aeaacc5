//! Wetness over time and the lag of the look behind it (the interpolation speed).
//!
//! The water is a piecewise-linear curve `C(t)` (keys `times`, s, and `values`), held
//! constant outside its keys: a wetness over time (`C` ∈ [0, 1]) or a water line height (m).
//! A particle p sees the water `u_p(t) = clamp(scale · (C(t) − level_p), 0, 1)`: with a
//! height curve, `level_p` the particle's rest height and `1/scale` the wetting band (m),
//! that is a rising water line; with `level_p = 0`, `scale = 1`, a wetness curve.
//!
//! The particle's look follows its water with a first-order lag of speed `k_p` (1/s):
//! `dℓ/dt = k_p (u_p − ℓ)`, `ℓ = u_p` before the first key. Because `u_p` is piecewise linear
//! in t (the curve's keys plus the clamp's crossing times), ℓ has an exact closed form on each
//! piece, so any frame's look is computed alone from the curve, in O(#keys) per particle:
//! frames stay independent and parallel. `k_p = ∞` means no lag (ℓ = u_p).
use rayon::prelude::*;

/// A piecewise-linear curve over time, held constant before the first and after the last key.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Key times, s, strictly increasing, at least one.
    pub times: Vec<f32>,
    /// Values at the keys (wetness, or water-line height in m).
    pub values: Vec<f32>,
}

impl Curve {
    /// The curve's value at `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        let (ts, vs) = (&self.times, &self.values);
        let n = ts.len();
        if t <= ts[0] as f64 {
            return vs[0] as f64;
        }
        if t >= ts[n - 1] as f64 {
            return vs[n - 1] as f64;
        }
        let i = ts.partition_point(|&x| (x as f64) <= t) - 1;
        let (t0, t1) = (ts[i] as f64, ts[i + 1] as f64);
        let f = (t - t0) / (t1 - t0);
        vs[i] as f64 + f * (vs[i + 1] as f64 - vs[i] as f64)
    }

    /// Whether the curve is usable: as many values as times, at least one key, finite,
    /// strictly increasing times.
    pub fn is_valid(&self) -> bool {
        !self.times.is_empty()
            && self.times.len() == self.values.len()
            && self.times.iter().chain(&self.values).all(|x| x.is_finite())
            && self.times.windows(2).all(|w| w[1] > w[0])
    }
}

/// The look after following a linear input from `u0` to `u1` over `dt` s at speed `k` (1/s),
/// starting at `l0`: `u1 − (u1 − u0)(1 − e)/(k dt) + (l0 − u0) e`, `e = exp(−k dt)`.
#[inline]
fn follow(l0: f64, u0: f64, u1: f64, dt: f64, k: f64) -> f64 {
    if !(dt > 0.0) {
        return l0;
    }
    if !k.is_finite() {
        return u1;
    }
    if l0 == u0 && u0 == u1 {
        // At rest on a constant input (dry before the water arrives, or soaked): no motion,
        // exactly what the formula gives, without its exponential.
        return l0;
    }
    let x = k * dt;
    if !(x > 0.0) {
        return l0;
    }
    let e = (-x).exp();
    if u0 == u1 {
        return u0 + (l0 - u0) * e;
    }
    // (1 − e)/x: its series where 1 − e would cancel (relative error below 1e-13 either side
    // of the switch), else directly.
    let g = if x < 1e-2 { 1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0))) } else { (1.0 - e) / x };
    u1 - (u1 - u0) * g + (l0 - u0) * e
}

/// The look followed along consecutive pieces of the input, with runs of constant input
/// merged into one piece (one exponential for, say, "soaked since the water passed").
struct Lag {
    l: f64,
    k: f64,
    /// A run of constant input `hold_u` lasting `hold` s, not yet applied.
    hold_u: f64,
    hold: f64,
}

impl Lag {
    fn flush(&mut self) {
        if self.hold > 0.0 {
            self.l = follow(self.l, self.hold_u, self.hold_u, self.hold, self.k);
            self.hold = 0.0;
        }
    }

    /// A piece of input from `u0` to `u1` over `dt` s.
    fn piece(&mut self, u0: f64, u1: f64, dt: f64) {
        if !(dt > 0.0) {
            return;
        }
        if u0 == u1 {
            if self.hold > 0.0 && u0 != self.hold_u {
                self.flush();
            }
            self.hold_u = u0;
            self.hold += dt;
        } else {
            self.flush();
            self.l = follow(self.l, u0, u1, dt, self.k);
        }
    }

    fn finish(mut self) -> f64 {
        self.flush();
        self.l
    }
}

/// What [`lagged`] needs of the curve at one time `t`, the same for every particle: the
/// curve's pieces up to `t` (their end values looked up once, not per particle).
struct AtTime {
    t: f64,
    /// The curve's scale (see the module doc).
    scale: f64,
    t_start: f64,
    v0: f64,
    /// `C(t)`, for the no-lag case.
    c_at_t: f64,
    /// (t0, t1, C(t0), C(t1), dt/da) of each key interval up to `t`: da/dt the slope of
    /// scale·C there (0 where it is flat).
    segments: Vec<(f64, f64, f64, f64, f64)>,
    /// Past the last key: (t − t_end, the last value) to relax toward.
    relax: Option<(f64, f64)>,
    /// The largest value of the curve on [t_start, t].
    c_max: f64,
}

impl AtTime {
    fn new(curve: &Curve, scale: f64, t: f64) -> AtTime {
        let ts = &curve.times;
        let mut segments = Vec::with_capacity(ts.len());
        let mut relax = true;
        for i in 0..ts.len() - 1 {
            let (t0, t1) = (ts[i] as f64, (ts[i + 1] as f64).min(t));
            if t1 <= t0 {
                break;
            }
            let (c0, c1) = (curve.values[i] as f64, curve.at(t1));
            let da = scale * (c1 - c0);
            segments.push((t0, t1, c0, c1, if da != 0.0 { (t1 - t0) / da } else { 0.0 }));
            if ts[i + 1] as f64 >= t {
                relax = false;
                break;
            }
        }
        let v0 = curve.values[0] as f64;
        let c_max = segments.iter().fold(v0, |m, s| m.max(s.2).max(s.3));
        let last = *curve.values.last().unwrap() as f64;
        AtTime {
            t,
            scale,
            t_start: ts[0] as f64,
            v0,
            c_at_t: curve.at(t),
            segments,
            relax: relax.then(|| (t - *ts.last().unwrap() as f64, last)),
            c_max: c_max.max(if relax { last } else { c_max }),
        }
    }

    fn lagged(&self, level: f64, k: f64) -> f64 {
        let scale = self.scale;
        let u = |c: f64| (scale * (c - level)).clamp(0.0, 1.0);
        let l = u(self.v0);
        if self.t <= self.t_start || !k.is_finite() {
            return if k.is_finite() { l } else { u(self.c_at_t) };
        }
        if scale > 0.0 && scale * (self.c_max - level) <= 0.0 && l == 0.0 {
            // The water never reached this particle: every piece is at rest at 0.
            return l;
        }
        let mut lag = Lag { l, k: k.max(0.0), hold_u: 0.0, hold: 0.0 };
        for &(t0, t1, c0, c1, per_a) in &self.segments {
            // a = scale·(C − level) is linear on [t0, t1]; u = clamp(a, 0, 1) is linear
            // between the times a crosses 0 and 1, where u is exactly 0 or 1.
            let a0 = scale * (c0 - level);
            let a1 = scale * (c1 - level);
            if a1 == a0 || !(t1 > t0) {
                lag.piece(a0.clamp(0.0, 1.0), a1.clamp(0.0, 1.0), t1 - t0);
                continue;
            }
            let at = |a: f64| t0 + (a - a0) * per_a;
            // The crossings inside (t0, t1), in time order, each with u there.
            let (first, second) = if a1 > a0 { ((0.0, at(0.0)), (1.0, at(1.0))) } else { ((1.0, at(1.0)), (0.0, at(0.0))) };
            let (mut ta, mut ua) = (t0, a0.clamp(0.0, 1.0));
            for (u, tc) in [first, second] {
                if tc > ta && tc < t1 {
                    lag.piece(ua, u, tc - ta);
                    (ta, ua) = (tc, u);
                }
            }
            lag.piece(ua, a1.clamp(0.0, 1.0), t1 - ta);
        }
        if let Some((dt, last)) = self.relax {
            // Past the last key the water is constant: relax toward it.
            let ue = u(last);
            lag.piece(ue, ue, dt);
        }
        lag.finish()
    }
}

/// The lagged look ℓ at time `t` (s) of a particle with water `clamp(scale·(C − level), 0, 1)`
/// and speed `k` (1/s; ∞: no lag, ≤ 0: the look never moves from its start).
pub fn lagged(curve: &Curve, scale: f64, level: f64, k: f64, t: f64) -> f64 {
    AtTime::new(curve, scale, t).lagged(level, k)
}

/// [`lagged`] for every particle: `level` #P and `speed` #P (1/s); writes `out` #P ∈ [0, 1].
pub fn lagged_wetness(curve: &Curve, scale: f32, level: &[f32], speed: &[f32], t: f64, out: &mut [f32]) {
    assert_eq!(level.len(), out.len(), "one level per particle");
    assert_eq!(speed.len(), out.len(), "one speed per particle");
    let at = AtTime::new(curve, scale as f64, t);
    out.par_iter_mut().with_min_len(4096).zip(level.par_iter().zip(speed.par_iter())).for_each(|(o, (&lv, &k))| {
        *o = at.lagged(lv as f64, k as f64).clamp(0.0, 1.0) as f32;
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward Euler with tiny steps, the reference for the closed form.
    fn integrate(curve: &Curve, scale: f64, level: f64, k: f64, t: f64) -> f64 {
        let u = |tt: f64| (scale * (curve.at(tt) - level)).clamp(0.0, 1.0);
        let t0 = curve.times[0] as f64;
        let mut l = u(t0);
        let n = 200_000;
        let h = (t - t0) / n as f64;
        for i in 0..n {
            let tt = t0 + i as f64 * h;
            // Midpoint for second-order accuracy.
            let lm = l + 0.5 * h * k * (u(tt) - l);
            l += h * k * (u(tt + 0.5 * h) - lm);
        }
        l
    }

    #[test]
    fn closed_form_matches_integration_through_clamps_and_keys() {
        let water = Curve { times: vec![0.0, 1.0, 1.5, 2.0], values: vec![0.0, 0.6, 0.6, 1.2] };
        for &(level, k) in &[(0.1, 2.0), (0.5, 0.7), (0.9, 8.0), (-0.2, 3.0)] {
            for &t in &[0.3, 1.0, 1.7, 2.0, 3.0] {
                let a = lagged(&water, 5.0, level, k, t);
                let b = integrate(&water, 5.0, level, k, t);
                assert!((a - b).abs() < 1e-5, "level {level} k {k} t {t}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn faster_speed_follows_rising_water_more_closely() {
        let water = Curve { times: vec![0.0, 2.0], values: vec![0.0, 1.0] };
        for &t in &[0.5, 1.0, 1.5, 2.0, 2.5] {
            let u = (water.at(t)).clamp(0.0, 1.0);
            let mut prev = -1.0;
            for &k in &[0.0, 0.5, 1.0, 2.0, 8.0, f64::INFINITY] {
                let l = lagged(&water, 1.0, 0.0, k, t);
                assert!(l >= prev - 1e-12 && l <= u + 1e-12, "t {t} k {k}: {l} (prev {prev}, water {u})");
                prev = l;
            }
            assert_eq!(lagged(&water, 1.0, 0.0, f64::INFINITY, t), u);
        }
    }
}
