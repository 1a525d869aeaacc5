//! Bindings of the hair–water coupling (kdsm_core::coupling): porosity, the per-cell drag
//! hook, sampling of water fields, the wetness model and the vertex gather. Conversions only.
use kdsm_core::coupling::{cells, porosity, sample, strand_drag, transfer, wetness};
use kdsm_core::geometry::tet_locator::TetLocator;
use kdsm_core::water::grid::MacGrid;
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_count, check_index_list, check_indices, flat, rows, to_numpy_rows};
use crate::core::strand_offsets_arg;

fn grid_arg(dims: [usize; 3], h: f64, origin: [f64; 3]) -> PyResult<MacGrid> {
    if dims.iter().any(|&n| n < 1) || !(h > 0.0) || origin.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err("dims, h, origin: expected at least one cell per axis, h > 0 m and a finite origin"));
    }
    Ok(MacGrid::new(dims, h, origin))
}

/// The deformed KDSM and the hair, checked: (vertices, tets, points, offsets, radius).
#[allow(clippy::type_complexity)]
fn hair_args<'a>(
    kdsm_vertices: &'a PyReadonlyArray2<'_, f32>,
    tets: &'a PyReadonlyArray2<'_, u32>,
    points: &'a PyReadonlyArray2<'_, f32>,
    strand_offsets: &'a PyReadonlyArray1<'_, u32>,
    radius: &'a PyReadonlyArray1<'_, f32>,
    hairs_per_strand: f64,
) -> PyResult<(&'a [[f32; 3]], &'a [[u32; 4]], &'a [[f32; 3]], &'a [u32], &'a [f32])> {
    let v = rows::<f32, 3>(kdsm_vertices, "kdsm_vertices", "float32")?;
    let t = rows::<u32, 4>(tets, "tets", "uint32")?;
    check_indices(t, v.len(), "tets")?;
    let p = rows::<f32, 3>(points, "points", "float32")?;
    let off = strand_offsets_arg(strand_offsets, p.len())?;
    let r = flat(radius, "radius", Some(p.len()))?;
    if r.iter().any(|x| !(*x >= 0.0)) {
        return Err(PyValueError::new_err("radius: expected non-negative hair radii in m"));
    }
    if !(hairs_per_strand >= 0.0) {
        return Err(PyValueError::new_err("hairs_per_strand: expected a non-negative count"));
    }
    Ok((v, t, p, off, r))
}

/// hair_porosity(kdsm_vertices (V,3) f32 m, tets (T,4) u32, points (P,3) f32 m,
/// strand_offsets (S+1,) u32, radius (P,) f32 m, hairs_per_strand) -> (porosity (T,) f64,
/// hair_volume (T,) f64 m³): the hair volume fraction of each deformed KDSM tet, each
/// segment's n·ℓ·π r² given to the tet holding its midpoint.
#[pyfunction]
fn hair_porosity<'py>(
    py: Python<'py>,
    kdsm_vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets: PyReadonlyArray1<'py, u32>,
    radius: PyReadonlyArray1<'py, f32>,
    hairs_per_strand: f64,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
    let (v, t, p, off, r) = hair_args(&kdsm_vertices, &tets, &points, &strand_offsets, &radius, hairs_per_strand)?;
    let (por, vol) = py.detach(|| {
        let loc = TetLocator::new(v, t);
        porosity::tet_porosity(v, t, &loc, p, off, r, hairs_per_strand, &[])
    });
    Ok((PyArray1::from_vec(py, por), PyArray1::from_vec(py, vol)))
}

/// hair_water_drag(dims (nx,ny,nz), h m, origin (3,) m, kdsm_vertices (V,3) f32 m, tets (T,4)
/// u32, points (P,3) f32 m, strand_offsets (S+1,) u32, radius (P,) f32 m, hairs_per_strand,
/// node_velocity (V,3) f64 m/s, k 1/s, hint (P,) u32 tets to try first or None) -> dict: `porosity` (T,), `hair_volume` (T,) m³,
/// `drag_k` (N,) 1/s, `drag_target` (N,3) m/s (for WaterSim.set_forcing) and `drag_cells`.
/// The segments are located in the deformed KDSM by a point locator, the cell centres by
/// visiting the cells of each hair tet's bounding box.
#[pyfunction]
#[pyo3(signature = (dims, h, origin, kdsm_vertices, tets, points, strand_offsets, radius, hairs_per_strand,
    node_velocity, k, hint = None))]
