//! Bindings of the dynamics (kdsm_core::dynamics): `HairSim` (individual hairs) and
//! `DynamicMesh` (the dynamic KDSM), each holding sequential simulation state, stepped one
//! frame at a time. Conversions only.
use kdsm_core::dynamics::activation::{ActivationParams, StrandMode, Triggers};
use kdsm_core::dynamics::collision::Collider;
use kdsm_core::dynamics::hair::{self, HairSetup, HairState, Link, StrandKind};
use kdsm_core::dynamics::mesh::{self, MeshParams, MeshState};
use kdsm_core::dynamics::strand::{StrandRest, StrandStiffness};
use kdsm_core::dynamics::substeps::SubstepParams;
use kdsm_core::dynamics::vec3::{from_f32, to_f32};
use kdsm_core::geometry::body_distance::BodyDistance;
use numpy::{Element, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_count, check_indices, flat, flat_of, rows, rows_of, to_numpy_rows};

/// Entry `key` of a state dict (see the `state()` methods); a missing one is a ValueError.
pub(crate) fn state_item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("state: missing entry {key:?}")))
}

/// State entry `key` as (N,3) rows of f64.
pub(crate) fn state_rows(d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<[f64; 3]>> {
    Ok(rows_of::<f64, 3>(&state_item(d, key)?, key)?.to_vec())
}

/// State entry `key` as (N,) values.
pub(crate) fn state_flat<T: Element + Copy>(d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<T>> {
    Ok(flat_of::<T>(&state_item(d, key)?, key, None)?.to_vec())
}

/// A refused `set_state` (sizes of another simulation) as a ValueError.
pub(crate) fn state_error(e: String) -> PyErr {
    PyValueError::new_err(format!("state: {e}"))
}

/// HairSim(strand_offsets (S+1,) u32, rest_points (P,3) f32, mass (P,) f64, kinds (S,) u8
/// (0 hardbound, 1 shape preserving, 2 simulated), guide (S,) i64 (-1 none), guide_k N,
/// clump (S,) i64 (-1 none), clump_k N, targets (P,3) f32, max_active (-1 = all, always
/// active), contact_margin m (<0 off), deviation m (<0 off), settle_time s, return_time s,
/// gravity_y m/s², max_substeps, window_start s, window_end s (strands simulated only on
/// frames ending inside [window_start, window_end]; -inf, inf: always), region (6,) f64
/// [lo xyz, hi xyz] m or (0,) (adaptive activation: a strand with a target particle in this
/// box fires)): individual hairs anchored to their kinematic targets.
#[pyclass(module = "kdsm._core")]
pub struct HairSim {
    sim: hair::HairSim,
}

fn strand_indices(a: &[i64], s: usize, name: &str) -> PyResult<()> {
    if a.len() != s {
        return Err(PyValueError::new_err(format!("{name}: expected {s} values (one per strand), got {}", a.len())));
    }
    if let Some(bad) = a.iter().find(|&&x| x >= s as i64 || x < -1) {
        return Err(PyValueError::new_err(format!("{name}: strand index {bad} out of range")));
    }
    Ok(())
}

#[pymethods]
impl HairSim {
    /// set_triggered(strands (S,) or (0,) bool): strands whose activation trigger fires from
    /// outside (e.g. touching water) on the frames that follow, until set again.
    fn set_triggered(&mut self, strands: PyReadonlyArray1<'_, bool>) -> PyResult<()> {
        let t = flat(&strands, "strands", None)?;
        let s = self.sim.modes.len();
        if !t.is_empty() && t.len() != s {
            return Err(PyValueError::new_err(format!("strands: expected {s} flags (one per strand) or none, got {}", t.len())));
        }
        self.sim.triggered = t.to_vec();
        Ok(())
    }

    /// set_drag(rate (P,) or (0,) f64 1/s, flow (P,3) or (0,3) f64 m/s): the external-force
    /// hook, a drag `rate · mass · (flow − v)` on each particle on the frames that follow,
    /// until set again (none when empty; e.g. the water's, kdsm_core::coupling::strand_drag).
    fn set_drag(&mut self, rate: PyReadonlyArray1<'_, f64>, flow: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let r = flat(&rate, "rate", None)?;
        let f = rows::<f64, 3>(&flow, "flow", "float64")?;
        let p = self.sim.x.len();
        if r.len() != f.len() || (!r.is_empty() && r.len() != p) {
            return Err(PyValueError::new_err(format!("rate, flow: expected {p} rows each (one per particle) or none, got {} and {}", r.len(), f.len())));
        }
        if r.iter().any(|x| !(*x >= 0.0 && x.is_finite())) || f.iter().flatten().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err("rate, flow: expected finite values, rates non-negative (1/s)"));
        }
        self.sim.drag = r.iter().copied().zip(f.iter().copied()).collect();
        Ok(())
    }

    /// state() -> dict of numpy arrays: x, v (P,3) f64 m, m/s; mode (S,) u8 (0 kinematic, 1
    /// active, 2 returning) with clock (S,) f64 s (since the last trigger / since the return
    /// began); return_offset, return_velocity (P,3) f64 (the analytic return's start);
    /// targets, target_velocity (P,3) f64 (the last frame's); time s; triggered (S,) or (0,)
    /// bool. What the next `step` reads: `set_state` of it continues bit for bit.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.sim.state();
        let d = PyDict::new(py);
        d.set_item("x", to_numpy_rows(py, s.x)?)?;
        d.set_item("v", to_numpy_rows(py, s.v)?)?;
        let (mode, clock): (Vec<u8>, Vec<f64>) = s
            .modes
            .iter()
            .map(|m| match *m {
                StrandMode::Kinematic => (0, 0.0),
                StrandMode::Active { quiet } => (1, quiet),
                StrandMode::Returning { since } => (2, since),
            })
            .unzip();
        d.set_item("mode", PyArray1::from_vec(py, mode))?;
        d.set_item("clock", PyArray1::from_vec(py, clock))?;
        let (ro, rv): (Vec<[f64; 3]>, Vec<[f64; 3]>) = s.ret.into_iter().unzip();
        d.set_item("return_offset", to_numpy_rows(py, ro)?)?;
        d.set_item("return_velocity", to_numpy_rows(py, rv)?)?;
        d.set_item("targets", to_numpy_rows(py, s.targets)?)?;
        d.set_item("target_velocity", to_numpy_rows(py, s.target_velocity)?)?;
        d.set_item("time", s.time)?;
        d.set_item("triggered", PyArray1::from_vec(py, s.triggered))?;
        Ok(d)
    }

    /// set_state(dict from `state()` of a simulation of the same groom).
    fn set_state(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let mode = state_flat::<u8>(state, "mode")?;
        let clock = state_flat::<f64>(state, "clock")?;
        if clock.len() != mode.len() {
            return Err(state_error(format!("clock: expected {} values (one per strand), got {}", mode.len(), clock.len())));
        }
        let modes = mode
            .iter()
            .zip(&clock)
            .map(|(&m, &c)| match m {
                0 => Ok(StrandMode::Kinematic),
                1 => Ok(StrandMode::Active { quiet: c }),
                2 => Ok(StrandMode::Returning { since: c }),
                _ => Err(state_error(format!("mode: expected 0, 1 or 2, got {m}"))),
            })
            .collect::<PyResult<Vec<_>>>()?;
        let ro = state_rows(state, "return_offset")?;
        let rv = state_rows(state, "return_velocity")?;
        if ro.len() != rv.len() {
            return Err(state_error(format!("return_velocity: expected {} rows, got {}", ro.len(), rv.len())));
        }
        let s = HairState {
            x: state_rows(state, "x")?,
            v: state_rows(state, "v")?,
            modes,
            ret: ro.into_iter().zip(rv).collect(),
            targets: state_rows(state, "targets")?,
            target_velocity: state_rows(state, "target_velocity")?,
            time: state_item(state, "time")?.extract()?,
            triggered: state_flat::<bool>(state, "triggered")?,
        };
        self.sim.set_state(s).map_err(state_error)
    }

    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        strand_offsets: PyReadonlyArray1<'_, u32>,
        rest_points: PyReadonlyArray2<'_, f32>,
        mass: PyReadonlyArray1<'_, f64>,
        kinds: PyReadonlyArray1<'_, u8>,
        guide: PyReadonlyArray1<'_, i64>,
        guide_k: f64,
        clump: PyReadonlyArray1<'_, i64>,
        clump_k: f64,
        targets: PyReadonlyArray2<'_, f32>,
        max_active: i64,
        contact_margin: f64,
        deviation: f64,
        settle_time: f64,
        return_time: f64,
        gravity_y: f64,
        max_substeps: usize,
        window_start: f64,
        window_end: f64,
        region: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<HairSim> {
        let rp = rows::<f32, 3>(&rest_points, "rest_points", "float32")?;
        let p = rp.len();
        let off = flat(&strand_offsets, "strand_offsets", None)?;
        if off.is_empty() || off[0] != 0 || *off.last().unwrap() as usize != p || off.windows(2).any(|w| w[1] < w[0]) {
            return Err(PyValueError::new_err(format!("strand_offsets: expected non-decreasing offsets from 0 to {p}")));
        }
        let s = off.len() - 1;
        let m = flat(&mass, "mass", Some(p))?;
        if m.iter().any(|x| !(*x > 0.0)) {
            return Err(PyValueError::new_err("mass: expected positive masses in kg"));
        }
        if window_start.is_nan() || window_end.is_nan() || window_end < window_start {
            return Err(PyValueError::new_err(format!("window_start, window_end: expected start <= end in s, got {window_start}, {window_end}")));
        }
        let r = flat(&region, "region", None)?;
        if !(r.is_empty() || r.len() == 6) {
            return Err(PyValueError::new_err(format!("region: expected 6 values (lo xyz, hi xyz) or none, got {}", r.len())));
        }
        let region = (r.len() == 6).then(|| ([r[0], r[1], r[2]], [r[3], r[4], r[5]]));
        let k = flat(&kinds, "kinds", Some(s))?;
        let g = flat(&guide, "guide", None)?;
        strand_indices(g, s, "guide")?;
        let c = flat(&clump, "clump", None)?;
        strand_indices(c, s, "clump")?;
        let t = rows::<f32, 3>(&targets, "targets", "float32")?;
        if t.len() != p {
            return Err(PyValueError::new_err(format!("targets: expected {p} rows, got {}", t.len())));
        }
        let rest64: Vec<[f64; 3]> = rp.iter().map(|q| from_f32(*q)).collect();
        let kinds: Vec<StrandKind> = k.iter().map(|&x| match x { 0 => StrandKind::Hardbound, 1 => StrandKind::ShapePreserving, _ => StrandKind::Simulated }).collect();
        let links = (0..s)
            .map(|i| {
                let gl = (g[i] >= 0).then(|| Link { other: g[i] as u32, k: guide_k, keep_offset: true });
                let cl = (c[i] >= 0 && c[i] as usize != i).then(|| Link { other: c[i] as u32, k: clump_k, keep_offset: false });
                [gl, cl]
            })
            .collect();
        let activation = ActivationParams {
            always_active: max_active < 0,
            max_active: if max_active < 0 { usize::MAX } else { max_active as usize },
            settle_time,
            return_time,
            triggers: Triggers { contact_margin: (contact_margin >= 0.0).then_some(contact_margin), region, deviation: (deviation >= 0.0).then_some(deviation) },
            window: (window_start.is_finite() || window_end.is_finite()).then_some((window_start, window_end)),
        };
        let setup = HairSetup {
            rest: StrandRest::new(off, &rest64, m),
            kinds,
            links,
            shape_preserving: StrandStiffness::shape_preserving(),
            simulated: StrandStiffness::simulated(),
            gravity: [0.0, gravity_y, 0.0],
            activation,
            substeps: SubstepParams { max_substeps: max_substeps.max(1), ..Default::default() },
            length_preservation: true,
        };
        let t64: Vec<[f64; 3]> = t.iter().map(|q| from_f32(*q)).collect();
        Ok(HairSim { sim: hair::HairSim::new(setup, &t64) })
    }

    /// step(targets (P,3) f32, frame_dt s, capsules (C,13) f64, body_vertices (N,3) f32,
    /// body_triangles (M,3) u32, thickness m, time s) -> (points (P,3) f32, dict): one frame
    /// ending at scene time `time` (the simulation's clock is set to it, so the activation
    /// window is in scene time whatever frame the run started at). Each capsule row is
    /// a_start(3), a_end(3), b_start(3), b_end(3), radius (13 values); capsules trigger
    /// activation. An empty body skips body collisions.
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        targets: PyReadonlyArray2<'py, f32>,
        frame_dt: f64,
        capsules: PyReadonlyArray2<'py, f64>,
        body_vertices: PyReadonlyArray2<'py, f32>,
        body_triangles: PyReadonlyArray2<'py, u32>,
        thickness: f64,
        time: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = rows::<f32, 3>(&targets, "targets", "float32")?;
        if t.len() != self.sim.x.len() {
            return Err(PyValueError::new_err(format!("targets: expected {} rows, got {}", self.sim.x.len(), t.len())));
        }
        if !(frame_dt > 0.0) {
            return Err(PyValueError::new_err("frame_dt: expected a positive time step in seconds"));
        }
        let caps = rows::<f64, 13>(&capsules, "capsules", "float64")?;
        let bv = rows::<f32, 3>(&body_vertices, "body_vertices", "float32")?;
        let bt = rows::<u32, 3>(&body_triangles, "body_triangles", "uint32")?;
        check_indices(bt, bv.len(), "body_triangles")?;
        if !time.is_finite() {
            return Err(PyValueError::new_err("time: expected a finite scene time in seconds"));
        }
        let sim = &mut self.sim;
        sim.time = time - frame_dt;
        let (points, report) = py.detach(|| {
            let t64: Vec<[f64; 3]> = t.iter().map(|q| from_f32(*q)).collect();
            let body = (!bt.is_empty()).then(|| BodyDistance::new(bv, bt));
            let colliders: Vec<Collider> = body.iter().map(|d| Collider::Field { distance: d, thickness, max_depth: 0.02 }).collect();
            let triggers: Vec<Collider> = caps
                .iter()
                .map(|c| Collider::Capsule { a: [[c[0], c[1], c[2]], [c[3], c[4], c[5]]], b: [[c[6], c[7], c[8]], [c[9], c[10], c[11]]], radius: c[12], thickness: 0.0 })
                .collect();
            let r = sim.step_frame(&t64, frame_dt, &colliders, &triggers);
            (sim.positions_f32(), r)
        });
        let d = PyDict::new(py);
        d.set_item("active_strands", report.active_strands)?;
        d.set_item("returning_strands", report.returning_strands)?;
        d.set_item("substeps", report.substeps)?;
        d.set_item("max_penetration", report.max_penetration)?;
        d.set_item("failed_solves", report.failed_solves)?;
        Ok((to_numpy_rows(py, points)?, d).into_pyobject(py)?.into_any())
    }
}

