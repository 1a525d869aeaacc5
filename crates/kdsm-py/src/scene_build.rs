//! Bindings: scene building (implicit solids, marching tetrahedra, fur generation).
//! Arrays are typed parameters, viewed without copying by `crate::convert` (C-contiguous
//! input only); a wrong shape raises ValueError naming the argument. Heavy work runs with the
//! GIL released.
use kdsm_core::geometry::implicit::{Implicit, Primitive};
use kdsm_core::geometry::isosurface;
use kdsm_core::hair::fur::{self, FurParams};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{check_index_list, check_indices, contiguous, flat, rows, shape_text, to_numpy_rows};

type Arr<'py, T> = PyReadonlyArrayDyn<'py, T>;

/// Primitives from `kinds` (K,) uint32 (0 ellipsoid, 1 capsule, 2 round cone) and `params`
/// (K, 8) float32: ellipsoid (cx, cy, cz, rx, ry, rz, -, -); capsule (ax, ay, az, bx, by, bz,
/// radius, -); round cone (ax, ay, az, bx, by, bz, ra, rb). Metres.
fn implicit_from(kinds: &Arr<'_, u32>, params: &Arr<'_, f32>, blend: f32) -> PyResult<Implicit> {
    let params = rows::<f32, 8>(params, "params", "float32")?;
    let kinds = flat(kinds, "kinds", Some(params.len()))?;
    let primitives = kinds
        .iter()
        .zip(params)
        .map(|(&k, p)| match k {
            0 => Ok(Primitive::Ellipsoid { center: [p[0], p[1], p[2]], radii: [p[3], p[4], p[5]] }),
            1 => Ok(Primitive::Capsule { a: [p[0], p[1], p[2]], b: [p[3], p[4], p[5]], radius: p[6] }),
            2 => Ok(Primitive::RoundCone { a: [p[0], p[1], p[2]], b: [p[3], p[4], p[5]], ra: p[6], rb: p[7] }),
            _ => Err(PyValueError::new_err(format!("kinds: unknown primitive kind {k} (0, 1 or 2)"))),
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(Implicit { primitives, blend })
}

/// Samples the smooth union of primitives (see `implicit_from`) with smooth-min radius
/// `blend` (m) on the grid `origin + spacing * (i, j, k)`, dims = (nx, ny, nz).
/// Returns values (nz, ny, nx) float32, signed distance in metres, negative inside.
#[pyfunction]
fn implicit_sample_grid<'py>(
    py: Python<'py>,
    kinds: Arr<'py, u32>,
    params: Arr<'py, f32>,
    blend: f32,
    origin: [f32; 3],
    spacing: f32,
    dims: [usize; 3],
) -> PyResult<Bound<'py, PyAny>> {
    let imp = implicit_from(&kinds, &params, blend)?;
    if !(spacing > 0.0) {
        return Err(PyValueError::new_err("spacing must be positive"));
    }
    let values = py.detach(|| imp.sample_grid(origin, spacing, dims));
    Ok(PyArray1::from_vec(py, values).reshape([dims[2], dims[1], dims[0]])?.into_any())
}

/// Each primitive's own signed distance (m) at `points` (N, 3) float32 → (N, K) float32.
#[pyfunction]
fn implicit_primitive_distances<'py>(
    py: Python<'py>,
    kinds: Arr<'py, u32>,
    params: Arr<'py, f32>,
    points: Arr<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let imp = implicit_from(&kinds, &params, 0.0)?;
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let out = py.detach(|| imp.primitive_distances_many(pts));
    Ok(PyArray1::from_vec(py, out).reshape([pts.len(), imp.primitives.len()])?.into_any())
}

/// Smooth-union signed distance (m) at `points` (N, 3) float32 → (N,) float32.
#[pyfunction]
fn implicit_distance<'py>(
    py: Python<'py>,
    kinds: Arr<'py, u32>,
    params: Arr<'py, f32>,
    blend: f32,
    points: Arr<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let imp = implicit_from(&kinds, &params, blend)?;
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let out: Vec<f32> = py.detach(|| imp.distance_many(pts));
    Ok(PyArray1::from_vec(py, out).into_any())
}

