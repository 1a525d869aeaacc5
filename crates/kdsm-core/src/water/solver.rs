//! The water solver: state and the CFL-limited step.
//!
//! One step of Δt: (1) marker particles move (RK2) and φ is advected (semi-Lagrangian or
//! BFECC) through the current velocity; escaped particles correct φ; φ is reinitialized
//! (fast sweeping) and corrected again, particle radii are adjusted and, every
//! `reseed_every` steps, particles are reseeded. (2) The velocity is self-advected, gravity,
//! the external accelerations and the implicit drag are applied, and (3) projected with the
//! free surface and the solids (with the volume correction's divergence source when it is
//! on); (4) the velocity is extrapolated `extrapolation_layers` faces beyond the water and
//! zeroed beyond that. Every phase's change of the water volume is booked (`volume`).
use std::time::Instant;

use rayon::prelude::*;

use super::advection::{advect_level_set, advect_velocity_where, Scheme};
use super::extrapolation::extrapolate;
use super::forces::{apply_forces, Forcing};
use super::grid::{FaceField, MacGrid, Walls};
use super::level_set::water_volume;
use super::particles::{ParticleParams, Particles, SolidMarkers};
use super::projection::{classify, project, CellKind, PressurePreconditioner};
use super::reinit::reinitialize;
use super::sources::Source;
use super::volume::{correction_divergence, open_wall_outflow, VolumeBudget};

mod state;
pub use state::WaterState;

/// Solver settings (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaterParams {
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// Water density, kg/m³ (only scales the reported pressure).
    pub density: f64,
    /// CFL number: Δt ≤ cfl · h / (max speed + √(5 h |g|)).
    pub cfl: f64,
    /// Advection scheme of φ and the velocity.
    pub scheme: Scheme,
    /// Whether marker particles correct φ (false: level set only).
    pub use_particles: bool,
    /// Marker particle seeding.
    pub particles: ParticleParams,
    /// Steps between reseedings.
    pub reseed_every: usize,
    /// What becomes of marker particles inside a solid.
    pub solid_markers: SolidMarkers,
    /// Max |∇·u| the pressure solve must reach, 1/s.
    pub tolerance: f64,
    /// Iteration cap of the pressure solve.
    pub max_iterations: usize,
    /// Preconditioner of the pressure solve.
    pub preconditioner: PressurePreconditioner,
    /// Faces the velocity is extrapolated beyond the water.
    pub extrapolation_layers: usize,
    /// Rounds of 8 sweeps in the reinitialization.
    pub reinit_rounds: usize,
    /// Cap on the substeps of one `advance`.
    pub max_substeps: usize,
    /// Whether the volume correction is on: a divergence source in the water cells that
    /// returns the water volume to its target (the start volume, less what left through open
    /// walls).
    pub volume_correction: bool,
    /// Time over which the correction returns a volume error, s; the step when shorter (0:
    /// each step returns the whole error, which its next advection then carries).
    pub volume_correction_time: f64,
}

impl Default for WaterParams {
    fn default() -> Self {
        WaterParams {
            gravity: [0.0, -9.81, 0.0],
            density: 1000.0,
            cfl: 1.0,
            scheme: Scheme::SemiLagrangian,
            use_particles: true,
            particles: ParticleParams { per_cell: 8, band_cells: 3.0, seed: 0 },
            reseed_every: 20,
            solid_markers: SolidMarkers::PushWater,
            tolerance: 1e-4,
            max_iterations: 400,
            preconditioner: PressurePreconditioner::Multigrid,
            extrapolation_layers: 4,
            reinit_rounds: 1,
            max_substeps: 64,
            volume_correction: false,
            volume_correction_time: 0.0,
        }
    }
}

/// Wall-clock seconds spent in each phase of a step (for benchmarks; not part of the result).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PhaseTimes {
    /// Marker particles: advection, escaped-particle corrections, radii, reseeding, s.
    pub particles: f64,
    /// φ advection and the extension of φ into solids, s.
    pub phi_advection: f64,
    /// Reinitialization of φ, s.
    pub reinit: f64,
    /// Velocity self-advection and body forces, s.
    pub velocity_advection: f64,
    /// Projection set-up: solid faces, the Poisson system, the divergence, s.
    pub projection_setup: f64,
    /// The pressure solve (PCG), s.
    pub pressure_solve: f64,
    /// Pressure update of the faces, divergence check and velocity extrapolation, s.
    pub projection_update: f64,
}

