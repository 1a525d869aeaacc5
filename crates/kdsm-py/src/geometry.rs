//! Bindings: geometry (body signed distance, winding numbers, tet quality, inversion repair).
use kdsm_core::geometry::body_distance::BodyDistance;
use kdsm_core::geometry::winding;
use kdsm_core::mesh::quality;
use kdsm_core::skin::repair::{InversionRepair, RepairOptions};
use numpy::ndarray::{Array1, Array2};
use numpy::{Element, IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(",")),
    }
}

/// How a rejected argument looked: "(10,2)" for a right-typed array, else its dtype and shape.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj.getattr("dtype").and_then(|d| d.str()).map(|s| s.to_string());
    let shape = obj.getattr("shape").and_then(|s| s.extract::<Vec<usize>>());
    match (dtype, shape) {
        (Ok(d), Ok(s)) => format!("a {d} array of shape {}", shape_text(&s)),
        _ => obj.get_type().name().map_or_else(|_| "an object".to_string(), |n| format!("a {n}")),
    }
}

/// Copies an (N, K) array of exact dtype T (any strides) into rows; ValueError naming the argument.
fn rows<T: Element + Copy, const K: usize>(name: &str, dtype: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[T; K]>> {
    let expected = format!("{name}: expected an (N,{K}) {dtype} array");
    let arr: PyReadonlyArrayDyn<'_, T> =
        obj.extract().map_err(|_| PyValueError::new_err(format!("{expected}, got {}", describe(obj))))?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 || shape[1] != K {
        return Err(PyValueError::new_err(format!("{expected}, got {}", shape_text(&shape))));
    }
    if let Ok(flat) = arr.as_slice() {
        return Ok(flat.chunks_exact(K).map(|c| std::array::from_fn(|k| c[k])).collect());
    }
    let view = arr.as_array();
    Ok((0..shape[0]).map(|i| std::array::from_fn(|k| view[[i, k]])).collect())
}

/// Copies an (N,) array of exact dtype T; ValueError naming the argument.
fn vector<T: Element + Copy>(name: &str, dtype: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<T>> {
    let expected = format!("{name}: expected an (N,) {dtype} array");
    let arr: PyReadonlyArrayDyn<'_, T> =
        obj.extract().map_err(|_| PyValueError::new_err(format!("{expected}, got {}", describe(obj))))?;
    if arr.ndim() != 1 {
        return Err(PyValueError::new_err(format!("{expected}, got {}", shape_text(arr.shape()))));
    }
    Ok(arr.as_array().iter().copied().collect())
}

fn check_indices<const K: usize>(name: &str, indices: &[[u32; K]], vertex_count: usize) -> PyResult<()> {
    if let Some((row, bad)) = indices
        .iter()
        .enumerate()
        .find_map(|(r, ix)| ix.iter().find(|&&i| i as usize >= vertex_count).map(|&i| (r, i)))
    {
        return Err(PyValueError::new_err(format!(
            "{name}: index {bad} in row {row} is out of range for {vertex_count} vertices"
        )));
    }
    Ok(())
}

fn mesh(vertices: &Bound<'_, PyAny>, triangles: &Bound<'_, PyAny>) -> PyResult<(Vec<[f32; 3]>, Vec<[u32; 3]>)> {
    let v = rows::<f32, 3>("vertices", "float32", vertices)?;
    let t = rows::<u32, 3>("triangles", "uint32", triangles)?;
    check_indices("triangles", &t, v.len())?;
    Ok((v, t))
}

fn to_2d<'py, T: Element, const K: usize>(py: Python<'py>, data: Vec<[T; K]>) -> Bound<'py, PyArray2<T>> {
    let n = data.len();
    let flat: Vec<T> = data.into_iter().flatten().collect();
    Array2::from_shape_vec((n, K), flat).expect("row-major shape").into_pyarray(py)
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
    let (v, t) = mesh(vertices, triangles)?;
    let p = rows::<f32, 3>("points", "float32", points)?;
    let out = py.detach(|| BodyDistance::new(&v, &t).signed_distances(&p));
    Ok(Array1::from_vec(out).into_pyarray(py))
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
    let (v, t) = mesh(vertices, triangles)?;
    let p = rows::<f32, 3>("points", "float32", points)?;
    let found = py.detach(|| BodyDistance::new(&v, &t).closest_many(&p, max_distance));
    let nan = [f32::NAN; 3];
    let point: Vec<[f32; 3]> = found.iter().map(|c| c.map_or(nan, |c| c.point)).collect();
    let bary: Vec<[f32; 3]> = found.iter().map(|c| c.map_or(nan, |c| c.bary)).collect();
    let sd: Vec<f32> = found.iter().map(|c| c.map_or(f32::INFINITY, |c| c.signed_distance)).collect();
    let tri: Vec<i64> = found.iter().map(|c| c.map_or(-1, |c| c.triangle as i64)).collect();
    Ok((to_2d(py, point), Array1::from_vec(sd).into_pyarray(py), Array1::from_vec(tri).into_pyarray(py), to_2d(py, bary)))
}

