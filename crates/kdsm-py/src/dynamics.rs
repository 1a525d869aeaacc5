//! Bindings of the hair dynamics (kdsm_core::dynamics): a `HairSim` object holding the
//! sequential simulation state, stepped one frame at a time. Conversions only.
use kdsm_core::dynamics::activation::{ActivationParams, Triggers};
use kdsm_core::dynamics::collision::Collider;
use kdsm_core::dynamics::hair::{self, HairSetup, Link, StrandKind};
use kdsm_core::dynamics::strand::{StrandRest, StrandStiffness};
use kdsm_core::dynamics::substeps::SubstepParams;
use kdsm_core::dynamics::vec3::from_f32;
use kdsm_core::geometry::body_distance::BodyDistance;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_indices, flat, rows, to_numpy_rows};

/// HairSim(strand_offsets (S+1,) u32, rest_points (P,3) f32, mass (P,) f64, kinds (S,) u8
/// (0 hardbound, 1 shape preserving, 2 simulated), guide (S,) i64 (-1 none), guide_k N,
/// clump (S,) i64 (-1 none), clump_k N, targets (P,3) f32, max_active (-1 = all, always
/// active), contact_margin m (<0 off), deviation m (<0 off), settle_time s, return_time s,
/// gravity_y m/s², max_substeps): individual hairs anchored to their kinematic targets.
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
            triggers: Triggers { contact_margin: (contact_margin >= 0.0).then_some(contact_margin), region: None, window: None, deviation: (deviation >= 0.0).then_some(deviation) },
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

    /// step(targets (P,3) f32, frame_dt s, capsules (C,7) f64 [a0 xyz, a1 xyz... see below],
    /// body_vertices (N,3) f32, body_triangles (M,3) u32, thickness m) -> (points (P,3) f32, dict):
    /// one frame. Each capsule row is a_start(3), a_end(3), b_start(3), b_end(3), radius (13
    /// values); capsules trigger activation. An empty body skips body collisions.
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
        let sim = &mut self.sim;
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

/// Adds this file's classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HairSim>()?;
    Ok(())
}