impl PhaseTimes {
    /// Sum of the phases, s.
    pub fn total(&self) -> f64 {
        self.particles + self.phi_advection + self.reinit + self.velocity_advection + self.projection_setup + self.pressure_solve + self.projection_update
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepReport {
    /// Step length, s.
    pub dt: f64,
    /// Pressure solve iterations.
    pub pressure_iterations: usize,
    /// Final max residual of the pressure solve, 1/s.
    pub residual: f64,
    /// Whether the pressure solve met the tolerance.
    pub converged: bool,
    /// max |∇·u| over water cells after projection, 1/s.
    pub max_divergence: f64,
    /// Escaped particles that corrected φ (both corrections).
    pub escaped: usize,
    /// Water cells.
    pub water_cells: usize,
    /// Time per phase.
    pub phases: PhaseTimes,
    /// Changes of the water volume by phase and cause, m³.
    pub volume: VolumeBudget,
}

/// What one `advance` (a frame) did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FrameReport {
    /// Substeps taken.
    pub substeps: usize,
    /// Pressure iterations summed over the substeps.
    pub pressure_iterations: usize,
    /// Largest pressure iteration count of a substep.
    pub max_pressure_iterations: usize,
    /// Largest final pressure residual of a substep, 1/s.
    pub max_residual: f64,
    /// Whether every pressure solve met the tolerance.
    pub converged: bool,
    /// Largest post-projection divergence of a substep, 1/s.
    pub max_divergence: f64,
    /// Water volume at the end, m³ (outside solids).
    pub water_volume: f64,
    /// Marker particles at the end.
    pub particles: usize,
    /// Largest face speed at the end, m/s.
    pub max_speed: f64,
    /// Changes of the water volume by phase and cause over the frame (the solids set since the
    /// last frame included), m³.
    pub volume: VolumeBudget,
    /// The volume correction's target at the end, m³ (the start volume less the outflow).
    pub volume_target: f64,
}

/// The water: grid, level set, velocity, particles, solids and forcing.
pub struct WaterSolver {
    /// The grid.
    pub grid: MacGrid,
    /// Domain sides.
    pub walls: Walls,
    /// Settings.
    pub params: WaterParams,
    /// Level set, m, #cells (negative in water).
    pub phi: Vec<f64>,
    /// Face velocities, m/s.
    pub vel: FaceField,
    /// Marker particles.
    pub particles: Particles,
    /// Solid signed distance at cell centres, m, #cells (negative inside; +∞ for none).
    pub solid_phi: Vec<f64>,
    /// Solid velocity at cell centres, m/s, #cells by 3.
    pub solid_vel: Vec<[f64; 3]>,
    /// Per-cell forcing (the coupling hook).
    pub forcing: Forcing,
    /// Sources of water (pours), applied each substep their window is open (`sources`).
    pub sources: Vec<Source>,
    /// Pressure unknown q = p Δt/(ρ h²) of the last solve, #cells (warm start).
    q: Vec<f64>,
    /// Distance cap of the narrow-band reinitialization, m.
    reinit_cap: f64,
    last_dt: f64,
    steps: u64,
    /// Water volume at the end of the last step, m³ (what `set_solid` changes are booked from).
    last_volume: f64,
    /// The volume the correction steers to, m³: the start volume plus sources less outflow.
    volume_target: f64,
    /// Divergence source of the last projection, 1/s, and the water cells it acted on.
    source: (f64, usize),