/// Smooth LBS weights from proximity to primitives: primitive k is bound to bone
/// `primitive_bone[k]` (K,) uint32; raw weight exp(-(d_bone - d_min) / falloff) (falloff in m),
/// the `max_influences` largest kept and normalized. `points` (N, 3) → (N, bone_count) float32.
#[pyfunction]
#[pyo3(signature = (kinds, params, points, primitive_bone, bone_count, falloff, max_influences=4))]
#[allow(clippy::too_many_arguments)]
fn implicit_proximity_weights<'py>(
    py: Python<'py>,
    kinds: Arr<'py, u32>,
    params: Arr<'py, f32>,
    points: Arr<'py, f32>,
    primitive_bone: Arr<'py, u32>,
    bone_count: usize,
    falloff: f32,
    max_influences: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let imp = implicit_from(&kinds, &params, 0.0)?;
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let bones = flat(&primitive_bone, "primitive_bone", Some(imp.primitives.len()))?;
    check_index_list(bones, bone_count, "primitive_bone", "bones")?;
    if !(falloff > 0.0) || max_influences == 0 {
        return Err(PyValueError::new_err("falloff must be > 0 and max_influences >= 1"));
    }
    let out = py.detach(|| imp.proximity_weights(pts, bones, bone_count, falloff, max_influences));
    Ok(PyArray1::from_vec(py, out).reshape([pts.len(), bone_count])?.into_any())
}

/// Zero isosurface of `values` (nz, ny, nx) float32 sampled at `origin + spacing * (i, j, k)`
/// by marching tetrahedra. Returns (vertices (N, 3) float32, triangles (M, 3) uint32), normals
/// toward increasing value; closed and manifold when the surface stays off the grid border.
#[pyfunction]
fn marching_tetrahedra<'py>(
    py: Python<'py>,
    values: Arr<'py, f32>,
    origin: [f32; 3],
    spacing: f32,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let shape = values.shape().to_vec();
    if shape.len() != 3 {
        return Err(PyValueError::new_err(format!(
            "values: expected an (nz,ny,nx) float32 array, got {}",
            shape_text(&shape)
        )));
    }
    let v = contiguous(&values, "values")?;
    let dims = [shape[2], shape[1], shape[0]];
    let (verts, tris) = py.detach(|| isosurface::marching_tetrahedra(v, dims, origin, spacing));
    Ok((to_numpy_rows(py, verts)?.into_any(), to_numpy_rows(py, tris)?.into_any()))
}

/// True when `triangles` (M, 3) uint32 form a closed, edge-manifold, consistently oriented mesh.
#[pyfunction]
fn is_closed_manifold(py: Python<'_>, triangles: Arr<'_, u32>) -> PyResult<bool> {
    let t = rows::<u32, 3>(&triangles, "triangles", "uint32")?;
    Ok(py.detach(|| isosurface::is_closed_manifold(t)))
}

/// The mesh arguments of `scatter_roots` and `grow_strands`, with triangle indices checked
/// so a bad one is a ValueError rather than a panic in kdsm-core.
fn mesh<'a>(
    vertices: &'a Arr<'_, f32>,
    triangles: &'a Arr<'_, u32>,
) -> PyResult<(&'a [[f32; 3]], &'a [[u32; 3]])> {
    let v = rows::<f32, 3>(vertices, "vertices", "float32")?;
    let t = rows::<u32, 3>(triangles, "triangles", "uint32")?;
    check_indices(t, v.len(), "triangles")?;
    Ok((v, t))
}

/// Scatters exactly `count` hair roots over the mesh (`vertices` (N, 3) float32, `triangles`
/// (M, 3) uint32) by area times the per-vertex `density` (N,) float32 in [0, 1].
/// Returns (root triangle (S,) uint32, barycentric coordinates (S, 3) float32).
#[pyfunction]
#[pyo3(signature = (vertices, triangles, count, seed, density=None))]
fn scatter_roots<'py>(
    py: Python<'py>,
    vertices: Arr<'py, f32>,
    triangles: Arr<'py, u32>,
    count: usize,
    seed: u64,
    density: Option<Arr<'py, f32>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (v, t) = mesh(&vertices, &triangles)?;
    let dens = match &density {
        Some(d) => Some(flat(d, "density", Some(v.len()))?),
        None => None,
    };
    if count > 0 {
        if t.is_empty() {
            return Err(PyValueError::new_err("triangles: empty mesh"));
        }
        if let Some(d) = dens {
            if !d.iter().any(|&x| x > 0.0) {
                return Err(PyValueError::new_err("density: all weights are zero"));
            }
        }
    }
    let (tri, bary) = py.detach(|| fur::scatter_roots(v, t, dens, count, seed));
    Ok((PyArray1::from_vec(py, tri).into_any(), to_numpy_rows(py, bary)?.into_any()))
}

/// Grows strands from roots (`root_triangle` (S,) uint32, `root_bary` (S, 3) float32) on the
/// mesh, `particles_per_strand` (S,) uint32 each ≥ 2, `lengths` (S,) float32 metres or None
/// for `length * (1 ± length_jitter)`; bend (rad) toward `comb`, curl (m, turns), noise (m).
/// Returns (points (P, 3) float32, offsets (S+1,) uint32); points[offsets[s]] is the root
/// b0*v0 + b1*v1 + b2*v2 exactly.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, root_triangle, root_bary, particles_per_strand, length,
    length_jitter, bend, comb, curl_amplitude, curl_turns, noise, seed, lengths=None))]