#[allow(clippy::too_many_arguments)]
fn hair_water_drag<'py>(
    py: Python<'py>,
    dims: [usize; 3],
    h: f64,
    origin: [f64; 3],
    kdsm_vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets: PyReadonlyArray1<'py, u32>,
    radius: PyReadonlyArray1<'py, f32>,
    hairs_per_strand: f64,
    node_velocity: PyReadonlyArray2<'py, f64>,
    k: f64,
    hint: Option<PyReadonlyArray1<'py, u32>>,
) -> PyResult<Bound<'py, PyDict>> {
    let grid = grid_arg(dims, h, origin)?;
    let (v, t, p, off, r) = hair_args(&kdsm_vertices, &tets, &points, &strand_offsets, &radius, hairs_per_strand)?;
    let nv = rows::<f64, 3>(&node_velocity, "node_velocity", "float64")?;
    check_count("node_velocity", nv.len(), v.len(), "rows, one per KDSM vertex")?;
    if !(k >= 0.0) || !k.is_finite() {
        return Err(PyValueError::new_err("k: expected a finite non-negative drag rate in 1/s"));
    }
    let hint = match &hint {
        Some(h) => {
            let h = flat(h, "hint", Some(p.len()))?;
            check_index_list(h, t.len(), "hint", "tets")?;
            h
        }
        None => &[],
    };
    let (por, vol, drag) = py.detach(|| {
        let loc = TetLocator::new(v, t);
        let (por, vol) = porosity::tet_porosity(v, t, &loc, p, off, r, hairs_per_strand, hint);
        let drag = cells::cell_drag(&grid, v, t, &por, nv, k);
        (por, vol, drag)
    });
    let d = PyDict::new(py);
    d.set_item("drag_cells", drag.cells)?;
    d.set_item("porosity", PyArray1::from_vec(py, por))?;
    d.set_item("hair_volume", PyArray1::from_vec(py, vol))?;
    d.set_item("drag_k", PyArray1::from_vec(py, drag.drag_k))?;
    d.set_item("drag_target", to_numpy_rows(py, drag.drag_target)?)?;
    Ok(d)
}

/// sample_cells(dims, h m, origin (3,) m, values (N,) f64, points (P,3) f32 m, outside) ->
/// (P,) f64: a cell-centred field (x fastest) at the points, trilinear; `outside` beyond the domain.
#[pyfunction]
fn sample_cells<'py>(
    py: Python<'py>,
    dims: [usize; 3],
    h: f64,
    origin: [f64; 3],
    values: PyReadonlyArray1<'py, f64>,
    points: PyReadonlyArray2<'py, f32>,
    outside: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let grid = grid_arg(dims, h, origin)?;
    let vals = flat(&values, "values", Some(grid.cell_count()))?;
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    let out = py.detach(|| sample::sample_scalar(&grid, vals, p, outside));
    Ok(PyArray1::from_vec(py, out))
}

/// sample_cell_vectors(dims, h m, origin (3,) m, values (N,3) f64, points (P,3) f32 m) ->
/// (P,3) f64: a cell-centred vector field at the points, trilinear; zero beyond the domain.
#[pyfunction]
fn sample_cell_vectors<'py>(
    py: Python<'py>,
    dims: [usize; 3],
    h: f64,
    origin: [f64; 3],
    values: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let grid = grid_arg(dims, h, origin)?;
    let vals = rows::<f64, 3>(&values, "values", "float64")?;
    check_count("values", vals.len(), grid.cell_count(), "rows, one per cell")?;
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    let out = py.detach(|| sample::sample_vector(&grid, vals, p));
    Ok(to_numpy_rows(py, out)?.into_any())
}

/// strand_water_drag(dims, h m, origin (3,) m, phi (N,) f64 m, velocity (N,3) f64 m/s, points
/// (P,3) f32 m, rate 1/s) -> (rate (P,) f64 1/s, flow (P,3) f64 m/s): the water's drag on
/// simulated strand particles (kdsm_core::coupling::strand_drag): `rate` where the particle
/// is under water (phi < 0 there), 0 elsewhere, toward the water velocity there.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn strand_water_drag<'py>(
    py: Python<'py>,
    dims: [usize; 3],
    h: f64,
    origin: [f64; 3],
    phi: PyReadonlyArray1<'py, f64>,
    velocity: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f32>,
    rate: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let grid = grid_arg(dims, h, origin)?;
    let ph = flat(&phi, "phi", Some(grid.cell_count()))?;
    let vel = rows::<f64, 3>(&velocity, "velocity", "float64")?;
    check_count("velocity", vel.len(), grid.cell_count(), "rows, one per cell")?;
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    if !(rate >= 0.0 && rate.is_finite()) {
        return Err(PyValueError::new_err(format!("rate: expected a non-negative drag rate in 1/s, got {rate}")));
    }
    let (rates, flows): (Vec<f64>, Vec<[f64; 3]>) = py.detach(|| strand_drag::strand_water_drag(&grid, ph, vel, p, rate).into_iter().unzip());
    Ok((PyArray1::from_vec(py, rates), to_numpy_rows(py, flows)?).into_pyobject(py)?.into_any())
}

