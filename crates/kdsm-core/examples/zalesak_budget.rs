//! Zalesak's slotted disk (the scene of `python/kdsm/scenes/zalesak.py`: radius 15, slot
//! 5 x 25, one rotation about (50, 50) in 628 s on an n x n x 3 grid, 16 marker particles per
//! cell, no reseeding) with its area loss split by phase of the step (φ advection, the marker
//! particles' corrections, reinitialization), in percent of the start area. The area is the
//! solver's volume measure over the slab depth, and, as an independent check, the area of the
//! zero set of the trilinear interpolant of φ (8 x 8 samples per cell in the middle layer).
//!
//!     cargo run --release -p kdsm-core --example zalesak_budget -- [n] [bfecc] [no-particles]
use kdsm_core::water::advection::Scheme;
use kdsm_core::water::grid::{lijk, sample, MacGrid, Wall};
use kdsm_core::water::level_set::box_distance;
use kdsm_core::water::particles::ParticleParams;
use kdsm_core::water::solver::{WaterParams, WaterSolver};
use kdsm_core::water::volume::VolumeBudget;

/// Area of φ < 0 in the middle cell layer, m², from `m` x `m` samples per cell of the
/// trilinear interpolant.
fn zero_set_area(w: &WaterSolver, m: usize) -> f64 {
    let (g, h) = (w.grid, w.grid.h);
    let mut inside = 0usize;
    for j in 0..g.dims[1] * m {
        for i in 0..g.dims[0] * m {
            let p = [(i as f64 + 0.5) * h / m as f64, (j as f64 + 0.5) * h / m as f64, 1.5 * h];
            if sample(&w.phi, g.dims, g.lattice_origin(None), h, p) < 0.0 {
                inside += 1;
            }
        }
    }
    inside as f64 * (h / m as f64).powi(2)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(50);
    let scheme = if args.iter().any(|a| a == "bfecc") { Scheme::Bfecc } else { Scheme::SemiLagrangian };
    let use_particles = !args.iter().any(|a| a == "no-particles");
    let h = 100.0 / n as f64;
    let g = MacGrid::new([n, n, 3], h, [0.0; 3]);
    let phi: Vec<f64> = g
        .centers()
        .iter()
        .map(|p| {
            let disk = (p[0] - 50.0).hypot(p[1] - 75.0) - 15.0;
            disk.max(-box_distance([p[0], p[1], 0.0], [47.5, 55.0, -1.0], [52.5, 85.0, 1.0]))
        })
        .collect();
    let params = WaterParams {
        gravity: [0.0; 3],
        scheme,
        use_particles,
        particles: ParticleParams { per_cell: 16, band_cells: 3.0, seed: 0 },
        reseed_every: 0,
        ..WaterParams::default()
    };
    let mut w = WaterSolver::new(g, [Wall::Closed; 6], phi, params);
    let omega = std::f64::consts::PI / 314.0;
    for a in 0..3 {
        let d = g.face_dims(a);
        for f in 0..w.vel.u[a].len() {
            let p = g.face_pos(a, lijk(d, f));
            w.vel.u[a][f] = [omega * (50.0 - p[1]), omega * (p[0] - 50.0), 0.0][a];
        }
    }
    let depth = 3.0 * h;
    let (a0, z0) = (w.volume() / depth, zero_set_area(&w, 8));
    // The benchmark's step: CFL 1 at the disk's fastest point, 40 from the centre.
    let steps = (628.0 / (h / (omega * 40.0))).ceil() as usize;
    let mut budget = VolumeBudget::default();
    let clock = std::time::Instant::now();
    for _ in 0..steps {
        budget.add(&w.step_passive_booked(628.0 / steps as f64).1);
    }
    let pc = |x: f64| 100.0 * x / depth / a0;
    println!(
        "{n}² {scheme:?}, particles {use_particles}: area loss {:.2} % (zero set {:.2} %) | φ advection {:+.2} %, particles {:+.2} %, reinit {:+.2} % | {steps} steps, {:.1} s",
        100.0 * (a0 - w.volume() / depth) / a0,
        100.0 * (z0 - zero_set_area(&w, 8)) / z0,
        pc(budget.advection),
        pc(budget.particles),
        pc(budget.reinit),
        clock.elapsed().as_secs_f64()
    );
}