    /// Simulated time, s.
    pub time: f64,
}

impl WaterSolver {
    /// A solver on `grid` with level set `phi` (#cells, m), water at rest, no solids.
    pub fn new(grid: MacGrid, walls: Walls, phi: Vec<f64>, params: WaterParams) -> WaterSolver {
        assert_eq!(phi.len(), grid.cell_count(), "phi must have one value per cell");
        let n = grid.cell_count();
        let mut phi = phi;
        reinitialize(&grid, &mut phi, params.reinit_rounds.max(1), f64::INFINITY);
        let particles = if params.use_particles { Particles::seed(&grid, &phi, &params.particles) } else { Particles::default() };
        let solid_phi = vec![f64::INFINITY; n];
        let v0 = water_volume(&grid, &phi, &solid_phi);
        WaterSolver {
            vel: FaceField::zeros(&grid),
            grid,
            walls,
            params,
            phi,
            particles,
            solid_phi,
            solid_vel: vec![[0.0; 3]; n],
            forcing: Forcing::default(),
            sources: Vec::new(),
            q: vec![0.0; n],
            reinit_cap: 0.0,
            last_dt: 0.0,
            steps: 0,
            last_volume: v0,
            volume_target: v0,
            source: (0.0, 0),
            time: 0.0,
        }
    }

    /// Sets the moving solids: signed distance (m, negative inside) and velocity (m/s) at the
    /// cell centres, #cells each. Solids set before the first step are part of the initial
    /// state: the water they cover was never water, and the volume target starts without it.
    pub fn set_solid(&mut self, solid_phi: Vec<f64>, solid_vel: Vec<[f64; 3]>) {
        assert_eq!(solid_phi.len(), self.grid.cell_count());
        assert_eq!(solid_vel.len(), self.grid.cell_count());
        self.solid_phi = solid_phi;
        self.solid_vel = solid_vel;
        if self.steps == 0 {
            self.last_volume = self.volume();
            self.volume_target = self.last_volume;
        }
    }

    /// Largest stable step by the CFL condition, s.
    pub fn cfl_dt(&self) -> f64 {
        let solid = self.solid_vel.par_iter().zip(self.solid_phi.par_iter()).filter(|(_, s)| **s < 2.0 * self.grid.h).map(|(v, _)| v[0].abs().max(v[1].abs()).max(v[2].abs())).reduce(|| 0.0, f64::max);
        let g = (self.params.gravity[0].powi(2) + self.params.gravity[1].powi(2) + self.params.gravity[2].powi(2)).sqrt();
        let pour = self.sources.iter().filter(|s| s.active(self.time)).map(|s| s.velocity.iter().fold(0.0f64, |m, v| m.max(v.abs()))).fold(0.0, f64::max);
        let u = self.vel.max_abs().max(solid).max(pour) + (5.0 * self.grid.h * g).sqrt();
        self.params.cfl * self.grid.h / u.max(1e-12)
    }

    /// Water volume outside solids, m³.
    pub fn volume(&self) -> f64 {
        water_volume(&self.grid, &self.phi, &self.solid_phi)
    }

    /// Extends φ from the fluid region 4 cells into the solids, so advection and
    /// reinitialization near a moving solid see a continuous field.
    fn extend_phi_into_solids(&mut self) {
        let mut known: Vec<bool> = self.solid_phi.par_iter().map(|&s| s >= 0.0).collect();
        if known.iter().all(|&k| k) {
            return;
        }
        extrapolate(&mut self.phi, &mut known, self.grid.dims, 4);
    }

    /// The volume the correction steers to, m³ (the start volume plus sources less outflow).
    pub fn volume_target(&self) -> f64 {
        self.volume_target
    }

    /// Moves the interface over `dt` s through the current velocity (particles, φ advection,
    /// corrections, reinitialization, reseeding); returns the escaped-particle count.
    pub fn advance_interface(&mut self, dt: f64) -> usize {
        self.advance_interface_timed(dt, &mut PhaseTimes::default(), &mut VolumeBudget::default())
    }

