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
//! in t (the curve's keys plus the clamp's crossing times), ℓ has an exact closed form, a sum
//! over the curve's key intervals, so any frame's look is computed alone from the curve, in
//! O(#keys) per particle: frames stay independent and parallel. `k_p = ∞` means no lag (ℓ = u_p).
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

/// The larger and the smaller of two numbers that are not NaN, as one instruction each
/// (`f64::max` and `min` also order NaN, which costs more in a vector loop).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

#[inline(always)]
fn smaller(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// `x` held to `[lo, hi]` (none of them NaN).
#[inline(always)]
fn clamped(x: f64, lo: f64, hi: f64) -> f64 {
    smaller(larger(x, lo), hi)
}

/// e^x for x ≤ 0, within 1e-14 relative (about 3e-308 below x = −708), with no branch, so
/// that a loop over it vectorizes (a libm call does not).
#[inline(always)]
fn exp_nonpositive(x: f64) -> f64 {
    // 1.5·2^52: adding it rounds to an integer held in the low mantissa bits.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let x = clamped(x, -708.0, 0.0);
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    // e^x = 2^n e^r, |r| ≤ ln2 / 2: Taylor to degree 11 (remainder below 1e-14), summed
    // in pairs by powers of r² (Estrin), a shorter dependency chain than Horner's.
    let r = x - n * LN2_HI - n * LN2_LO;
    let (r2, c) = (r * r, |k: f64| 1.0 / k);
    let r4 = r2 * r2;
    let pair = |a: f64, b: f64| a + b * r;
    let low = pair(1.0, 1.0) + pair(0.5, c(6.0)) * r2 + (pair(c(24.0), c(120.0)) + pair(c(720.0), c(5_040.0)) * r2) * r4;
    let high = pair(c(40_320.0), c(362_880.0)) + pair(c(3_628_800.0), c(39_916_800.0)) * r2;
    let p = low + high * (r4 * r4);
    // 2^n from n's bits in t (the higher bits shift out).
    p * f64::from_bits(t.to_bits().wrapping_add(1023) << 52)
}

/// A key interval of the curve (up to the time looked at) on which the water moves.
#[derive(Clone, Copy, Debug)]
struct Ramp {
    /// Start and end of the interval, s (the end cut at the time looked at).
    t0: f64,
    t1: f64,
    /// `scale·C(t0)`.
    a0: f64,
    /// The interval's `dt/da` (s) and `da/dt` (1/s), `a = scale·C`.
    per_a: f64,
    slope: f64,
}

/// What [`lagged`] needs of the curve at one time `t`, the same for every particle.
///
/// With `e = ℓ − u` the lag reads `de/dt = −k e − du/dt`, and `e = 0` before the first key,
/// so `ℓ(t) = u(t) − ∫ e^{−k(t−τ)} u'(τ) dτ`. `u' ` is piecewise constant: on each ramp it
/// is the ramp's slope between the times `a` crosses `level` and `level + 1/scale` (clamped
/// to the ramp), zero elsewhere. A ramp that moves u by `Δu` over `[lo, hi]` contributes
/// `Δu · e^{−k(t−hi)} · (1 − e^{−kΔ})/(kΔ)`, `Δ = hi − lo`: two exponentials per ramp and
/// particle and no branch, whichever piece of the curve the particle's water is on.
struct AtTime {
    t: f64,
    /// The curve's scale (see the module doc).
    scale: f64,
    /// `C(t)`.
    c_at_t: f64,
    ramps: Vec<Ramp>,
}

impl AtTime {
    fn new(curve: &Curve, scale: f64, t: f64) -> AtTime {
        let (ts, vs) = (&curve.times, &curve.values);
        let mut ramps = Vec::with_capacity(ts.len());
        for i in 0..ts.len() - 1 {
            let (t0, t1) = (ts[i] as f64, ts[i + 1] as f64);
            if t0 >= t {
                break;
            }
            let da = scale * (vs[i + 1] as f64 - vs[i] as f64);
            if da != 0.0 {
                ramps.push(Ramp { t0, t1: t1.min(t), a0: scale * vs[i] as f64, per_a: (t1 - t0) / da, slope: da / (t1 - t0) });
            }
        }
        AtTime { t, scale, c_at_t: curve.at(t), ramps }
    }

    /// The water of a particle at `level` at time t.
    #[inline(always)]
    fn water(&self, level: f64) -> f64 {
        clamped(self.scale * (self.c_at_t - level), 0.0, 1.0)
    }

    /// When, within ramp `r`, the water of a particle at `level` moves: from the time
    /// a = scale·C − scale·level crosses 0 or 1 to the time it crosses the other, clamped to the
    /// ramp (an empty interval when it does not move).
    #[inline(always)]
    fn moving(&self, r: &Ramp, level: f64) -> (f64, f64) {
        let at_0 = r.t0 + (self.scale * level - r.a0) * r.per_a;
        let at_1 = at_0 + r.per_a;
        (clamped(smaller(at_0, at_1), r.t0, r.t1), clamped(larger(at_0, at_1), r.t0, r.t1))
    }

    /// What ramp `r` takes off the water of a particle at `level` with speed `k` (finite, ≥ 0).
    #[inline(always)]
    fn lag_of(&self, r: &Ramp, level: f64, k: f64) -> f64 {
        let (lo, hi) = self.moving(r, level);
        self.lag_over(r, lo, hi, k)
    }

    /// The lag term of ramp `r` for a particle whose water moves over [lo, hi] (`moving`).
    #[inline(always)]
    fn lag_over(&self, r: &Ramp, lo: f64, hi: f64, k: f64) -> f64 {
        let d = hi - lo;
        let x = k * d;
        // (1 − e^{−x})/x: its series where 1 − e^{−x} would cancel (relative error below 1e-13
        // either side of the switch).
        let series = 1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)));
        let g = if x < 1e-2 { series } else { (1.0 - exp_nonpositive(-x)) / x };
        d * r.slope * exp_nonpositive(-k * (self.t - hi)) * g
    }

    /// The look of one particle; `k` in 1/s (∞ or NaN: no lag, ≤ 0: never moves).
    fn lagged(&self, level: f64, k: f64) -> f64 {
        let (k, lags) = speed_of(k);
        let mut l = self.water(level);
        for r in &self.ramps {
            l -= lags * self.lag_of(r, level, k);
        }
        l
    }

    /// [`AtTime::lagged`] over a run of particles (at most `RUN`), with AVX2's four lanes
    /// when `avx2` ([`has_avx2`]; the same operations, so the same answers, as two lanes).
    fn lagged_run(&self, avx2: bool, level: &[f32], speed: &[f32], out: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: `avx2` says the CPU has AVX2 (`has_avx2`).
            return unsafe { self.lagged_run_avx2(level, speed, out) };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = avx2;
        self.lagged_run_lanes(level, speed, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn lagged_run_avx2(&self, level: &[f32], speed: &[f32], out: &mut [f32]) {
        self.lagged_run_lanes(level, speed, out)
    }

    /// The run ramp by ramp, so that the loop over particles is the inner one and vectorizes.
    #[inline(always)]
    fn lagged_run_lanes(&self, level: &[f32], speed: &[f32], out: &mut [f32]) {
        let n = out.len();
        let (mut lv, mut k, mut lags, mut l) = ([0f64; RUN], [0f64; RUN], [0f64; RUN], [0f64; RUN]);
        for i in 0..n {
            lv[i] = level[i] as f64;
            (k[i], lags[i]) = speed_of(speed[i] as f64);
            l[i] = self.water(lv[i]);
        }
        for r in &self.ramps {
            // A ramp that moves no particle's water in the run (water below them all, or
            // above their bands throughout) adds exactly zero to each: skip its exponentials.
            // (NaN counts as moving.)
            let (mut lo, mut hi) = ([0f64; RUN], [0f64; RUN]);
            let mut moves = false;
            for i in 0..n {
                (lo[i], hi[i]) = self.moving(r, lv[i]);
                moves |= !(hi[i] <= lo[i]);
            }
            if !moves {
                continue;
            }
            for i in 0..n {
                l[i] -= lags[i] * self.lag_over(r, lo[i], hi[i], k[i]);
            }
        }
        for i in 0..n {
            out[i] = clamped(l[i], 0.0, 1.0) as f32;
        }
    }
}

/// Whether this CPU runs AVX2 code.
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Particles per run of [`AtTime::lagged_run`].
const RUN: usize = 256;

/// A speed as the lag formula takes it: (finite k ≥ 0, 1), or (0, 0) for no lag.
#[inline(always)]
fn speed_of(k: f64) -> (f64, f64) {
    if k.is_finite() {
        (k.max(0.0), 1.0)
    } else {
        (0.0, 0.0)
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
    let avx2 = has_avx2();
    out.par_chunks_mut(RUN).zip(level.par_chunks(RUN).zip(speed.par_chunks(RUN))).with_min_len(16).for_each(|(o, (lv, k))| {
        at.lagged_run(avx2, lv, k, o);
    });
}

/// Levels of zero for [`lagged_wetness_regions`]: a region's curve is the wetness itself.
static ZERO_LEVELS: [f32; RUN] = [0.0; RUN];

/// [`lagged_wetness`] with one wetness curve per body region (`level` 0, `scale` 1): particle
/// p follows `curves[region[p]]` at `speed[p]` (1/s; ∞: no lag). `region` #P indexes
/// `curves`; `speed` #P; writes `out` #P ∈ [0, 1]. Each run of particles is cut where the
/// region changes (a strand's particles share one), so the vectorized run does the work.
pub fn lagged_wetness_regions(curves: &[Curve], region: &[u32], speed: &[f32], t: f64, out: &mut [f32]) {
    assert_eq!(region.len(), out.len(), "one region per particle");
    assert_eq!(speed.len(), out.len(), "one speed per particle");
    assert!(region.iter().all(|&r| (r as usize) < curves.len()), "a region index past the curves");
    let at: Vec<AtTime> = curves.iter().map(|c| AtTime::new(c, 1.0, t)).collect();
    let avx2 = has_avx2();
    out.par_chunks_mut(RUN).zip(region.par_chunks(RUN).zip(speed.par_chunks(RUN))).with_min_len(16).for_each(|(o, (rg, k))| {
        let mut a = 0;
        while a < o.len() {
            let r = rg[a];
            let b = a + rg[a..].iter().position(|&x| x != r).unwrap_or(o.len() - a);
            at[r as usize].lagged_run(avx2, &ZERO_LEVELS[..b - a], &k[a..b], &mut o[a..b]);
            a = b;
        }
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
        // Rising with a flat stretch, and rising then receding below the start.
        let rising = Curve { times: vec![0.0, 1.0, 1.5, 2.0], values: vec![0.0, 0.6, 0.6, 1.2] };
        let receding = Curve { times: vec![0.2, 0.9, 1.6, 2.4], values: vec![0.3, 1.1, 1.1, -0.2] };
        for water in [&rising, &receding] {
            for &(level, k) in &[(0.1, 2.0), (0.5, 0.7), (0.9, 8.0), (-0.2, 3.0), (0.45, 0.0)] {
                for &t in &[0.1, 0.3, 1.0, 1.7, 2.0, 3.0] {
                    let a = lagged(water, 5.0, level, k, t);
                    let b = integrate(water, 5.0, level, k, t);
                    assert!((a - b).abs() < 1e-5, "level {level} k {k} t {t}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn the_branch_free_exponential_matches_libm() {
        let mut x = 0.0f64;
        while x > -720.0 {
            let (a, b) = (exp_nonpositive(x), x.exp());
            assert!((a - b).abs() <= 1e-14 * b || x < -708.0 && a < 4e-308, "x {x}: {a} vs {b}");
            x = x * 1.01 - 1e-3;
        }
        for x in [-0.0, -1e-300, -f64::MIN_POSITIVE, -0.5 * std::f64::consts::LN_2] {
            assert!((exp_nonpositive(x) - x.exp()).abs() <= 1e-14 * x.exp(), "x {x}");
        }
        for x in [-1e6, f64::NEG_INFINITY] {
            assert!(exp_nonpositive(x) < 4e-308, "x {x}");
        }
    }

    #[test]
    fn every_particle_of_a_run_gets_its_own_closed_form() {
        let water = Curve { times: vec![0.2, 0.9, 1.6, 2.4], values: vec![0.3, 1.1, 1.1, -0.2] };
        let p = 3 * RUN + 17;
        let level: Vec<f32> = (0..p).map(|i| -0.4 + 1.8 * ((i * 37) % p) as f32 / p as f32).collect();
        let specials = [f32::INFINITY, f32::NAN, 0.0, -2.0, 1e-12, 1e6];
        let speed: Vec<f32> = (0..p).map(|i| if i % 11 == 0 { specials[i / 11 % 6] } else { 0.05 + (i % 97) as f32 * 0.2 }).collect();
        for t in [0.0, 0.5, 1.2, 2.0, 3.5] {
            let mut out = vec![-1f32; p];
            lagged_wetness(&water, 2.5, &level, &speed, t, &mut out);
            // The portable lanes give what the dispatched run (AVX2 where the CPU has it) gives.
            let at = AtTime::new(&water, 2.5, t);
            let mut lanes = vec![-1f32; RUN];
            at.lagged_run_lanes(&level[..RUN], &speed[..RUN], &mut lanes);
            assert_eq!(&lanes[..], &out[..RUN], "t {t}: portable lanes against the dispatched run");
            for i in 0..p {
                let want = lagged(&water, 2.5, level[i] as f64, speed[i] as f64, t).clamp(0.0, 1.0) as f32;
                assert_eq!(out[i], want, "t {t} particle {i} (level {}, speed {})", level[i], speed[i]);
            }
        }
    }

    #[test]
    fn runs_the_water_does_not_move_match_the_closed_form() {
        // Sorted levels, so that whole runs lie above the water (never wet), below it (wet
        // throughout a ramp) or in its band: a run whose water does not move skips the ramp.
        let water = Curve { times: vec![0.0, 1.0, 2.0], values: vec![-0.2, 0.6, 1.3] };
        let p = 6 * RUN + 5;
        let level: Vec<f32> = (0..p).map(|i| -0.5 + 2.5 * i as f32 / p as f32).collect();
        let speed: Vec<f32> = (0..p).map(|i| [0.7, 3.0, f32::INFINITY, 0.0][i % 4]).collect();
        for t in [0.5, 1.0, 1.7, 3.0] {
            let mut out = vec![-1f32; p];
            lagged_wetness(&water, 4.0, &level, &speed, t, &mut out);
            for i in 0..p {
                let want = lagged(&water, 4.0, level[i] as f64, speed[i] as f64, t).clamp(0.0, 1.0) as f32;
                assert_eq!(out[i], want, "t {t} particle {i} (level {}, speed {})", level[i], speed[i]);
            }
            // Some runs dry and some wet throughout.
            assert!(out[p - RUN..].iter().all(|&w| w == 0.0), "t {t}: the top run is dry");
            assert!(t < 1.0 || out[..RUN].iter().all(|&w| w > 0.0), "t {t}: the bottom run is wet");
        }
    }

    #[test]
    fn each_region_follows_its_own_curve() {
        let curves = [
            Curve { times: vec![0.0, 2.0], values: vec![0.0, 1.0] },
            Curve { times: vec![0.5, 1.0, 3.0], values: vec![1.0, 0.2, 0.6] },
            Curve { times: vec![0.0], values: vec![0.25] },
        ];
        let p = 2 * RUN + 31;
        // Regions in runs of varying length, crossing the RUN boundaries.
        let region: Vec<u32> = (0..p).map(|i| ((i / 7 + i / 100) % 3) as u32).collect();
        let speed: Vec<f32> = (0..p).map(|i| [f32::INFINITY, 1.5, 6.0][i % 3]).collect();
        for t in [0.0, 0.7, 1.25, 2.5, 4.0] {
            let mut out = vec![-1f32; p];
            lagged_wetness_regions(&curves, &region, &speed, t, &mut out);
            for i in 0..p {
                let want = lagged(&curves[region[i] as usize], 1.0, 0.0, speed[i] as f64, t).clamp(0.0, 1.0) as f32;
                assert_eq!(out[i], want, "t {t} particle {i} (region {}, speed {})", region[i], speed[i]);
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