/// winding_numbers(vertices (N,3) float32, triangles (M,3) uint32, points (P,3) float32) -> (P,) float64.
#[pyfunction]
fn winding_numbers<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (v, t) = mesh(vertices, triangles)?;
    let p = rows::<f32, 3>("points", "float32", points)?;
    let out = py.detach(|| winding::winding_numbers(&v, &t, &p));
    Ok(Array1::from_vec(out).into_pyarray(py))
}

/// tet_quality(vertices (V,3) float32, tets (T,4) uint32) ->
/// dict(min_dihedral_deg, max_aspect_ratio, inverted, tet_count).
#[pyfunction]
fn tet_quality<'py>(py: Python<'py>, vertices: &Bound<'py, PyAny>, tets: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let v = rows::<f32, 3>("vertices", "float32", vertices)?;
    let t = rows::<u32, 4>("tets", "uint32", tets)?;
    check_indices("tets", &t, v.len())?;
    let q = py.detach(|| quality::tet_quality(&v, &t));
    let d = PyDict::new(py);
    d.set_item("min_dihedral_deg", q.min_dihedral_deg)?;
    d.set_item("max_aspect_ratio", q.max_aspect_ratio)?;
    d.set_item("inverted", q.inverted)?;
    d.set_item("tet_count", q.tet_count)?;
    Ok(d)
}

/// repair_inversions(rest (V,3) float32, tets (T,4) uint32, fixed (V,) bool, skinned (V,3) float32,
/// iterations=20) -> (repaired (V,3) float32, dict(inverted_before, inverted_after, iterations, cg_iterations)).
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
    let r = rows::<f32, 3>("rest", "float32", rest)?;
    let t = rows::<u32, 4>("tets", "uint32", tets)?;
    check_indices("tets", &t, r.len())?;
    let f = vector::<bool>("fixed", "bool", fixed)?;
    let s = rows::<f32, 3>("skinned", "float32", skinned)?;
    if f.len() != r.len() {
        return Err(PyValueError::new_err(format!("fixed: expected a ({},) bool array, got ({},)", r.len(), f.len())));
    }
    if s.len() != r.len() {
        return Err(PyValueError::new_err(format!("skinned: expected a ({},3) float32 array, got ({},3)", r.len(), s.len())));
    }
    let options = RepairOptions { iterations, ..RepairOptions::default() };
    let (out, report) = py.detach(|| InversionRepair::new(&r, &t, &f, options).repair(&s));
    let d = PyDict::new(py);
    d.set_item("inverted_before", report.inverted_before)?;
    d.set_item("inverted_after", report.inverted_after)?;
    d.set_item("iterations", report.iterations)?;
    d.set_item("cg_iterations", report.cg_iterations)?;
    Ok((to_2d(py, out), d))
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(signed_distance, m)?)?;
    m.add_function(wrap_pyfunction!(closest_points, m)?)?;
    m.add_function(wrap_pyfunction!(winding_numbers, m)?)?;
    m.add_function(wrap_pyfunction!(tet_quality, m)?)?;
    m.add_function(wrap_pyfunction!(repair_inversions, m)?)?;
    Ok(())
}
