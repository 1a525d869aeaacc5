//! Bindings for imported bodies: KDSM skinning of point-cached bodies by triangle frames.
use kdsm_core::skin::triangle_frames;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{check_indices, flat, rows, to_numpy_rows};

fn check_binding(tris: &[[u32; 3]], triangle: &[u32]) -> PyResult<()> {
    if let Some(bad) = triangle.iter().find(|&&x| x as usize >= tris.len()) {
        return Err(PyValueError::new_err(format!("triangle: index {bad} past the {} triangles", tris.len())));
    }
    Ok(())
}

/// triangle_frame_bind(vertices (N,3) f32, triangles (M,3) u32, points (P,3) f32, triangle (P,) u32,
/// bary (P,3) f32) -> offsets (P,3) f32: each point's offset from its anchor in the rest triangle's frame.
#[pyfunction]
fn triangle_frame_bind<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f32>,
    triangles: PyReadonlyArray2<'py, u32>,
    points: PyReadonlyArray2<'py, f32>,
    triangle: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let v = rows::<f32, 3>(&vertices, "vertices", "float32")?;
    let t = rows::<u32, 3>(&triangles, "triangles", "uint32")?;
    check_indices(t, v.len(), "triangles")?;
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    let tri = flat(&triangle, "triangle", Some(p.len()))?;
    if b.len() != p.len() {
        return Err(PyValueError::new_err(format!("bary: expected {} rows, got {}", p.len(), b.len())));
    }
    check_binding(t, tri)?;
    let out = py.detach(|| triangle_frames::bind(v, t, p, tri, b));
    to_numpy_rows(py, out)
}

/// triangle_frame_deform(vertices (N,3) f32, triangles (M,3) u32, triangle (P,) u32, bary (P,3) f32,
/// offsets (P,3) f32) -> (P,3) f32: the bound points rebuilt on the deformed body.
#[pyfunction]
fn triangle_frame_deform<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f32>,
    triangles: PyReadonlyArray2<'py, u32>,
    triangle: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
    offsets: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let v = rows::<f32, 3>(&vertices, "vertices", "float32")?;
    let t = rows::<u32, 3>(&triangles, "triangles", "uint32")?;
    check_indices(t, v.len(), "triangles")?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    let o = rows::<f32, 3>(&offsets, "offsets", "float32")?;
    let tri = flat(&triangle, "triangle", Some(b.len()))?;
    if o.len() != b.len() {
        return Err(PyValueError::new_err(format!("offsets: expected {} rows, got {}", b.len(), o.len())));
    }
    check_binding(t, tri)?;
    let mut out = vec![[0f32; 3]; b.len()];
    py.detach(|| triangle_frames::deform(v, t, tri, b, o, &mut out));
    to_numpy_rows(py, out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(triangle_frame_bind, m)?)?;
    m.add_function(wrap_pyfunction!(triangle_frame_deform, m)?)?;
    Ok(())
}
