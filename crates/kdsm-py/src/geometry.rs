//! Bindings: geometry (body signed distance, in a narrow band too, winding numbers, tet quality, inversion repair).
use kdsm_core::geometry::band_distance::band_signed_distances;
use kdsm_core::geometry::body_distance::BodyDistance;
use kdsm_core::geometry::fast_winding::FastWinding;
use kdsm_core::geometry::winding;
use kdsm_core::hair::folds;
use kdsm_core::mesh::quality;
use kdsm_core::skin::repair::{InversionRepair, RepairOptions};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_count, check_indices, flat_of, rows_of, to_numpy_rows, RowsArg};

/// The body mesh every query takes: (N,3) float32 vertices and (M,3) uint32 triangles whose
/// indices are checked here, so a bad index is a ValueError rather than a panic in kdsm-core.
fn mesh<'py>(
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
) -> PyResult<(RowsArg<'py, f32, 3>, RowsArg<'py, u32, 3>)> {
    let v = rows_of::<f32, 3>(vertices, "vertices")?;
    let t = rows_of::<u32, 3>(triangles, "triangles")?;
    check_indices(&t, v.len(), "triangles")?;
    Ok((v, t))
}

/// `mesh` plus the (P,3) float32 query points, in the order the arguments come.
#[allow(clippy::type_complexity)]
fn mesh_and_points<'py>(
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<(RowsArg<'py, f32, 3>, RowsArg<'py, u32, 3>, RowsArg<'py, f32, 3>)> {
    let (v, t) = mesh(vertices, triangles)?;
    Ok((v, t, rows_of::<f32, 3>(points, "points")?))
}

/// signed_distance(vertices (N,3) float32, triangles (M,3) uint32, points (P,3) float32) -> (P,) float32.
/// Signed distance (metres, negative inside) to a closed outward-oriented mesh.
#[pyfunction]
fn signed_distance<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let (v, t, p) = mesh_and_points(vertices, triangles, points)?;
    // Plain slices: the held arguments are not Send, and py.detach runs without the GIL.
    let (v, t, p) = (&*v, &*t, &*p);
    let out = py.detach(|| BodyDistance::new(v, t).signed_distances(p));
    Ok(PyArray1::from_vec(py, out))
}

/// closest_points(vertices, triangles, points, max_distance=inf) ->
/// (points (P,3) float32, signed_distance (P,) float32, triangle (P,) int64, bary (P,3) float32).
/// Where no surface point lies within max_distance: NaN point/bary, +inf distance, triangle -1.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, points, max_distance = f32::INFINITY))]
#[allow(clippy::type_complexity)]
fn closest_points<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    max_distance: f32,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f32>>)> {
    let (v, t, p) = mesh_and_points(vertices, triangles, points)?;
    let (v, t, p) = (&*v, &*t, &*p);
    let found = py.detach(|| BodyDistance::new(v, t).closest_many(p, max_distance));
    let nan = [f32::NAN; 3];
    let point: Vec<[f32; 3]> = found.iter().map(|c| c.map_or(nan, |c| c.point)).collect();
    let bary: Vec<[f32; 3]> = found.iter().map(|c| c.map_or(nan, |c| c.bary)).collect();
    let sd: Vec<f32> = found.iter().map(|c| c.map_or(f32::INFINITY, |c| c.signed_distance)).collect();
    let tri: Vec<i64> = found.iter().map(|c| c.map_or(-1, |c| c.triangle as i64)).collect();
    Ok((to_numpy_rows(py, point)?, PyArray1::from_vec(py, sd), PyArray1::from_vec(py, tri), to_numpy_rows(py, bary)?))
}

/// winding_numbers(vertices (N,3) float32, triangles (M,3) uint32, points (P,3) float32) -> (P,) float64.
#[pyfunction]
fn winding_numbers<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (v, t, p) = mesh_and_points(vertices, triangles, points)?;
    let (v, t, p) = (&*v, &*t, &*p);
    let out = py.detach(|| winding::winding_numbers(v, t, p));
    Ok(PyArray1::from_vec(py, out))
}

/// buried_triangles(vertices (N,3) float32, triangles (M,3) uint32) -> (M,) bool: the body
/// triangles inside the rest of the body (buried skin, `hair::folds`), by the fast winding
/// number just outside each.
#[pyfunction]
fn buried_triangles<'py>(py: Python<'py>, vertices: &Bound<'py, PyAny>, triangles: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (v, t) = mesh(vertices, triangles)?;
    let (v, t) = (&*v, &*t);
    let out = py.detach(|| FastWinding::new(v, t).buried_triangles(folds::PROBE_OFFSET, &BodyDistance::new(v, t).crossing_triangles()));
    Ok(PyArray1::from_vec(py, out))
}

