//! Bindings of the water solver (kdsm_core::water): a `WaterSim` object holding the grid,
//! level set, velocity, particles, solids and forcing, stepped from Python. Conversions only.
use kdsm_core::water::advection::Scheme;
use kdsm_core::water::forces::Forcing;
use kdsm_core::water::grid::{MacGrid, Wall};
use kdsm_core::water::particles::{ParticleParams, SolidMarkers};
use kdsm_core::water::projection::PressurePreconditioner;
use kdsm_core::water::grid::FaceField;
use kdsm_core::water::particles::Particles;
use kdsm_core::water::solver::{FrameReport, StepReport, WaterParams, WaterSolver, WaterState};
use kdsm_core::water::sources::Source;
use kdsm_core::water::surface::water_mesh;
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{flat, rows, to_numpy_rows};
use crate::dynamics::{state_error, state_flat, state_item, state_rows};

/// WaterSim(dims (nx,ny,nz), h m, origin (3,) m, phi (nx*ny*nz,) f64 m (x fastest: a
/// (nz,ny,nx) C array raveled), walls 6 × "closed"/"open" (-x,+x,-y,+y,-z,+z), gravity m/s²,
/// density kg/m³, cfl, scheme "semi-lagrangian"/"bfecc", particles bool, particles_per_cell,
/// band_cells, reseed_every, tolerance 1/s, max_iterations, preconditioner "multigrid"/"mic0",
/// extrapolation_layers, max_substeps, seed, volume_correction bool, volume_correction_time s):
/// solid_markers "push-water"/"remove"/"keep": a particle level set water solver on a MAC grid.
#[pyclass(module = "kdsm._core")]
pub struct WaterSim {
    sim: WaterSolver,
}

fn frame_dict<'py>(py: Python<'py>, r: &FrameReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("substeps", r.substeps)?;
    d.set_item("pressure_iterations", r.pressure_iterations)?;
    d.set_item("max_pressure_iterations", r.max_pressure_iterations)?;
    d.set_item("max_residual", r.max_residual)?;
    d.set_item("converged", r.converged)?;
    d.set_item("max_divergence", r.max_divergence)?;
    d.set_item("water_volume", r.water_volume)?;
    d.set_item("particles", r.particles)?;
    d.set_item("max_speed", r.max_speed)?;
    let v = &r.volume;
    for (name, x) in [
        ("volume_change", v.change()),
        ("volume_sources", v.sources),
        ("volume_outflow", v.outflow),
        ("volume_correction", v.correction),
        ("volume_unexplained", v.unexplained()),
        ("volume_solid", v.solid),
        ("volume_advection", v.advection),
        ("volume_particles", v.particles),
        ("volume_reinit", v.reinit),
        ("volume_target", r.volume_target),
    ] {
        d.set_item(name, x)?;
    }
    Ok(d)
}

fn step_dict<'py>(py: Python<'py>, r: &StepReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dt", r.dt)?;
    d.set_item("pressure_iterations", r.pressure_iterations)?;
    d.set_item("residual", r.residual)?;
    d.set_item("converged", r.converged)?;
    d.set_item("max_divergence", r.max_divergence)?;
    d.set_item("escaped", r.escaped)?;
    d.set_item("water_cells", r.water_cells)?;
    let p = &r.phases;
    let phases = PyDict::new(py);
    for (name, v) in [
        ("particles", p.particles),
        ("phi_advection", p.phi_advection),
        ("reinit", p.reinit),
        ("velocity_advection", p.velocity_advection),
        ("projection_setup", p.projection_setup),
        ("pressure_solve", p.pressure_solve),
        ("projection_update", p.projection_update),
    ] {
        phases.set_item(name, v)?;
    }
    d.set_item("phase_seconds", phases)?;
    Ok(d)
}

