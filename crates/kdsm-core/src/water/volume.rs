//! Volume bookkeeping of the water: where each step's change of the water volume (outside
//! solids, `level_set::water_volume`) comes from, by phase of the step and by cause, and the
//! optional volume correction (a divergence source proportional to the measured volume
//! error, Kim et al. 2007, "Practical animation of turbulent splashing water", §4).
//!
//! Phases add up to the change: solid (new solids set between frames, and φ's extension into
//! them), φ advection, the marker particles' corrections, reinitialization. Causes add up to
//! the same change: sources (none in this solver), outflow through open walls, the
//! correction's source, and the unexplained remainder (what the numerics lost or gained).
use rayon::prelude::*;

use super::grid::{lidx, FaceField, MacGrid, Wall, Walls};
use super::level_set::inside_fraction;

/// Changes of the water volume, m³ (positive: water gained), over a step or a frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct VolumeBudget {
    /// Phase: setting new solids (water they cover or uncover) and extending φ into them.
    pub solid: f64,
    /// Phase: advection of φ (which carries the outflow and the correction's source).
    pub advection: f64,
    /// Phase: the escaped marker particles' corrections of φ.
    pub particles: f64,
    /// Phase: reinitialization of φ.
    pub reinit: f64,
    /// Cause: water added by sources (`sources`: the pours open during the step).
    pub sources: f64,
    /// Cause: water that left through open walls (positive: it left; enters the change with
    /// a minus sign).
    pub outflow: f64,
    /// Cause: water the volume correction's divergence source added (negative: removed).
    pub correction: f64,
}

impl VolumeBudget {
    /// Sum of the phases: the change of the volume, m³.
    pub fn change(&self) -> f64 {
        self.solid + self.advection + self.particles + self.reinit
    }
    /// The part of the change that no cause explains, m³: change - sources + outflow -
    /// correction.
    pub fn unexplained(&self) -> f64 {
        self.change() - self.sources + self.outflow - self.correction
    }
    /// Adds `other` term by term.
    pub fn add(&mut self, other: &VolumeBudget) {
        self.solid += other.solid;
        self.advection += other.advection;
        self.particles += other.particles;
        self.reinit += other.reinit;
        self.sources += other.sources;
        self.outflow += other.outflow;
        self.correction += other.correction;
    }
}

/// Water leaving the domain through its open walls over `dt` s through `vel`, m³: over the
/// faces on open sides, the outward normal velocity (where it points out) times the face
/// area h² times the inside fraction of the cell behind the face (`phi` #cells, m). Nothing
/// is kept outside the domain, so an inward velocity brings no water back: what the
/// advection then copies in from the boundary cell is the numerics', booked as unexplained.
pub fn open_wall_outflow(grid: &MacGrid, walls: &Walls, phi: &[f64], solid_phi: &[f64], vel: &FaceField, dt: f64) -> f64 {
    let (n, h) = (grid.dims, grid.h);
    let mut total = 0.0;
    for a in 0..3 {
        let d = grid.face_dims(a);
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for side in 0..2 {
            if walls[2 * a + side] != Wall::Open {
                continue;
            }
            let (face, cell, out) = if side == 0 { (0, 0, -1.0) } else { (n[a], n[a] - 1, 1.0) };
            let flux: Vec<f64> = (0..n[b] * n[c])
                .into_par_iter()
                .map(|r| {
                    let mut q = [0usize; 3];
                    q[b] = r % n[b];
                    q[c] = r / n[b];
                    q[a] = face;
                    let u = vel.u[a][lidx(d, q[0], q[1], q[2])];
                    q[a] = cell;
                    let ci = grid.idx(q[0], q[1], q[2]);
                    (out * u).max(0.0) * inside_fraction(phi[ci].max(-solid_phi[ci]), h)
                })
                .collect();
            total += super::det_sum(&flux) * h * h * dt;
        }
    }
    total
}