/// tet_quality(vertices (V,3) float32, tets (T,4) uint32) ->
/// dict(min_dihedral_deg, max_aspect_ratio, inverted, tet_count).
#[pyfunction]
fn tet_quality<'py>(py: Python<'py>, vertices: &Bound<'py, PyAny>, tets: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let v = rows_of::<f32, 3>(vertices, "vertices")?;
    let t = rows_of::<u32, 4>(tets, "tets")?;
    check_indices(&t, v.len(), "tets")?;
    let (v, t) = (&*v, &*t);
    let q = py.detach(|| quality::tet_quality(v, t));
    let d = PyDict::new(py);
    d.set_item("min_dihedral_deg", q.min_dihedral_deg)?;
    d.set_item("max_aspect_ratio", q.max_aspect_ratio)?;
    d.set_item("inverted", q.inverted)?;
    d.set_item("tet_count", q.tet_count)?;
    Ok(d)
}

/// repair_inversions(rest (V,3) float32, tets (T,4) uint32, fixed (V,) bool, skinned (V,3) float32,
/// iterations=20) -> (repaired (V,3) float32, dict(inverted_before, inverted_after, iterations,
/// cg_iterations, untangled, left)): `left` lists every tet still inverted as dict(tet, volume
/// (m³), held_corners, why).
#[pyfunction]
#[pyo3(signature = (rest, tets, fixed, skinned, iterations = 20))]
fn repair_inversions<'py>(
    py: Python<'py>,
    rest: &Bound<'py, PyAny>,
    tets: &Bound<'py, PyAny>,
    fixed: &Bound<'py, PyAny>,
    skinned: &Bound<'py, PyAny>,
    iterations: usize,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
    let r = rows_of::<f32, 3>(rest, "rest")?;
    let t = rows_of::<u32, 4>(tets, "tets")?;
    check_indices(&t, r.len(), "tets")?;
    let f = flat_of::<bool>(fixed, "fixed", Some(r.len()))?;
    let s = rows_of::<f32, 3>(skinned, "skinned")?;
    check_count("skinned", s.len(), r.len(), "rows, one per rest vertex")?;
    let (r, t, f, s) = (&*r, &*t, &*f, &*s);
    let options = RepairOptions { iterations, ..RepairOptions::default() };
    let (out, report) = py.detach(|| InversionRepair::new(r, t, f, options).repair(s));
    let d = PyDict::new(py);
    d.set_item("inverted_before", report.inverted_before)?;
    d.set_item("inverted_after", report.inverted_after)?;
    d.set_item("iterations", report.iterations)?;
    d.set_item("cg_iterations", report.cg_iterations)?;
    d.set_item("untangled", report.untangled)?;
    let left = pyo3::types::PyList::empty(py);
    for l in &report.left {
        let e = PyDict::new(py);
        e.set_item("tet", l.tet)?;
        e.set_item("volume", l.volume)?;
        e.set_item("held_corners", l.held_corners)?;
        e.set_item("why", l.why())?;
        left.append(e)?;
    }
    d.set_item("left", left)?;
    Ok((to_numpy_rows(py, out)?, d))
}

/// band_signed_distance(vertices (N,3) float32, triangles (M,3) uint32, points (P,3) float32,
/// band m) -> (signed_distance (P,) float32 clamped to ±band beyond the band, triangle (P,)
/// int64 (-1 beyond the band), bary (P,3) float32 of the closest point (NaN beyond)): a moving
/// solid's distance in the water grid (kdsm_core::geometry::band_distance).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn band_signed_distance<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    band: f32,
) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f32>>)> {
    if !(band > 0.0 && band.is_finite()) {
        return Err(PyValueError::new_err(format!("band: expected a positive distance (m), got {band}")));
    }
    let (v, t, p) = mesh_and_points(vertices, triangles, points)?;
    let (v, t, p) = (&*v, &*t, &*p);
    let (phi, near) = py.detach(|| band_signed_distances(v, t, p, band));
    let tri: Vec<i64> = near.iter().map(|c| c.map_or(-1, |c| c.triangle as i64)).collect();
    let bary: Vec<[f32; 3]> = near.iter().map(|c| c.map_or([f32::NAN; 3], |c| c.bary)).collect();
    Ok((PyArray1::from_vec(py, phi), PyArray1::from_vec(py, tri), to_numpy_rows(py, bary)?))
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(signed_distance, m)?)?;
    m.add_function(wrap_pyfunction!(closest_points, m)?)?;
    m.add_function(wrap_pyfunction!(band_signed_distance, m)?)?;
    m.add_function(wrap_pyfunction!(winding_numbers, m)?)?;
    m.add_function(wrap_pyfunction!(buried_triangles, m)?)?;
    m.add_function(wrap_pyfunction!(tet_quality, m)?)?;
    m.add_function(wrap_pyfunction!(repair_inversions, m)?)?;
    Ok(())
}