#[allow(clippy::too_many_arguments)]
fn grow_strands<'py>(
    py: Python<'py>,
    vertices: Arr<'py, f32>,
    triangles: Arr<'py, u32>,
    root_triangle: Arr<'py, u32>,
    root_bary: Arr<'py, f32>,
    particles_per_strand: Arr<'py, u32>,
    length: f32,
    length_jitter: f32,
    bend: f32,
    comb: [f32; 3],
    curl_amplitude: f32,
    curl_turns: f32,
    noise: f32,
    seed: u64,
    lengths: Option<Arr<'py, f32>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (v, t) = mesh(&vertices, &triangles)?;
    let bary = rows::<f32, 3>(&root_bary, "root_bary", "float32")?;
    let s = bary.len();
    let tri = flat(&root_triangle, "root_triangle", Some(s))?;
    let counts = flat(&particles_per_strand, "particles_per_strand", Some(s))?;
    let lens = match &lengths {
        Some(l) => Some(flat(l, "lengths", Some(s))?),
        None => None,
    };
    check_index_list(tri, t.len(), "root_triangle", "triangles")?;
    if counts.iter().any(|&n| n < 2) {
        return Err(PyValueError::new_err("particles_per_strand: every strand needs >= 2 particles"));
    }
    if counts.iter().map(|&n| n as u64).sum::<u64>() > u32::MAX as u64 {
        return Err(PyValueError::new_err("particles_per_strand: total exceeds uint32 offsets"));
    }
    let params = FurParams { length, length_jitter, bend, comb, curl_amplitude, curl_turns, noise, seed };
    let (points, offsets) = py.detach(|| fur::grow_strands(v, t, tri, bary, counts, lens, &params));
    Ok((to_numpy_rows(py, points)?.into_any(), PyArray1::from_vec(py, offsets).into_any()))
}

/// Per-strand lengths (count,) float32: `length * (1 + jitter * u)`, u uniform in [-1, 1) from
/// (seed, strand); the lengths `grow_strands` uses when given none.
#[pyfunction]
fn jittered_lengths<'py>(py: Python<'py>, count: usize, length: f32, jitter: f32, seed: u64) -> Bound<'py, PyAny> {
    let out = py.detach(|| fur::jittered_lengths(count, length, jitter, seed));
    PyArray1::from_vec(py, out).into_any()
}

/// Splits `total` particles over strands in proportion to `weights` (S,) float32, at least
/// `min_per_strand` each; returns (S,) uint32 summing to `total`.
#[pyfunction]
#[pyo3(signature = (weights, total, min_per_strand=2))]
fn distribute_particles<'py>(
    py: Python<'py>,
    weights: Arr<'py, f32>,
    total: usize,
    min_per_strand: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let w = flat(&weights, "weights", None)?;
    if total < w.len() * min_per_strand as usize {
        return Err(PyValueError::new_err(format!(
            "total: {total} particles cannot give {} strands {min_per_strand} each",
            w.len()
        )));
    }
    let out = py.detach(|| fur::distribute_particles(w, total, min_per_strand));
    Ok(PyArray1::from_vec(py, out).into_any())
}

/// Widths per particle (P,) float32, metres, linear from `root_width` to `tip_width` along each
/// strand of CSR `offsets` (S+1,) uint32.
#[pyfunction]
fn taper_widths<'py>(
    py: Python<'py>,
    offsets: Arr<'py, u32>,
    root_width: f32,
    tip_width: f32,
) -> PyResult<Bound<'py, PyAny>> {
    let off = flat(&offsets, "offsets", None)?;
    if off.is_empty() || off[0] != 0 || off.windows(2).any(|w| w[1] < w[0]) {
        return Err(PyValueError::new_err("offsets must be (S+1,) non-decreasing from 0"));
    }
    let out = py.detach(|| fur::taper_widths(off, root_width, tip_width));
    Ok(PyArray1::from_vec(py, out).into_any())
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(implicit_sample_grid, m)?)?;
    m.add_function(wrap_pyfunction!(implicit_primitive_distances, m)?)?;
    m.add_function(wrap_pyfunction!(implicit_distance, m)?)?;
    m.add_function(wrap_pyfunction!(implicit_proximity_weights, m)?)?;
    m.add_function(wrap_pyfunction!(marching_tetrahedra, m)?)?;
    m.add_function(wrap_pyfunction!(is_closed_manifold, m)?)?;
    m.add_function(wrap_pyfunction!(scatter_roots, m)?)?;
    m.add_function(wrap_pyfunction!(grow_strands, m)?)?;
    m.add_function(wrap_pyfunction!(jittered_lengths, m)?)?;
    m.add_function(wrap_pyfunction!(distribute_particles, m)?)?;
    m.add_function(wrap_pyfunction!(taper_widths, m)?)?;
    Ok(())
}