/// wetness_step(wetness (P,) f64, phi (P,) f64 m, points (P,3) f32 m, strand_offsets (S+1,)
/// u32, dt s, absorption 1/s, retention [0,1], drip 1/s, dry 1/s, diffusion m²/s) -> (P,)
/// f64: one frame of the wetness model (kdsm_core::coupling::wetness), submerged where phi < 0.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn wetness_step<'py>(
    py: Python<'py>,
    wetness: PyReadonlyArray1<'py, f64>,
    phi: PyReadonlyArray1<'py, f64>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets: PyReadonlyArray1<'py, u32>,
    dt: f64,
    absorption: f64,
    retention: f64,
    drip: f64,
    dry: f64,
    diffusion: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    let off = strand_offsets_arg(&strand_offsets, p.len())?;
    let w = flat(&wetness, "wetness", Some(p.len()))?;
    let ph = flat(&phi, "phi", Some(p.len()))?;
    if [absorption, drip, dry, diffusion].iter().any(|x| !(*x >= 0.0) || !x.is_finite()) {
        return Err(PyValueError::new_err("absorption, drip, dry, diffusion: expected finite non-negative rates"));
    }
    if !(0.0..=1.0).contains(&retention) {
        return Err(PyValueError::new_err(format!("retention: expected a wetness in [0, 1], got {retention}")));
    }
    if !(dt > 0.0) {
        return Err(PyValueError::new_err("dt: expected a positive time step in seconds"));
    }
    let params = wetness::WetnessParams { absorption, retention, drip, dry, diffusion };
    let mut out = w.to_vec();
    py.detach(|| wetness::step_wetness(&mut out, ph, p, off, &params, dt));
    Ok(PyArray1::from_vec(py, out))
}

/// wetness_look(look (P,) f64, wetness (P,) f64, phi (P,) f64 m, speed (P,) or (1,) f64 1/s,
/// dt s) -> (P,) f64: the style look after one frame, following the wetness of particles out
/// of the water (0 under it) at `speed` (inf: no lag).
#[pyfunction]
fn wetness_look<'py>(
    py: Python<'py>,
    look: PyReadonlyArray1<'py, f64>,
    wetness: PyReadonlyArray1<'py, f64>,
    phi: PyReadonlyArray1<'py, f64>,
    speed: PyReadonlyArray1<'py, f64>,
    dt: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let l = flat(&look, "look", None)?;
    let w = flat(&wetness, "wetness", Some(l.len()))?;
    let ph = flat(&phi, "phi", Some(l.len()))?;
    let sp = flat(&speed, "speed", None)?;
    if sp.len() != 1 && sp.len() != l.len() {
        return Err(PyValueError::new_err(format!("speed: expected 1 or {} values, got {}", l.len(), sp.len())));
    }
    if sp.iter().any(|x| !(*x >= 0.0)) || !(dt > 0.0) {
        return Err(PyValueError::new_err("speed, dt: expected non-negative speeds (1/s) and a positive dt (s)"));
    }
    let mut out = l.to_vec();
    py.detach(|| wetness::step_look(&mut out, w, ph, sp, dt));
    Ok(PyArray1::from_vec(py, out))
}

/// gather_at_vertices(vertex_count, tets (T,4) u32, tet (P,) u32, bary (P,3) f32, values
/// (P,) f64) -> (sum (V,) f64, weight (V,) f64): Σ w·value and Σ w per KDSM vertex over the
/// particles' embedding weights (negative ones as 0).
#[pyfunction]
fn gather_at_vertices<'py>(
    py: Python<'py>,
    vertex_count: usize,
    tets: PyReadonlyArray2<'py, u32>,
    tet: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
    values: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    check_indices(t, vertex_count, "tets")?;
    let pt = flat(&tet, "tet", None)?;
    check_index_list(pt, t.len(), "tet", "tets")?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    check_count("bary", b.len(), pt.len(), "rows, one per particle")?;
    let v = flat(&values, "values", Some(pt.len()))?;
    let (s, w) = py.detach(|| transfer::gather_at_vertices(vertex_count, t, pt, b, v));
    Ok((PyArray1::from_vec(py, s), PyArray1::from_vec(py, w)))
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hair_porosity, m)?)?;
    m.add_function(wrap_pyfunction!(hair_water_drag, m)?)?;
    m.add_function(wrap_pyfunction!(sample_cells, m)?)?;
    m.add_function(wrap_pyfunction!(sample_cell_vectors, m)?)?;
    m.add_function(wrap_pyfunction!(strand_water_drag, m)?)?;
    m.add_function(wrap_pyfunction!(wetness_step, m)?)?;
    m.add_function(wrap_pyfunction!(wetness_look, m)?)?;
    m.add_function(wrap_pyfunction!(gather_at_vertices, m)?)?;
    Ok(())
}
