//! Sources of water (a pour): a nozzle that makes water while its time window is open.
//!
//! A nozzle is a disc of radius r at `center` facing along its velocity v, given two cells of
//! thickness on the grid: the region of points within r of the axis through `center` along v
//! and within h of the disc's plane, its upstream face rounded by a half ball of radius r. Each substep inside the window, before the interface
//! moves: the region becomes water (φ ← min(φ, φ_nozzle)), the faces of its cells take v, the
//! air markers the new water covers are dropped and its cells are topped up with water
//! markers. The interface advection then carries the nozzle's water out at v, and the region's
//! trailing side, refilled at the next substep, is what the nozzle emits:
//! rate = |v| π r² (m³/s), the volume a jet of the nozzle's cross-section carries at its
//! speed. The first substep also fills the region itself (π r² · 2h + 2/3 π r³), released
//! with the rest when the window closes. What the region loses to the level set's numerical
//! diffusion within a substep is refilled too: measured, a nozzle emits 9 % (2 cells in
//! radius) to 18 % (4 cells) more than rate × time plus its own volume, and the jet loses
//! 27-47 % of rate × time again (the volume budget's unexplained remainder; the volume
//! correction returns it). A nozzle emits only
//! where the water it makes can leave into air: a submerged one pushes water at v but adds none.
use rayon::prelude::*;

use super::grid::{sample, FaceField, MacGrid};
use super::particles::{ParticleParams, Particles};