    fn advance_interface_timed(&mut self, dt: f64, times: &mut PhaseTimes, budget: &mut VolumeBudget) -> usize {
        let clock = Instant::now();
        // The open sources make their water first: the cause `sources`, in the set-up phase.
        if self.sources.iter().any(|s| s.active(self.time)) {
            let before = self.volume();
            let round = self.steps;
            for s in self.sources.iter().filter(|s| s.active(self.time)) {
                let markers = self.params.use_particles.then_some((&mut self.particles, &self.params.particles));
                s.apply(&self.grid, &mut self.phi, &mut self.vel, markers, round);
            }
            budget.sources += self.volume() - before;
        }
        let v_set = self.volume();
        budget.solid += v_set - self.last_volume;
        self.extend_phi_into_solids();
        let p = self.params;
        let mut v = self.volume();
        budget.solid += v - v_set;
        // What this step's velocity carries out of the open walls and what the correction's
        // source (set by the last projection) adds, both over dt.
        budget.outflow += open_wall_outflow(&self.grid, &self.walls, &self.phi, &self.solid_phi, &self.vel, dt);
        budget.correction += self.source.0 * self.source.1 as f64 * self.grid.h.powi(3) * dt;
        times.phi_advection += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        if p.use_particles {
            self.particles.advect(&self.grid, &self.vel, dt);
            self.particles.handle_inside_solid(&self.grid, &self.solid_phi, p.solid_markers);
        }
        times.particles += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        // Only cells the interface (or a marker particle's stencil, ≤ band_cells + 2 cells
        // from it) can reach this step are traced; the rest keep their sign, and
        // reinitialization rebuilds their distance.
        let h = self.grid.h;
        let band = 2.0 * dt * self.vel.max_abs() + (p.particles.band_cells + 3.0).max(6.0) * h;
        self.phi = advect_level_set(&self.grid, &self.phi, &self.vel, dt, p.scheme, band);
        let mut book = |w: &WaterSolver, into: &mut f64| {
            let now = w.volume();
            *into += now - v;
            v = now;
        };
        book(self, &mut budget.advection);
        times.phi_advection += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let mut escaped = 0;
        if p.use_particles {
            escaped += self.particles.correct(&self.grid, &mut self.phi);
            book(self, &mut budget.particles);
        }
        times.particles += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        // A narrow band: beyond the band traced this step only φ's sign is used, by this step
        // and the next (which traces no further than its own band); the cap is exact up to
        // 2h inside it (see `reinitialize`), so it lies at least 3h beyond the band. It is
        // kept from step to step (with 4h of slack) so that the cells capped last step come in
        // at the cap and are skipped.
        let need = band + 3.0 * h;
        if need > self.reinit_cap || need < self.reinit_cap - 8.0 * h {
            self.reinit_cap = need + 4.0 * h;
        }
        reinitialize(&self.grid, &mut self.phi, p.reinit_rounds, self.reinit_cap);
        book(self, &mut budget.reinit);
        times.reinit += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        if p.use_particles {
            escaped += self.particles.correct(&self.grid, &mut self.phi);
            book(self, &mut budget.particles);
            self.particles.adjust_radii(&self.grid, &self.phi);
            if p.reseed_every > 0 && (self.steps + 1) % p.reseed_every as u64 == 0 {
                let solid = self.solid_phi.iter().any(|&s| s < 0.0).then_some(&self.solid_phi[..]);
                self.particles.reseed(&self.grid, &self.phi, solid, &p.particles, self.steps + 1);
            }
        }
        times.particles += clock.elapsed().as_secs_f64();
        self.last_volume = v;
        self.volume_target += budget.sources - budget.outflow;
        escaped
    }

    /// Passive transport of the interface by the fixed velocity in `vel` (no forces, no
    /// projection), for advection tests such as Zalesak's disk.
    pub fn step_passive(&mut self, dt: f64) -> usize {
        self.step_passive_booked(dt).0
    }

    /// `step_passive`, also returning the step's volume change by phase (m³).
    pub fn step_passive_booked(&mut self, dt: f64) -> (usize, VolumeBudget) {
        let mut budget = VolumeBudget::default();
        let e = self.advance_interface_timed(dt, &mut PhaseTimes::default(), &mut budget);
        self.steps += 1;
        self.time += dt;
        (e, budget)
    }

    /// One full step of `dt` s.
    pub fn step(&mut self, dt: f64) -> StepReport {
        self.step_owing(dt, 0.0)
    }