/// Divergence (1/s) that the correction asks of every water cell so that `error` m³ (target
/// minus measured volume) comes back over `relaxation` s, spread over `water_cells` cells of
/// edge `h`: error / (water_cells h³ relaxation). 0 without water cells.
pub fn correction_divergence(error: f64, water_cells: usize, h: f64, relaxation: f64) -> f64 {
    if water_cells == 0 || !(relaxation > 0.0) {
        return 0.0;
    }
    error / (water_cells as f64 * h * h * h * relaxation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::water::grid::sample;
    use crate::water::level_set::{box_distance, box_phi};
    use crate::water::solver::{WaterParams, WaterSolver};

    #[test]
    fn outflow_is_the_flux_through_the_open_side_only() {
        let g = MacGrid::new([4, 5, 3], 0.1, [0.0; 3]);
        let mut walls = [Wall::Closed; 6];
        walls[3] = Wall::Open;
        // Water fills the whole box; 2 m/s up everywhere and 1 m/s along +x.
        let phi = box_phi(&g, [-1.0; 3], [2.0; 3]);
        let solid = vec![f64::INFINITY; g.cell_count()];
        let mut vel = FaceField::zeros(&g);
        vel.u[1].iter_mut().for_each(|u| *u = 2.0);
        vel.u[0].iter_mut().for_each(|u| *u = 1.0);
        let out = open_wall_outflow(&g, &walls, &phi, &solid, &vel, 0.5);
        // The top is 0.4 x 0.3 m: 2 m/s for 0.5 s.
        assert!((out - 0.4 * 0.3 * 2.0 * 0.5).abs() < 1e-12, "{out}");
        // Flowing in through the open top brings nothing back.
        vel.u[1].iter_mut().for_each(|u| *u = -2.0);
        assert_eq!(open_wall_outflow(&g, &walls, &phi, &solid, &vel, 0.5), 0.0);
        let budget = VolumeBudget { advection: -out, outflow: out, ..Default::default() };
        assert!(budget.unexplained().abs() < 1e-15);
        assert!((correction_divergence(0.06, 60, 0.1, 0.5) - 2.0).abs() < 1e-12);
    }

    /// A closed tank 1.2 x 0.8 x 0.4 m (h = 0.05 m), water 0.3 m deep, correction off.
    fn tank(params: WaterParams) -> WaterSolver {
        let g = MacGrid::new([24, 16, 8], 0.05, [0.0; 3]);
        let phi = box_phi(&g, [-1.0; 3], [2.0, 0.3, 2.0]);
        WaterSolver::new(g, [Wall::Closed; 6], phi, WaterParams { volume_correction: false, ..params })
    }

    /// Runs 100 steps of 1/200 s with the solid `shape(t)` (signed distance at a point, m)
    /// moving at `speed` m/s, set at the end time of each step (so that the water and the
    /// solid agree when the step ends); checks after every step that the volume stays within
    /// `bound` (relative), that no marker particle is inside the solid and that the phases of
    /// the volume budget add up to the change. Returns the largest relative drift.
    fn push_through(shape: impl Fn([f64; 3], f64) -> f64, speed: [f64; 3], bound: f64) -> f64 {
        let mut w = tank(WaterParams::default());
        let g = w.grid;
        let centers = g.centers();
        let set = |w: &mut WaterSolver, t: f64| {
            let s: Vec<f64> = centers.iter().map(|&p| shape(p, t)).collect();
            w.set_solid(s, vec![speed; g.cell_count()]);
        };
        let dt = 1.0 / 200.0;
        // The first solid is part of the initial state (see `WaterSolver::set_solid`).
        set(&mut w, dt);
        let v0 = w.volume();
        let mut worst = 0.0f64;
        for s in 0..100 {
            let before = w.volume();
            if s > 0 {
                set(&mut w, (s + 1) as f64 * dt);
            }
            let r = w.step(dt);
            let v = w.volume();
            assert!((r.volume.change() - (v - before)).abs() <= 1e-9 * v0, "step {s}: budget {:?} vs {}", r.volume, v - before);
            assert_eq!(r.volume.outflow, 0.0);
            assert!((r.volume.unexplained() - r.volume.change()).abs() < 1e-15);
            for x in &w.particles.pos {
                assert!(sample(&w.solid_phi, g.dims, g.lattice_origin(None), g.h, *x) >= 0.0, "step {s}: a particle at {x:?} is inside the solid");
            }
            worst = worst.max(((v - v0) / v0).abs());
        }
        assert!(worst <= bound, "volume drifted {:.3} %", 100.0 * worst);
        worst
    }

    #[test]
    fn a_box_pushed_through_a_tank_keeps_the_water_volume() {
        // A 0.15 x 0.45 x 0.2 m block through the surface, moving +x at 0.4 m/s (measured: 0.39 %
        // at most).
        let speed = 0.4;
        let drift = push_through(|p, t| { let x = 0.3 + speed * t; box_distance(p, [x, 0.12, 0.1], [x + 0.15, 0.57, 0.3]) }, [speed, 0.0, 0.0], 0.005);
        eprintln!("box: largest drift {:.3} %", 100.0 * drift);
    }

    #[test]
    fn a_sphere_moving_through_water_keeps_the_water_volume() {
        // A sphere of radius 0.1 m (2 cells), half way down, moving +x at 0.4 m/s and down at
        // 0.1 m/s. Measured: 0.47 % at most with the water markers pushed out of the sphere,
        // 0.52 % with the markers inside it removed.
        let drift = push_through(
            |p, t| ((p[0] - 0.3 - 0.4 * t).powi(2) + (p[1] - 0.2 + 0.1 * t).powi(2) + (p[2] - 0.2).powi(2)).sqrt() - 0.1,
            [0.4, -0.1, 0.0],
            0.005,
        );
        eprintln!("sphere: largest drift {:.3} %", 100.0 * drift);
    }

    #[test]
    fn the_correction_returns_what_a_lossy_advection_loses() {
        // Every step the surface is lowered by 0.005 h (a deliberately lossy advection: 6 % of
        // the water over 100 steps without the correction).
        let run = |correction: bool| {
            let mut w = tank(WaterParams::default());
            w.params.volume_correction = correction;
            let v0 = w.volume();
            let shrink = 0.005 * w.grid.h;
            for _ in 0..100 {
                w.phi.iter_mut().for_each(|p| *p += shrink);
                w.step(1.0 / 200.0);
            }
            assert!((w.volume_target() - v0).abs() < 1e-15, "closed tank: the target is the start volume");
            (w.volume() - v0) / v0
        };
        let (off, on) = (run(false), run(true));
        assert!(off < -0.03, "without the correction the loss shows: {off}");
        assert!(on.abs() <= 0.001, "with the correction: {:.3} %", 100.0 * on);
    }
}