/// A pour: a nozzle emitting water at a velocity over a time window (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Source {
    /// Centre of the nozzle's disc, m.
    pub center: [f64; 3],
    /// Radius of the disc, m.
    pub radius: f64,
    /// Velocity of the water leaving it, m/s (non-zero: it also orients the disc).
    pub velocity: [f64; 3],
    /// Simulated time the nozzle opens, s (inclusive).
    pub start: f64,
    /// Simulated time it closes, s (exclusive; may be +∞).
    pub end: f64,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Source {
    /// A nozzle of `radius` m at `center` m emitting at `velocity` m/s while start ≤ t < end
    /// (s); an error names the first bad value.
    pub fn new(center: [f64; 3], radius: f64, velocity: [f64; 3], start: f64, end: f64) -> Result<Source, String> {
        if !center.iter().all(|x| x.is_finite()) {
            return Err(format!("position: expected finite coordinates in m, got {center:?}"));
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(format!("radius: expected a positive radius in m, got {radius}"));
        }
        let speed = norm(velocity);
        if !(speed > 0.0 && speed.is_finite()) {
            return Err(format!("velocity: expected a non-zero finite vector in m/s (the pour's direction), got {velocity:?}"));
        }
        if !start.is_finite() || !(end > start) {
            return Err(format!("end: expected a time after start ({start} s), got {end}"));
        }
        Ok(Source { center, radius, velocity, start, end })
    }

    /// The nozzle that emits `rate` m³/s along `direction` (any non-zero length): its speed
    /// is rate / (π r²).
    pub fn with_rate(center: [f64; 3], radius: f64, direction: [f64; 3], rate: f64, start: f64, end: f64) -> Result<Source, String> {
        if !(rate > 0.0 && rate.is_finite()) {
            return Err(format!("rate: expected a positive rate in m³/s, got {rate}"));
        }
        let s = Source::new(center, radius, direction, start, end)?;
        let k = rate / (std::f64::consts::PI * radius * radius) / norm(direction);
        Ok(Source { velocity: direction.map(|x| x * k), ..s })
    }

    /// The volume it emits per second, m³/s: |v| π r².
    pub fn rate(&self) -> f64 {
        norm(self.velocity) * std::f64::consts::PI * self.radius * self.radius
    }

    /// Whether the window is open at time `t` s.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }

    /// Signed distance (m, negative inside) from `p` to the nozzle's region of half-thickness
    /// `half` m: a capped cylinder about the axis along the velocity, its upstream face rounded
    /// by a half ball of radius r. (A square rim there, refilled every substep, is what the
    /// reinitialization rounds off; measured on a 0.05 m³/s pour into a closed tank, the half
    /// ball halves the jet's unexplained loss with a nozzle 2 cells in radius, -96 % to -47 %
    /// of rate × time, and lowers it with 4 cells, -38 % to -27 %.)
    pub fn distance(&self, p: [f64; 3], half: f64) -> f64 {
        let s = norm(self.velocity);
        let d = self.velocity.map(|x| x / s);
        let q: [f64; 3] = std::array::from_fn(|a| p[a] - self.center[a]);
        let axial = q[0] * d[0] + q[1] * d[1] + q[2] * d[2];
        let radial = norm(std::array::from_fn(|a| q[a] - axial * d[a]));
        let (dr, da) = (radial - self.radius, axial.abs() - half);
        let disc = dr.max(da).min(0.0) + (dr.max(0.0).powi(2) + da.max(0.0).powi(2)).sqrt();
        // The ball's centre on the upstream face (axial = -half: upstream is against v).
        let cap = norm(std::array::from_fn(|a| q[a] + half * d[a])) - self.radius;
        disc.min(cap)
    }

    /// The cells (i, j, k ranges, inclusive-exclusive) that can hold points of the region.
    fn cell_box(&self, grid: &MacGrid) -> [(usize, usize); 3] {
        let reach = 2.0 * self.radius + 3.0 * grid.h;
        std::array::from_fn(|a| {
            let lo = ((self.center[a] - reach - grid.origin[a]) / grid.h).floor().max(0.0) as usize;
            let hi = (((self.center[a] + reach - grid.origin[a]) / grid.h).ceil().max(0.0) as usize).min(grid.dims[a]);
            (lo.min(grid.dims[a]), hi)
        })
    }

    /// Applies the nozzle once (see the module doc): `phi` #cells m, `vel` the faces,
    /// `markers` the marker particles and their seeding settings when the solver has them,
    /// `round` varies the new markers' positions from substep to substep. Returns the cells it
    /// made water in.
    pub fn apply(&self, grid: &MacGrid, phi: &mut [f64], vel: &mut FaceField, markers: Option<(&mut Particles, &ParticleParams)>, round: u64) -> usize {
        let half = grid.h;
        let b = self.cell_box(grid);
        // φ ← min(φ, φ_nozzle) round the region too, not only inside it: the new surface then
        // lies at the region's boundary, where the distance puts it.
        let mut cells = Vec::new();
        for k in b[2].0..b[2].1 {
            for j in b[1].0..b[1].1 {
                for i in b[0].0..b[0].1 {
                    let (c, d) = (grid.idx(i, j, k), self.distance(grid.center([i, j, k]), half));
                    phi[c] = phi[c].min(d);
                    if d < 0.0 {
                        cells.push(c);
                    }
                }
            }
        }
        // The faces of the region's cells, except those on the domain's walls.
        for &c in &cells {
            let q = grid.ijk(c);
            for a in 0..3 {
                let d = grid.face_dims(a);
                for side in 0..2 {
                    let mut f = q;
                    f[a] += side;
                    if f[a] == 0 || f[a] == grid.dims[a] {
                        continue;
                    }
                    vel.u[a][super::grid::lidx(d, f[0], f[1], f[2])] = self.velocity[a];
                }
            }
        }
        if let Some((p, params)) = markers {
            self.renew_markers(grid, phi, p, params, &cells, round);
        }
        cells.len()
    }

    /// Drops the air markers inside the new water (they would carve it away as escaped
    /// particles) and tops the region's cells up to `per_cell` water markers, placed by the
    /// R3 low-discrepancy sequence (Roberts 2018) where φ < -0.1 h, radius clamp(-φ, 0.1 h, 0.5 h).
    fn renew_markers(&self, grid: &MacGrid, phi: &[f64], p: &mut Particles, params: &ParticleParams, cells: &[usize], round: u64) {
        let (h, o) = (grid.h, grid.lattice_origin(None));
        let phi_at = |x: [f64; 3]| sample(phi, grid.dims, o, h, x);
        let b = self.cell_box(grid);
        let cell_of = |x: [f64; 3]| -> Option<usize> {
            let q: [usize; 3] = std::array::from_fn(|a| (((x[a] - grid.origin[a]) / h).floor().max(0.0) as usize).min(grid.dims[a] - 1));
            (0..3).all(|a| q[a] >= b[a].0 && q[a] < b[a].1).then(|| grid.idx(q[0], q[1], q[2]))
        };
        let near: Vec<Option<usize>> = p.pos.par_iter().with_min_len(1024).map(|&x| cell_of(x)).collect();
        let keep: Vec<bool> = (0..p.len()).into_par_iter().with_min_len(1024).map(|i| near[i].is_none() || p.sign[i] < 0.0 || phi_at(p.pos[i]) >= 0.0).collect();
        let mut count = std::collections::HashMap::new();
        for i in 0..p.len() {
            if let (true, Some(c)) = (keep[i], near[i]) {
                *count.entry(c).or_insert(0usize) += 1;
            }
        }
        if keep.iter().any(|k| !k) {
            p.retain(&keep);
        }
        // R3: x_n = frac(0.5 + n α), α = (1/g, 1/g², 1/g³), g the plastic number's 3D analogue.
        let g = 1.220_744_084_605_759_5_f64;
        let alpha = [1.0 / g, 1.0 / (g * g), 1.0 / (g * g * g)];
        for &c in cells {
            let have = count.get(&c).copied().unwrap_or(0);
            let q = grid.ijk(c);
            for n in have..params.per_cell {
                let idx = (round % 4096) * 4096 + (c as u64 % 4096) * 64 + n as u64;
                let x: [f64; 3] = std::array::from_fn(|a| grid.origin[a] + h * (q[a] as f64 + (0.5 + idx as f64 * alpha[a]).fract()));
                let f = phi_at(x);
                if f < -0.1 * h {
                    p.pos.push(x);
                    p.sign.push(-1.0);
                    p.radius.push((-f).clamp(0.1 * h, 0.5 * h));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::water::grid::Wall;
    use crate::water::solver::{WaterParams, WaterSolver};

    #[test]
    fn rate_and_velocity_relate_through_the_nozzle_area() {
        let s = Source::with_rate([0.0; 3], 0.1, [0.0, -2.0, 0.0], 0.05, 0.0, 1.0).unwrap();
        assert!((s.rate() - 0.05).abs() < 1e-15);
        assert!((s.velocity[1] + 0.05 / (std::f64::consts::PI * 0.01)).abs() < 1e-12 && s.velocity[0] == 0.0);
        assert!(Source::new([0.0; 3], -0.1, [0.0, -1.0, 0.0], 0.0, 1.0).unwrap_err().starts_with("radius"));
        assert!(Source::new([0.0; 3], 0.1, [0.0; 3], 0.0, 1.0).unwrap_err().starts_with("velocity"));
        assert!(Source::new([0.0; 3], 0.1, [0.0, -1.0, 0.0], 1.0, 0.5).unwrap_err().starts_with("end"));
        // The region: within r of the axis and h of the disc's plane.
        // The region: within r of the axis and h of the disc's plane, and the half ball upstream
        // (+y: the water flows down).
        assert!(s.distance([0.05, -0.04, 0.0], 0.05) < 0.0 && s.distance([0.05, -0.06, 0.0], 0.05) > 0.0);
        assert!((s.distance([0.3, 0.0, 0.0], 0.05) - 0.2).abs() < 1e-12);
        assert!((s.distance([0.0, 0.2, 0.0], 0.05) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn a_pour_into_a_closed_tank_adds_what_the_budget_books_and_the_correction_keeps_it() {
        // A 0.4 x 0.6 x 0.4 m closed tank (h = 0.025 m), water 0.15 m deep; a nozzle of radius
        // 0.1 m (4 cells) at 0.45 m pours 0.05 m³/s straight down from 0.1 s to 0.39 s; the run
        // goes on to 0.5 s. Without and with the volume correction.
        let run = |correction: bool| {
            let g = MacGrid::new([16, 24, 16], 0.025, [0.0; 3]);
            let phi: Vec<f64> = g.centers().iter().map(|p| p[1] - 0.15).collect();
            let mut w = WaterSolver::new(g, [Wall::Closed; 6], phi, WaterParams { volume_correction: correction, ..Default::default() });
            w.sources.push(Source::with_rate([0.2, 0.45, 0.2], 0.1, [0.0, -1.0, 0.0], 0.05, 0.1, 0.39).unwrap());
            let v0 = w.volume();
            let (mut sources, mut unexplained, mut correction, mut outside) = (0.0, 0.0, 0.0, 0.0);
            for f in 0..12 {
                let r = w.advance(1.0 / 24.0);
                sources += r.volume.sources;
                unexplained += r.volume.unexplained();
                correction += r.volume.correction;
                if f < 2 || f >= 10 {
                    outside += r.volume.sources; // frames ending by 0.083 s or starting after 0.41 s
                }
            }
            (w.volume() - v0, sources, unexplained, correction, outside)
        };
        let (rate_time, nozzle) = (0.05 * 0.29, std::f64::consts::PI * (0.01 * 0.05 + 2.0 / 3.0 * 0.001));
        for correction in [false, true] {
            let (gained, sources, unexplained, corrected, outside) = run(correction);
            assert_eq!(outside, 0.0, "nothing outside the window");
            // What it emits: rate × time and its own volume, and what it refills of the
            // diffusion at the nozzle (measured 15-18 %).
            assert!(sources > rate_time + 0.9 * nozzle && sources < 1.3 * (rate_time + nozzle), "sources {sources} m³, rate × time {rate_time}");
            // The causes explain the change: the budget books the sources.
            assert!((gained - (sources + corrected + unexplained)).abs() < 1e-9 * gained.abs().max(1e-3), "{gained} vs {sources} + {corrected} + {unexplained}");
            if correction {
                assert!((gained - sources).abs() < 0.03 * sources, "the correction keeps the poured water: {gained} vs {sources}");
            }
        }
    }
}