    /// `step`, with the correction steering to the target plus `owed` m³ (the part of the
    /// solids' set-up change that the frame has not yet pushed back).
    fn step_owing(&mut self, dt: f64, owed: f64) -> StepReport {
        let p = self.params;
        let mut times = PhaseTimes::default();
        let mut volume = VolumeBudget::default();
        let escaped = self.advance_interface_timed(dt, &mut times, &mut volume);
        let clock = Instant::now();
        // Only faces touching water keep their advected velocity (projection overwrites solid
        // faces, and the rest is extrapolated from those or zeroed), so only those are traced.
        let kinds = classify(&self.phi, &self.solid_phi);
        let grid = self.grid;
        self.vel = advect_velocity_where(&self.grid, &self.vel, dt, p.scheme, |a, f| {
            let (lo, hi) = super::projection::face_cells(&grid, a, super::grid::lijk(grid.face_dims(a), f));
            lo.is_some_and(|c| kinds[c] == CellKind::Water) || hi.is_some_and(|c| kinds[c] == CellKind::Water)
        });
        apply_forces(&self.grid, &mut self.vel, p.gravity, &self.forcing, dt);
        if self.last_dt > 0.0 {
            let s = dt / self.last_dt;
            self.q.par_iter_mut().for_each(|x| *x *= s);
        }
        times.velocity_advection += clock.elapsed().as_secs_f64();
        let water_cells = kinds.par_iter().filter(|&&k| k == CellKind::Water).count();
        let source = if p.volume_correction {
            let error = self.volume_target + owed - self.last_volume;
            correction_divergence(error, water_cells, self.grid.h, p.volume_correction_time.max(dt))
        } else {
            0.0
        };
        self.source = (source, water_cells);
        let (rep, mut known) = project(&self.grid, &self.walls, &self.phi, &kinds, &self.solid_vel, &mut self.vel, &mut self.q, p.tolerance, p.max_iterations, p.preconditioner, source);
        times.projection_setup += rep.seconds[0];
        times.pressure_solve += rep.seconds[1];
        times.projection_update += rep.seconds[2];
        let clock = Instant::now();
        for a in 0..3 {
            let d = self.grid.face_dims(a);
            extrapolate(&mut self.vel.u[a], &mut known[a], d, p.extrapolation_layers);
            self.vel.u[a].par_iter_mut().zip(known[a].par_iter()).for_each(|(u, &k)| {
                if !k {
                    *u = 0.0;
                }
            });
        }
        times.projection_update += clock.elapsed().as_secs_f64();
        self.last_dt = dt;
        self.steps += 1;
        self.time += dt;
        StepReport {
            dt,
            pressure_iterations: rep.solve.iterations,
            residual: rep.solve.residual,
            converged: rep.solve.converged,
            max_divergence: rep.max_divergence,
            escaped,
            water_cells: rep.water_cells,
            phases: times,
            volume,
        }
    }

    /// Advances `frame_dt` s in CFL-limited substeps (at most `max_substeps`; the last ones
    /// share what is left). The water a solid covers when it is set a frame ahead of the water comes back as the
    /// projection pushes it aside over the frame; the correction expects that share of the
    /// set-up change still to come back in proportion to the frame time left.
    pub fn advance(&mut self, frame_dt: f64) -> FrameReport {
        let mut left = frame_dt;
        let mut r = FrameReport { converged: true, ..Default::default() };
        // The change the solids set since the last step make (before φ's extension).
        let set_up = self.volume() - self.last_volume;
        while left > 1e-12 * frame_dt {
            let remaining_steps = self.params.max_substeps.saturating_sub(r.substeps).max(1);
            let mut dt = self.cfl_dt().min(left);
            if remaining_steps == 1 {
                dt = left;
            } else if dt < left && left < 2.0 * dt {
                dt = 0.5 * left;
            }
            let s = self.step_owing(dt, set_up * (left - dt) / frame_dt);
            left -= dt;
            r.volume.add(&s.volume);
            r.substeps += 1;
            r.pressure_iterations += s.pressure_iterations;
            r.max_pressure_iterations = r.max_pressure_iterations.max(s.pressure_iterations);
            r.max_residual = r.max_residual.max(s.residual);
            r.converged &= s.converged;
            r.max_divergence = r.max_divergence.max(s.max_divergence);
        }
        r.water_volume = self.volume();
        r.volume_target = self.volume_target;
        r.particles = self.particles.len();
        r.max_speed = self.vel.max_abs();
        r
    }