#[pymethods]
impl WaterSim {
    #[new]
    #[pyo3(signature = (dims, h, origin, phi, walls, gravity = [0.0, -9.81, 0.0], density = 1000.0, cfl = 1.0,
        scheme = "semi-lagrangian", particles = true, particles_per_cell = 8, band_cells = 3.0, reseed_every = 20,
        tolerance = 1e-4, max_iterations = 400, preconditioner = "multigrid", extrapolation_layers = 4, max_substeps = 64,
        seed = 0, volume_correction = false, volume_correction_time = 0.0, solid_markers = "push-water"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        dims: [usize; 3],
        h: f64,
        origin: [f64; 3],
        phi: PyReadonlyArray1<'_, f64>,
        walls: [String; 6],
        gravity: [f64; 3],
        density: f64,
        cfl: f64,
        scheme: &str,
        particles: bool,
        particles_per_cell: usize,
        band_cells: f64,
        reseed_every: usize,
        tolerance: f64,
        max_iterations: usize,
        preconditioner: &str,
        extrapolation_layers: usize,
        max_substeps: usize,
        seed: u64,
        volume_correction: bool,
        volume_correction_time: f64,
        solid_markers: &str,
    ) -> PyResult<WaterSim> {
        if dims.iter().any(|&n| n < 2) || !(h > 0.0) {
            return Err(PyValueError::new_err("dims: expected at least 2 cells per axis and h > 0"));
        }
        let n = dims[0] * dims[1] * dims[2];
        let phi = flat(&phi, "phi", Some(n))?.to_vec();
        let mut w = [Wall::Closed; 6];
        for (i, s) in walls.iter().enumerate() {
            w[i] = match s.as_str() {
                "closed" => Wall::Closed,
                "open" => Wall::Open,
                _ => return Err(PyValueError::new_err(format!("walls: expected 'closed' or 'open', got {s:?}"))),
            };
        }
        let scheme = match scheme {
            "semi-lagrangian" => Scheme::SemiLagrangian,
            "bfecc" => Scheme::Bfecc,
            _ => return Err(PyValueError::new_err(format!("scheme: expected 'semi-lagrangian' or 'bfecc', got {scheme:?}"))),
        };
        let preconditioner = match preconditioner {
            "multigrid" => PressurePreconditioner::Multigrid,
            "mic0" => PressurePreconditioner::Mic0,
            _ => return Err(PyValueError::new_err(format!("preconditioner: expected 'multigrid' or 'mic0', got {preconditioner:?}"))),
        };
        let solid_markers = match solid_markers {
            "remove" => SolidMarkers::Remove,
            "keep" => SolidMarkers::Keep,
            "push-water" => SolidMarkers::PushWater,
            _ => return Err(PyValueError::new_err(format!("solid_markers: expected 'remove', 'keep' or 'push-water', got {solid_markers:?}"))),
        };
        if !(volume_correction_time >= 0.0) {
            return Err(PyValueError::new_err(format!("volume_correction_time: expected a time >= 0 in s, got {volume_correction_time}")));
        }
        if !(cfl > 0.0) || !(tolerance > 0.0) {
            return Err(PyValueError::new_err("cfl and tolerance must be positive"));
        }
        let params = WaterParams {
            gravity,
            density,
            cfl,
            scheme,
            use_particles: particles,
            particles: ParticleParams { per_cell: particles_per_cell, band_cells, seed },
            reseed_every,
            solid_markers,
            tolerance,
            max_iterations,
            preconditioner,
            extrapolation_layers,
            reinit_rounds: 1,
            max_substeps: max_substeps.max(1),
            volume_correction,
            volume_correction_time,
        };
        let grid = MacGrid::new(dims, h, origin);
        let sim = py.detach(|| WaterSolver::new(grid, w, phi, params));
        Ok(WaterSim { sim })
    }

    /// set_solid(phi (N,) f64 m, velocity (N,3) f64 m/s): the moving solids at cell centres.
    fn set_solid(&mut self, phi: PyReadonlyArray1<'_, f64>, velocity: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let n = self.sim.grid.cell_count();
        let p = flat(&phi, "phi", Some(n))?.to_vec();
        let v = rows::<f64, 3>(&velocity, "velocity", "float64")?;
        if v.len() != n {
            return Err(PyValueError::new_err(format!("velocity: expected {n} rows, got {}", v.len())));
        }
        self.sim.set_solid(p, v.to_vec());
        Ok(())
    }

    /// set_forcing(acceleration (N,3) m/s² or None, drag_k (N,) 1/s or None, drag_target
    /// (N,3) m/s or None): the per-cell force / implicit drag hook (None clears a field).
    #[pyo3(signature = (acceleration = None, drag_k = None, drag_target = None))]
    fn set_forcing(
        &mut self,
        acceleration: Option<PyReadonlyArray2<'_, f64>>,
        drag_k: Option<PyReadonlyArray1<'_, f64>>,
        drag_target: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let n = self.sim.grid.cell_count();
        let mut f = Forcing::default();
        if let Some(a) = &acceleration {
            let r = rows::<f64, 3>(a, "acceleration", "float64")?;
            if r.len() != n {
                return Err(PyValueError::new_err(format!("acceleration: expected {n} rows, got {}", r.len())));
            }
            f.acceleration = r.to_vec();
        }
        match (&drag_k, &drag_target) {
            (Some(k), Some(t)) => {
                let k = flat(k, "drag_k", Some(n))?;
                if k.iter().any(|x| !(*x >= 0.0)) {
                    return Err(PyValueError::new_err("drag_k: expected non-negative rates in 1/s"));
                }
                let t = rows::<f64, 3>(t, "drag_target", "float64")?;
                if t.len() != n {
                    return Err(PyValueError::new_err(format!("drag_target: expected {n} rows, got {}", t.len())));
                }
                f.drag_k = k.to_vec();
                f.drag_target = t.to_vec();
            }
            (None, None) => {}
            _ => return Err(PyValueError::new_err("drag_k and drag_target go together")),
        }
        self.sim.forcing = f;
        Ok(())
    }

    /// add_source(position (3,) m, radius m, velocity (3,) m/s, rate m³/s or None, start s,
    /// end s) -> its rate m³/s: a pour (kdsm_core::water::sources) open while start ≤ t < end.
    /// Without `rate` it emits |velocity| π radius²; with it, velocity gives the direction and
    /// the speed is rate / (π radius²). A bad value raises ValueError naming it.
    #[pyo3(signature = (position, radius, velocity, rate = None, start = 0.0, end = f64::INFINITY))]
    fn add_source(&mut self, position: [f64; 3], radius: f64, velocity: [f64; 3], rate: Option<f64>, start: f64, end: f64) -> PyResult<f64> {
        let s = match rate {
            Some(r) => Source::with_rate(position, radius, velocity, r, start, end),
            None => Source::new(position, radius, velocity, start, end),
        }
        .map_err(PyValueError::new_err)?;
        self.sim.sources.push(s);
        Ok(s.rate())
    }

    /// set_velocity(u, v, w): face velocities (m/s) on the three face lattices, x fastest.
    fn set_velocity(&mut self, u: PyReadonlyArray1<'_, f64>, v: PyReadonlyArray1<'_, f64>, w: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let g = self.sim.grid;
        for (a, (arr, name)) in [(&u, "u"), (&v, "v"), (&w, "w")].into_iter().enumerate() {
            let d = g.face_dims(a);
            self.sim.vel.u[a] = flat(arr, name, Some(d[0] * d[1] * d[2]))?.to_vec();
        }
        Ok(())
    }

    /// advance(frame_dt s) -> dict: CFL-limited substeps over one frame, with its report.
    fn advance<'py>(&mut self, py: Python<'py>, frame_dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let r = py.detach(|| self.sim.advance(frame_dt));
        frame_dict(py, &r)
    }

    /// step(dt s) -> dict: one step of exactly dt.
    fn step<'py>(&mut self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let r = py.detach(|| self.sim.step(dt));
        step_dict(py, &r)
    }

    /// step_passive(dt s) -> escaped particles: moves the interface through the set velocity.
    fn step_passive(&mut self, py: Python<'_>, dt: f64) -> usize {
        py.detach(|| self.sim.step_passive(dt))
    }

    /// The level set (N,) f64, m.
    fn phi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.sim.phi.clone())
    }

    /// Water volume outside solids, m³.
    fn volume(&self) -> f64 {
        self.sim.volume()
    }

    /// Largest stable step, s.
    fn cfl_dt(&self) -> f64 {
        self.sim.cfl_dt()
    }

    /// Max speed on faces touching water, m/s.
    fn max_water_speed(&self) -> f64 {
        self.sim.max_water_speed()
    }

    /// Cell-centred velocity (N,3) f64, m/s.
    fn cell_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(to_numpy_rows(py, self.sim.vel.cell_centered(&self.sim.grid))?.into_any())
    }

    /// surface() -> (vertices (V,3) f32 m, triangles (T,3) u32): the water mesh.
    fn surface<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (v, t) = py.detach(|| water_mesh(&self.sim.grid, &self.sim.phi, &self.sim.solid_phi));
        Ok((to_numpy_rows(py, v)?, to_numpy_rows(py, t)?).into_pyobject(py)?.into_any())
    }

    /// state() -> dict of numpy arrays: phi (N,) f64 m; u, v, w face velocities m/s;
    /// particle_x (M,3) f64 m, particle_sign (M,), particle_radius (M,) m; solid_phi (N,) m,
    /// solid_velocity (N,3) m/s; acceleration (N,3) or (0,3), drag_k (N,) or (0,),
    /// drag_target (N,3) or (0,3) (the forcing); pressure (N,) (the warm start); reinit_cap
    /// m, last_dt s, steps (the reseeding clock and seed), last_volume and volume_target m³
    /// and the last divergence source (source 1/s, source_cells) of the volume budget, time
    /// s. Everything the next
    /// `advance` reads: `set_state` of it continues bit for bit.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.sim.state();
        let d = PyDict::new(py);
        d.set_item("phi", PyArray1::from_vec(py, s.phi))?;
        let [u, v, w] = s.vel.u;
        d.set_item("u", PyArray1::from_vec(py, u))?;
        d.set_item("v", PyArray1::from_vec(py, v))?;
        d.set_item("w", PyArray1::from_vec(py, w))?;
        d.set_item("particle_x", to_numpy_rows(py, s.particles.pos)?)?;
        d.set_item("particle_sign", PyArray1::from_vec(py, s.particles.sign))?;
        d.set_item("particle_radius", PyArray1::from_vec(py, s.particles.radius))?;
        d.set_item("solid_phi", PyArray1::from_vec(py, s.solid_phi))?;
        d.set_item("solid_velocity", to_numpy_rows(py, s.solid_vel)?)?;
        d.set_item("acceleration", to_numpy_rows(py, s.forcing.acceleration)?)?;
        d.set_item("drag_k", PyArray1::from_vec(py, s.forcing.drag_k))?;
        d.set_item("drag_target", to_numpy_rows(py, s.forcing.drag_target)?)?;
        d.set_item("pressure", PyArray1::from_vec(py, s.q))?;
        d.set_item("reinit_cap", s.reinit_cap)?;
        d.set_item("last_dt", s.last_dt)?;
        d.set_item("steps", s.steps)?;
        d.set_item("last_volume", s.last_volume)?;
        d.set_item("volume_target", s.volume_target)?;
        d.set_item("source", s.source.0)?;
        d.set_item("source_cells", s.source.1)?;
        d.set_item("time", s.time)?;
        Ok(d)
    }

    /// set_state(dict from `state()` of a solver on the same grid).
    fn set_state(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let s = WaterState {
            phi: state_flat(state, "phi")?,
            vel: FaceField { u: [state_flat(state, "u")?, state_flat(state, "v")?, state_flat(state, "w")?] },
            particles: Particles { pos: state_rows(state, "particle_x")?, sign: state_flat(state, "particle_sign")?, radius: state_flat(state, "particle_radius")? },
            solid_phi: state_flat(state, "solid_phi")?,
            solid_vel: state_rows(state, "solid_velocity")?,
            forcing: Forcing { acceleration: state_rows(state, "acceleration")?, drag_k: state_flat(state, "drag_k")?, drag_target: state_rows(state, "drag_target")? },
            q: state_flat(state, "pressure")?,
            reinit_cap: state_item(state, "reinit_cap")?.extract()?,
            last_dt: state_item(state, "last_dt")?.extract()?,
            steps: state_item(state, "steps")?.extract()?,
            last_volume: state_item(state, "last_volume")?.extract()?,
            volume_target: state_item(state, "volume_target")?.extract()?,
            source: (state_item(state, "source")?.extract()?, state_item(state, "source_cells")?.extract()?),
            time: state_item(state, "time")?.extract()?,
        };
        self.sim.set_state(s).map_err(state_error)
    }

    /// Marker particle count.
    #[getter]
    fn particle_count(&self) -> usize {
        self.sim.particles.len()
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<WaterSim>()?;
    Ok(())
}