/// DynamicMesh(rest (V,3) f32 reference KDSM vertices m, tets (T,4) u32, mass (V,) f64 kg,
/// start (V,3) f32 KDSM pose it starts at rest on, k_edge N, k_altitude N, k_anchor N, zeta,
/// gravity (3,) f64 m/s², max_substeps): a dynamic copy of the KDSM, each vertex tied to its
/// KDSM twin by a zero-length spring (kdsm_core::dynamics::mesh).
#[pyclass(module = "kdsm._core")]
pub struct DynamicMesh {
    mesh: mesh::DynamicMesh,
}

fn vec3_arg(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; 3]> {
    let g = flat(a, name, Some(3))?;
    Ok([g[0], g[1], g[2]])
}

#[pymethods]
impl DynamicMesh {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        rest: PyReadonlyArray2<'_, f32>,
        tets: PyReadonlyArray2<'_, u32>,
        mass: PyReadonlyArray1<'_, f64>,
        start: PyReadonlyArray2<'_, f32>,
        k_edge: f64,
        k_altitude: f64,
        k_anchor: f64,
        zeta: f64,
        gravity: PyReadonlyArray1<'_, f64>,
        max_substeps: usize,
    ) -> PyResult<DynamicMesh> {
        let r = rows::<f32, 3>(&rest, "rest", "float32")?;
        let n = r.len();
        let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
        check_indices(t, n, "tets")?;
        let m = flat(&mass, "mass", Some(n))?;
        if m.iter().any(|x| !(*x > 0.0)) {
            return Err(PyValueError::new_err("mass: expected positive vertex masses in kg"));
        }
        let s = rows::<f32, 3>(&start, "start", "float32")?;
        check_count("start", s.len(), n, "rows, one per vertex")?;
        if [k_edge, k_altitude, k_anchor, zeta].iter().any(|k| !(*k >= 0.0)) {
            return Err(PyValueError::new_err("k_edge, k_altitude, k_anchor, zeta: expected non-negative values"));
        }
        let mut params = MeshParams { k_edge, k_altitude, k_anchor, zeta, gravity: vec3_arg(&gravity, "gravity")?, ..Default::default() };
        params.substeps.max_substeps = max_substeps.max(1);
        let r64: Vec<[f64; 3]> = r.iter().map(|q| from_f32(*q)).collect();
        let s64: Vec<[f64; 3]> = s.iter().map(|q| from_f32(*q)).collect();
        Ok(DynamicMesh { mesh: mesh::DynamicMesh::new(&r64, t, m, &s64, params) })
    }

    /// step(kdsm (V,3) f32 skinned KDSM pose m, frame_dt s, extra_mass (V,) or (0,) f64 kg,
    /// drag (V,) or (0,) f64 N·s/m, flow (V,3) or (0,3) f64 m/s) -> (vertices (V,3) f32, dict):
    /// one frame toward `kdsm`; the dict holds substeps, cg_iterations, cg_residual and
    /// max_offset (m, largest vertex distance from its KDSM twin).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        kdsm: PyReadonlyArray2<'py, f32>,
        frame_dt: f64,
        extra_mass: PyReadonlyArray1<'py, f64>,
        drag: PyReadonlyArray1<'py, f64>,
        flow: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.mesh.x.len();
        let k = rows::<f32, 3>(&kdsm, "kdsm", "float32")?;
        check_count("kdsm", k.len(), n, "rows, one per vertex")?;
        if !(frame_dt > 0.0) {
            return Err(PyValueError::new_err("frame_dt: expected a positive time step in seconds"));
        }
        let em = flat(&extra_mass, "extra_mass", None)?;
        let dr = flat(&drag, "drag", None)?;
        let fl = rows::<f64, 3>(&flow, "flow", "float64")?;
        for (name, len) in [("extra_mass", em.len()), ("drag", dr.len()), ("flow", fl.len())] {
            if len != 0 && len != n {
                return Err(PyValueError::new_err(format!("{name}: expected {n} values (one per vertex) or none, got {len}")));
            }
        }
        if em.iter().any(|x| !(*x >= 0.0)) || dr.iter().any(|x| !(*x >= 0.0)) {
            return Err(PyValueError::new_err("extra_mass, drag: expected non-negative values"));
        }
        let mesh = &mut self.mesh;
        let (x, r) = py.detach(|| {
            let k64: Vec<[f64; 3]> = k.iter().map(|q| from_f32(*q)).collect();
            let r = mesh.step_frame(&k64, frame_dt, em, dr, fl);
            (mesh.x.iter().map(|p| to_f32(*p)).collect::<Vec<_>>(), r)
        });
        let d = PyDict::new(py);
        d.set_item("substeps", r.substeps)?;
        d.set_item("cg_iterations", r.cg_iterations)?;
        d.set_item("cg_residual", r.cg_residual)?;
        d.set_item("max_offset", r.max_offset)?;
        Ok((to_numpy_rows(py, x)?, d).into_pyobject(py)?.into_any())
    }

    /// state() -> dict of numpy arrays: x, v (V,3) f64 m, m/s; kdsm (V,3) f64 m, the last
    /// frame's KDSM pose; gravity (3,) f64 m/s². What the next `step` reads: `set_state` of it
    /// continues bit for bit.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.mesh.state();
        let d = PyDict::new(py);
        d.set_item("x", to_numpy_rows(py, s.x)?)?;
        d.set_item("v", to_numpy_rows(py, s.v)?)?;
        d.set_item("kdsm", to_numpy_rows(py, s.kdsm)?)?;
        d.set_item("gravity", PyArray1::from_vec(py, s.gravity.to_vec()))?;
        Ok(d)
    }

    /// set_state(dict from `state()` of a mesh of the same KDSM).
    fn set_state(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let g = state_flat::<f64>(state, "gravity")?;
        if g.len() != 3 {
            return Err(state_error(format!("gravity: expected 3 values, got {}", g.len())));
        }
        let s = MeshState { x: state_rows(state, "x")?, v: state_rows(state, "v")?, kdsm: state_rows(state, "kdsm")?, gravity: [g[0], g[1], g[2]] };
        self.mesh.set_state(s).map_err(state_error)
    }

    /// (V,3) f32: the current vertex positions, m.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
        to_numpy_rows(py, self.mesh.x.iter().map(|p| to_f32(*p)).collect())
    }

    /// (V,3) f64: the current vertex velocities, m/s.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        to_numpy_rows(py, self.mesh.v.clone())
    }

    /// Gravity, (3,) m/s²; settable between frames.
    #[getter]
    fn gravity(&self) -> [f64; 3] {
        self.mesh.params.gravity
    }

    #[setter]
    fn set_gravity(&mut self, g: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        self.mesh.params.gravity = vec3_arg(&g, "gravity")?;
        Ok(())
    }

    /// Total energy, J (kinetic + edge + zero-length springs + gravity potential).
    fn energy(&self) -> f64 {
        self.mesh.energy()
    }
}

/// Adds this file's classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HairSim>()?;
    m.add_class::<DynamicMesh>()?;
    Ok(())
}