    /// Max |u| over faces touching water cells (the speed of the water itself), m/s.
    pub fn max_water_speed(&self) -> f64 {
        let kinds = classify(&self.phi, &self.solid_phi);
        let mut m = 0.0f64;
        for a in 0..3 {
            let d = self.grid.face_dims(a);
            let v = (0..self.vel.u[a].len())
                .into_par_iter()
                .map(|f| {
                    let (lo, hi) = super::projection::face_cells(&self.grid, a, super::grid::lijk(d, f));
                    let wet = [lo, hi].iter().flatten().any(|&c| kinds[c] == super::projection::CellKind::Water);
                    if wet { self.vel.u[a][f].abs() } else { 0.0 }
                })
                .reduce(|| 0.0, f64::max);
            m = m.max(v);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::water::grid::Wall;
    use crate::water::level_set::{box_distance, box_phi, inside_fraction};

    const CLOSED: Walls = [Wall::Closed; 6];

    fn tank(n: [usize; 3], h: f64, lo: [f64; 3], hi: [f64; 3], params: WaterParams) -> WaterSolver {
        let g = MacGrid::new(n, h, [0.0; 3]);
        let phi = box_phi(&g, lo, hi);
        WaterSolver::new(g, CLOSED, phi, params)
    }

    #[test]
    fn a_passive_steps_volume_change_is_booked_by_phase() {
        // A disk of water in a rigid rotation: each passive step's phases add up to the
        // measured change, nothing is booked to the causes, and the phases do move volume.
        let g = MacGrid::new([20, 20, 3], 0.05, [0.0; 3]);
        let phi: Vec<f64> = g.centers().iter().map(|p| (p[0] - 0.5).hypot(p[1] - 0.65) - 0.2).collect();
        let mut w = WaterSolver::new(g, CLOSED, phi, WaterParams { gravity: [0.0; 3], ..WaterParams::default() });
        for a in 0..3 {
            let d = g.face_dims(a);
            for f in 0..w.vel.u[a].len() {
                let p = g.face_pos(a, crate::water::grid::lijk(d, f));
                w.vel.u[a][f] = [0.5 - p[1], p[0] - 0.5, 0.0][a];
            }
        }
        let mut moved = 0.0;
        for _ in 0..10 {
            let v = w.volume();
            let (_, b) = w.step_passive_booked(0.05);
            assert!((b.change() - (w.volume() - v)).abs() <= 1e-14, "{b:?}");
            assert_eq!((b.sources, b.outflow, b.correction, b.solid), (0.0, 0.0, 0.0, 0.0));
            moved += b.advection.abs() + b.particles.abs() + b.reinit.abs();
        }
        assert!(moved > 0.0);
    }

    #[test]
    fn a_tank_at_rest_stays_at_rest() {
        let mut w = tank([10, 12, 10], 0.05, [-1.0; 3], [2.0, 0.33, 2.0], WaterParams::default());
        let v0 = w.volume();
        for _ in 0..100 {
            let r = w.step(1.0 / 240.0);
            assert!(r.converged);
        }
        let s = w.max_water_speed();
        assert!(s <= 1e-3, "max speed {s} m/s");
        assert!((w.volume() - v0).abs() < 1e-3 * v0);
    }

    #[test]
    fn projection_leaves_divergence_below_the_tolerance_and_reports_a_capped_solve() {
        let mut p = WaterParams::default();
        p.tolerance = 1e-6;
        let mut w = tank([16, 16, 8], 1.0 / 16.0, [-1.0; 3], [0.4, 0.7, 2.0], p);
        for _ in 0..5 {
            let dt = w.cfl_dt();
            let r = w.step(dt);
            assert!(r.converged, "{r:?}");
            assert!(r.max_divergence <= 1.0001 * p.tolerance, "{r:?}");
            assert!(r.pressure_iterations > 0);
        }
        // With a cap of 2 iterations the solve cannot converge, and says so.
        w.params.max_iterations = 2;
        w.params.tolerance = 1e-12;
        let r = w.step(w.cfl_dt());
        assert!(!r.converged && r.pressure_iterations == 2 && r.residual > 1e-12, "{r:?}");
    }

    #[test]
    fn a_closed_tank_keeps_its_volume_over_200_steps() {
        // A sloshing closed tank: the surface starts tilted by ±0.1 m across the tank.
        let g = MacGrid::new([16, 16, 6], 1.0 / 16.0, [0.0; 3]);
        let phi: Vec<f64> = g.centers().iter().map(|p| p[1] - (0.5 + 0.1 * (p[0] - 0.5) / 0.5)).collect();
        let mut w = WaterSolver::new(g, CLOSED, phi, WaterParams::default());
        let v0 = w.volume();
        let mut fastest = 0.0f64;
        for _ in 0..200 {
            let dt = w.cfl_dt().min(1.0 / 120.0);
            w.step(dt);
            fastest = fastest.max(w.max_water_speed());
            let v = w.volume();
            assert!(((v - v0) / v0).abs() <= 0.01, "volume {v0} -> {v} ({:.2}%)", 100.0 * (v - v0) / v0);
        }
        assert!(fastest > 0.1, "the water must have sloshed ({fastest} m/s)");
    }

    #[test]
    fn a_moving_piston_displaces_water_and_none_passes_its_walls() {
        // A full-height, full-width plate moving +x through a tank: the water on each side
        // can only change by what the plate sweeps, and the side ahead rises.
        let (n, h) = ([24, 16, 4], 0.05);
        let mut w = tank(n, h, [-1.0; 3], [2.0, 0.3, 2.0], WaterParams::default());
        let g = w.grid;
        let speed = 0.4;
        let centers = g.centers();
        let side_volumes = |w: &WaterSolver, x0: f64| {
            let (mut left, mut right) = (0.0, 0.0);
            for (c, p) in centers.iter().enumerate() {
                let f = inside_fraction(w.phi[c].max(-w.solid_phi[c]), h) * h * h * h;
                if p[0] < x0 { left += f } else { right += f }
            }
            (left, right)
        };
        let plate = |t: f64| { let x = 0.3 + speed * t; (x, x + 0.1) };
        let set = |w: &mut WaterSolver, t: f64| {
            let (a, b) = plate(t);
            let s: Vec<f64> = centers.iter().map(|&p| box_distance(p, [a, -1.0, -1.0], [b, 2.0, 2.0])).collect();
            w.set_solid(s, vec![[speed, 0.0, 0.0]; g.cell_count()]);
        };
        set(&mut w, 0.0);
        let (l0, r0) = side_volumes(&w, plate(0.0).0 + 0.05);
        let dt = 1.0 / 200.0;
        for s in 0..100 {
            set(&mut w, s as f64 * dt);
            w.step(dt);
            // The normal velocity on every face of the plate is the plate's.
            let d = g.face_dims(0);
            for (f, u) in w.vel.u[0].iter().enumerate() {
                let q = crate::water::grid::lijk(d, f);
                let (lo, hi) = crate::water::projection::face_cells(&g, 0, q);
                if [lo, hi].iter().flatten().any(|&c| w.solid_phi[c] < 0.0) {
                    assert!((u - speed).abs() < 1e-12);
                }
            }
        }
        let t = 100.0 * dt;
        let mid = plate(t).0 + 0.05;
        set(&mut w, t);
        let (l1, r1) = side_volumes(&w, mid);
        let swept = speed * t * 0.3 * (n[2] as f64 * h);
        // The plate sweeps `swept` m³ of the right side's floor area; a leak through the plate
        // would move water from one side to the other by a comparable amount.
        let total0 = l0 + r0;
        assert!(((l1 + r1) - total0).abs() < 0.03 * total0, "total {total0} -> {}", l1 + r1);
        assert!((r1 - r0).abs() < 0.1 * swept, "right {r0} -> {r1} (swept {swept})");
        assert!((l1 - l0).abs() < 0.1 * swept, "left {l0} -> {l1} (swept {swept})");
        // Ahead of the plate the water is higher than behind it.
        let level = |x: f64| { let i = ((x / h) as usize).min(n[0] - 1); (0..n[1]).map(|j| inside_fraction(w.phi[g.idx(i, j, 1)].max(-w.solid_phi[g.idx(i, j, 1)]), h)).sum::<f64>() * h };
        assert!(level(plate(t).1 + 0.05) > level(plate(t).0 - 0.1) + 0.02);
    }
}
