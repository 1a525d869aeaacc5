//! Bindings: a body's signed distance in a narrow band, for a moving solid in the water grid
//! (kdsm_core::geometry::band_distance).
use kdsm_core::geometry::band_distance::band_signed_distances;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{check_indices, rows_of, to_numpy_rows};

/// band_signed_distance(vertices (N,3) float32, triangles (M,3) uint32, points (P,3) float32,
/// band m) -> (signed_distance (P,) float32 clamped to ±band beyond the band, triangle (P,)
/// int64 (-1 beyond the band), bary (P,3) float32 of the closest point (NaN beyond)).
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
    let v = rows_of::<f32, 3>(vertices, "vertices")?;
    let t = rows_of::<u32, 3>(triangles, "triangles")?;
    check_indices(&t, v.len(), "triangles")?;
    let p = rows_of::<f32, 3>(points, "points")?;
    let (v, t, p) = (&*v, &*t, &*p);
    let (phi, near) = py.detach(|| band_signed_distances(v, t, p, band));
    let tri: Vec<i64> = near.iter().map(|c| c.map_or(-1, |c| c.triangle as i64)).collect();
    let bary: Vec<[f32; 3]> = near.iter().map(|c| c.map_or([f32::NAN; 3], |c| c.bary)).collect();
    Ok((PyArray1::from_vec(py, phi), PyArray1::from_vec(py, tri), to_numpy_rows(py, bary)?))
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(band_signed_distance, m)?)?;
    Ok(())
}
