//! Bindings of the KDSM pipeline stages: lattice, build, embedding, skinning, kinematic step.
use kdsm_core::hair::kdsm_distance::KdsmDistance;
use kdsm_core::geometry::body_distance::BodyDistance;
use kdsm_core::geometry::fast_winding::FastWinding;
use kdsm_core::hair::exact_body::ExactBody;
use kdsm_core::hair::folds::{self, BuriedSkin};
use kdsm_core::hair::{embedding, kinematic};
use kdsm_core::mesh::bcc::{build_kdsm, BccLattice, BuildError, KdsmRegion};
use kdsm_core::skin::{lbs, weights};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_count, check_index_list, check_indices, contiguous, flat, rows, shape_text, to_numpy_rows, out_rows, OutArray};

/// bcc_lattice(lo, hi, cell, pad) -> (origin (3,), dims (3,), vertices (V,3) f32):
/// the BCC lattice covering the box lo..hi (m) with cubes of `cell` m, `pad` extra cubes per side.
#[pyfunction]
fn bcc_lattice<'py>(py: Python<'py>, lo: [f32; 3], hi: [f32; 3], cell: f32, pad: usize) -> PyResult<Bound<'py, PyAny>> {
    if !(cell > 0.0) || !cell.is_finite() {
        return Err(PyValueError::new_err(format!("cell: expected a positive size in metres, got {cell}")));
    }
    let l = BccLattice::covering(lo, hi, cell, pad);
    if l.vertex_count() > 50_000_000 {
        return Err(PyValueError::new_err(format!(
            "cell: {cell} m makes a lattice of {:?} cubes; use a larger cell size", l.dims)));
    }
    let v = py.detach(|| l.vertices());
    Ok((l.origin, l.dims, to_numpy_rows(py, v)?).into_pyobject(py)?.into_any())
}

/// build_kdsm(origin, cell, dims, lattice_phi (V,), particles (P,3) f32, band_inside, band_outside)
/// -> dict(vertices, tets, phi, particle_tet, particle_bary): keeps the lattice tets in the
/// body shell and every tet holding a particle, compacted.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn build_kdsm_from_lattice<'py>(
    py: Python<'py>,
    origin: [f32; 3],
    cell: f32,
    dims: [usize; 3],
    lattice_phi: PyReadonlyArray1<'py, f32>,
    particles: PyReadonlyArray2<'py, f32>,
    band_inside: f32,
    band_outside: f32,
) -> PyResult<Bound<'py, PyDict>> {
    let lattice = BccLattice { origin, cell, dims };
    let phi = flat(&lattice_phi, "lattice_phi", Some(lattice.vertex_count()))?;
    let pts = rows::<f32, 3>(&particles, "particles", "float32")?;
    let built = py
        .detach(|| build_kdsm(&lattice, phi, pts, KdsmRegion { band_inside, band_outside }))
        .map_err(|e| match e {
            BuildError::ParticleOutsideLattice { particle } => {
                PyValueError::new_err(format!("particles: particle {particle} lies outside the KDSM lattice box"))
            }
            BuildError::Empty => PyValueError::new_err("the KDSM region is empty: no tet overlaps the body or the hair"),
        })?;
    let d = PyDict::new(py);
    d.set_item("vertices", to_numpy_rows(py, built.mesh.vertices)?)?;
    d.set_item("tets", to_numpy_rows(py, built.mesh.tets)?)?;
    d.set_item("phi", PyArray1::from_vec(py, built.phi))?;
    d.set_item("particle_tet", PyArray1::from_vec(py, built.particle_tet))?;
    d.set_item("particle_bary", to_numpy_rows(py, built.particle_bary)?)?;
    Ok(d)
}

/// embed(vertices (V,3) f32, tets (T,4) u32, points (P,3) f32) -> (tet (P,) u32, bary (P,3) f32, outside int)
#[pyfunction]
fn embed<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    points: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let v = rows::<f32, 3>(&vertices, "vertices", "float32")?;
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    let p = rows::<f32, 3>(&points, "points", "float32")?;
    check_indices(t, v.len(), "tets")?;
    if t.is_empty() {
        return Err(PyValueError::new_err("tets: the KDSM has no tets"));
    }
    let e = py.detach(|| embedding::embed(v, t, p));
    Ok((PyArray1::from_vec(py, e.tet), to_numpy_rows(py, e.bary)?, e.outside).into_pyobject(py)?.into_any())
}

/// reconstruct(vertices (V,3) f32, tets (T,4) u32, tet (P,) u32, bary (P,3) f32) -> (P,3) f32
#[pyfunction]
fn reconstruct<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    tet: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let v = rows::<f32, 3>(&vertices, "vertices", "float32")?;
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    let e = flat(&tet, "tet", Some(b.len()))?;
    check_indices(t, v.len(), "tets")?;
    check_index_list(e, t.len(), "tet", "tets")?;
    let mut out = out_rows::<f32, 3>(py, None, b.len(), "out")?;
    let o = out.rows::<3>();
    py.detach(|| embedding::reconstruct(v, t, e, b, o));
    Ok(out.into_array())
}

/// skin_points(rest (V,3) f32, weights (V,J) f32, matrices (J,4,4) f64) -> (V,3) f32, linear blend skinning.
#[pyfunction]
fn skin_points<'py>(
    py: Python<'py>,
    rest: PyReadonlyArray2<'py, f32>,
    weights: PyReadonlyArray2<'py, f32>,
    matrices: PyReadonlyArray3<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let r = rows::<f32, 3>(&rest, "rest", "float32")?;
    let ms = matrices.shape();
    if ms[1] != 4 || ms[2] != 4 {
        return Err(PyValueError::new_err(format!("matrices: expected a (J,4,4) float64 array, got {}", shape_text(ms))));
    }
    let ws = weights.shape();
    if ws[0] != r.len() || ws[1] != ms[0] {
        return Err(PyValueError::new_err(format!(
            "weights: expected a ({},{}) float32 array (one row per point, one column per joint), got {}",
            r.len(), ms[0], shape_text(ws))));
    }
    let w = contiguous(&weights, "weights")?;
    let m = contiguous(&matrices, "matrices")?;
    // SAFETY: (J,4,4) contiguous f64 is J consecutive [f64; 16].
    let m: &[lbs::SkinMatrix] = unsafe { std::slice::from_raw_parts(m.as_ptr() as *const lbs::SkinMatrix, ms[0]) };
    let mut out = out_rows::<f32, 3>(py, None, r.len(), "out")?;
    let o = out.rows::<3>();
    py.detach(|| lbs::skin_points(r, w, m, o));
    Ok(out.into_array())
}

/// transfer_weights(body_weights (N,J) f32, triangles (M,3) u32, closest_triangle (V,) u32,
/// closest_bary (V,3) f32) -> (V,J) f32
#[pyfunction]
fn transfer_weights<'py>(
    py: Python<'py>,
    body_weights: PyReadonlyArray2<'py, f32>,
    triangles: PyReadonlyArray2<'py, u32>,
    closest_triangle: PyReadonlyArray1<'py, u32>,
    closest_bary: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let shape = body_weights.shape();
    let (n, j) = (shape[0], shape[1]);
    let bw = contiguous(&body_weights, "body_weights")?;
    let tris = rows::<u32, 3>(&triangles, "triangles", "uint32")?;
    check_indices(tris, n, "triangles")?;
    let cb = rows::<f32, 3>(&closest_bary, "closest_bary", "float32")?;
    let ct = flat(&closest_triangle, "closest_triangle", Some(cb.len()))?;
    check_index_list(ct, tris.len(), "closest_triangle", "triangles")?;
    let out = py.detach(|| weights::transfer_weights(bw, j, tris, ct, cb));
    PyArray1::from_vec(py, out).reshape([cb.len(), j])
}

/// smooth_weights(weights (V,J) f32, tets (T,4) u32, iterations, alpha) -> (V,J) f32
#[pyfunction]
fn smooth_weights<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    iterations: usize,
    alpha: f32,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let shape = weights.shape();
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    check_indices(t, shape[0], "tets")?;
    let mut w = contiguous(&weights, "weights")?.to_vec();
    py.detach(|| weights::smooth_weights(&mut w, shape[1], t, iterations, alpha));
    PyArray1::from_vec(py, w).reshape([shape[0], shape[1]])
}

/// root_positions(vertices (N,3) f32, triangles (M,3) u32, root_triangle (S,) u32, root_bary (S,3) f32) -> (S,3) f32
#[pyfunction]
fn root_positions<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f32>,
    triangles: PyReadonlyArray2<'py, u32>,
    root_triangle: PyReadonlyArray1<'py, u32>,
    root_bary: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let v = rows::<f32, 3>(&vertices, "vertices", "float32")?;
    let tris = rows::<u32, 3>(&triangles, "triangles", "uint32")?;
    check_indices(tris, v.len(), "triangles")?;
    let b = rows::<f32, 3>(&root_bary, "root_bary", "float32")?;
    let t = flat(&root_triangle, "root_triangle", Some(b.len()))?;
    check_index_list(t, tris.len(), "root_triangle", "triangles")?;
    let mut out = out_rows::<f32, 3>(py, None, b.len(), "out")?;
    let o = out.rows::<3>();
    py.detach(|| kdsm_core::hair::roots::root_positions(v, tris, t, b, o));
    Ok(out.into_array())
}

/// kinematic_step(kdsm_vertices (V,3) f32, tets (T,4) u32, strand_offsets (S+1,) u32,
/// rest_lengths (P,) f32, tet (P,) u32, bary (P,3) f32, roots (S,3) f32,
/// body_vertices (N,3) f32, body_triangles (M,3) u32, thickness m, pushout_iterations,
/// kdsm_phi=None, root_triangle=None) -> (points (P,3) f32, dict(max_length_error, max_penetration,
/// pushed)). `kdsm_phi` (V,) f32, the body's signed distance at the reference KDSM vertices (m):
/// pushout by that field, linear in each tet, instead of the exact deformed body.
/// `root_triangle` (S,) u32, each strand's body triangle: where its first query starts.
/// `out` (P,3) f32: written into and returned instead of a new array (a per-frame buffer).
#[pyfunction]
#[pyo3(signature = (kdsm_vertices, tets, strand_offsets, rest_lengths, tet, bary, roots, body_vertices,
                    body_triangles, thickness, pushout_iterations, kdsm_phi = None, root_triangle = None, out = None))]
#[allow(clippy::too_many_arguments)]
fn kinematic_step<'py>(
    py: Python<'py>,
    kdsm_vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    strand_offsets: PyReadonlyArray1<'py, u32>,
    rest_lengths: PyReadonlyArray1<'py, f32>,
    tet: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
    roots: PyReadonlyArray2<'py, f32>,
    body_vertices: PyReadonlyArray2<'py, f32>,
    body_triangles: PyReadonlyArray2<'py, u32>,
    thickness: f32,
    pushout_iterations: usize,
    kdsm_phi: Option<PyReadonlyArray1<'py, f32>>,
    root_triangle: Option<PyReadonlyArray1<'py, u32>>,
    out: Option<PyReadwriteArray2<'py, f32>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (v, t, phi) = deformed_kdsm_args(&kdsm_vertices, &tets, kdsm_phi.as_ref())?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    let p = b.len();
    let e = flat(&tet, "tet", Some(p))?;
    check_index_list(e, t.len(), "tet", "tets")?;
    let off = strand_offsets_arg(&strand_offsets, p)?;
    let rl = flat(&rest_lengths, "rest_lengths", Some(p))?;
    let (r, bv, bt) = roots_and_body_args(&roots, off, &body_vertices, &body_triangles, thickness)?;
    let rt = root_triangle_arg(root_triangle.as_ref(), r.len(), bt.len())?;
    let mut out = out_rows::<f32, 3>(py, out, p, "out")?;
    let o = out.rows::<3>();
    let report = py.detach(|| {
        let strands = kinematic::EmbeddedStrands { strand_offsets: off, rest_lengths: rl, tet: e, bary: b };
        let params = kinematic::KinematicParams { thickness, pushout_iterations };
        with_pushout_body(bv, bt, rt, (v, t, phi), thickness, off, pushout_iterations, o, |body, o| {
            kinematic::kinematic_step(v, t, &strands, r, body, &params, o)
        })
    });
    points_and_report(py, out, &report)
}

/// Strand CSR offsets checked against the particle count `p`.
pub(crate) fn strand_offsets_arg<'a>(arr: &'a PyReadonlyArray1<'_, u32>, p: usize) -> PyResult<&'a [u32]> {
    let off = flat(arr, "strand_offsets", None)?;
    if off.is_empty() || off[0] != 0 || *off.last().unwrap() as usize != p || off.windows(2).any(|w| w[1] < w[0]) {
        return Err(PyValueError::new_err(format!(
            "strand_offsets: expected non-decreasing offsets from 0 to {p} (the particle count)")));
    }
    Ok(off)
}

/// The arguments every sweep over strands takes besides its embedding: roots (one per strand of
/// `offsets`), the deformed body mesh and the pushout thickness (m), checked.
#[allow(clippy::type_complexity)]
pub(crate) fn roots_and_body_args<'a>(
    roots: &'a PyReadonlyArray2<'_, f32>,
    offsets: &[u32],
    body_vertices: &'a PyReadonlyArray2<'_, f32>,
    body_triangles: &'a PyReadonlyArray2<'_, u32>,
    thickness: f32,
) -> PyResult<(&'a [[f32; 3]], &'a [[f32; 3]], &'a [[u32; 3]])> {
    let r = rows::<f32, 3>(roots, "roots", "float32")?;
    check_count("roots", r.len(), offsets.len() - 1, "rows, one per strand")?;
    let bv = rows::<f32, 3>(body_vertices, "body_vertices", "float32")?;
    let bt = rows::<u32, 3>(body_triangles, "body_triangles", "uint32")?;
    check_indices(bt, bv.len(), "body_triangles")?;
    if !(thickness >= 0.0) {
        return Err(PyValueError::new_err(format!("thickness: expected a non-negative length, got {thickness}")));
    }
    Ok((r, bv, bt))
}

/// (points (P,3) f32, dict(max_length_error, max_penetration, pushed)) for Python.
pub(crate) fn points_and_report<'py>(
    py: Python<'py>,
    points: OutArray<'py, f32, numpy::Ix2>,
    (report, folds): &(kinematic::KinematicReport, FoldCounts),
) -> PyResult<Bound<'py, PyAny>> {
    let d = PyDict::new(py);
    d.set_item("max_length_error", report.max_length_error)?;
    d.set_item("max_penetration", report.max_penetration)?;
    d.set_item("pushed", report.pushed)?;
    d.set_item("stuck", report.stuck)?;
    d.set_item("buried_triangles", folds.buried_triangles)?;
    d.set_item("buried_roots", folds.buried_roots)?;
    d.set_item("buried_particles", folds.buried_particles)?;
    Ok((points.into_array(), d).into_pyobject(py)?.into_any())
}

/// The deformed KDSM arguments of a hair step: vertices #V by 3, tets #T by 4 (checked against
/// #V) and the optional reference φ (#V).
#[allow(clippy::type_complexity)]
pub(crate) fn deformed_kdsm_args<'a>(
    vertices: &'a PyReadonlyArray2<'_, f32>,
    tets: &'a PyReadonlyArray2<'_, u32>,
    kdsm_phi: Option<&'a PyReadonlyArray1<'_, f32>>,
) -> PyResult<(&'a [[f32; 3]], &'a [[u32; 4]], Option<&'a [f32]>)> {
    let v = rows::<f32, 3>(vertices, "kdsm_vertices", "float32")?;
    let t = rows::<u32, 4>(tets, "tets", "uint32")?;
    check_indices(t, v.len(), "tets")?;
    Ok((v, t, kdsm_phi_arg(kdsm_phi, v.len())?))
}

/// The optional `kdsm_phi` argument: one float32 per KDSM vertex (`vertices` of them).
fn kdsm_phi_arg<'a>(arr: Option<&'a PyReadonlyArray1<'_, f32>>, vertices: usize) -> PyResult<Option<&'a [f32]>> {
    let Some(arr) = arr else { return Ok(None) };
    let phi = flat(arr, "kdsm_phi", Some(vertices))?;
    if phi.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err("kdsm_phi: expected finite signed distances (m)"));
    }
    Ok(Some(phi))
}

/// The optional `root_triangle` argument: one body triangle index per strand.
pub(crate) fn root_triangle_arg<'a>(
    arr: Option<&'a PyReadonlyArray1<'_, u32>>,
    strands: usize,
    triangles: usize,
) -> PyResult<Option<&'a [u32]>> {
    let Some(arr) = arr else { return Ok(None) };
    let t = flat(arr, "root_triangle", Some(strands))?;
    check_index_list(t, triangles, "root_triangle", "body_triangles")?;
    Ok(Some(t))
}

/// Runs `f` with the frame's pushout: by the KDSM-carried distance when `kdsm` (deformed
/// vertices #V by 3, tets #T by 4, reference φ #V) has a φ, else against the deformed body
/// mesh (`bv` #N by 3, `bt` #M by 3; None when it has no triangles; `root_triangles` #S the
/// strands' root triangles, first-query hints), with its near grid sized for `particles`.
pub(crate) fn with_pushout_body<R>(
    bv: &[[f32; 3]],
    bt: &[[u32; 3]],
    root_triangles: Option<&[u32]>,
    kdsm: (&[[f32; 3]], &[[u32; 4]], Option<&[f32]>),
    thickness: f32,
    strand_offsets: &[u32],
    pushout_iterations: usize,
    out: &mut [[f32; 3]],
    f: impl FnOnce(Option<kinematic::Pushout>, &mut [[f32; 3]]) -> R,
) -> (R, FoldCounts) {
    let particles = out.len();
    if let (v, t, Some(phi)) = kdsm {
        let field = KdsmDistance::new(v, t, phi);
        return (f(Some(kinematic::Pushout::Kdsm(&field)), out), FoldCounts::default());
    }
    if bt.is_empty() {
        return (f(None, out), FoldCounts::default());
    }
    let body = ExactBody::new(bv, bt, thickness, particles);
    // No pushes asked for (a check of what pushout does): no fold treatment either.
    let Some(rt) = root_triangles.filter(|_| pushout_iterations > 0) else {
        return (f(Some(body.pushout(None)), out), FoldCounts::default());
    };
    // Buried skin by the winding number of the deformed body (hair::folds).
    let winding = FastWinding::new(bv, bt);
    let buried = BuriedSkin::new(&winding, &body.distance, rt);
    let buried_triangles = buried.triangles.iter().filter(|&&b| b).count();
    if !buried.folds() {
        return (f(Some(body.pushout(Some(rt))), out), FoldCounts::default());
    }
    // The inside by the winding number near the folds (kinematic::FoldSide), the way out
    // toward the free skin.
    let free = BodyDistance::new(bv, &buried.free_triangles(bt));
    let side = kinematic::FoldSide { near_fold: &buried.near_fold, winding: &winding, free: &free };
    let r = f(Some(body.pushout_folded(Some(rt), &buried.strands, side)), out);
    let roots = buried.root_count();
    let left = if roots > 0 { folds::treat_buried_strands(strand_offsets, &buried, &free, &winding, thickness, out) } else { 0 };
    let counts = FoldCounts { buried_triangles, buried_roots: roots, buried_particles: left };
    (r, counts)
}

/// What a frame's fold pass found (`hair::folds`): buried body triangles, strands rooted on
/// them, and particles of those strands still inside the body after their treatment.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FoldCounts {
    pub buried_triangles: usize,
    pub buried_roots: usize,
    pub buried_particles: usize,
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bcc_lattice, m)?)?;
    m.add_function(wrap_pyfunction!(build_kdsm_from_lattice, m)?)?;
    m.add_function(wrap_pyfunction!(embed, m)?)?;
    m.add_function(wrap_pyfunction!(reconstruct, m)?)?;
    m.add_function(wrap_pyfunction!(skin_points, m)?)?;
    m.add_function(wrap_pyfunction!(transfer_weights, m)?)?;
    m.add_function(wrap_pyfunction!(smooth_weights, m)?)?;
    m.add_function(wrap_pyfunction!(root_positions, m)?)?;
    m.add_function(wrap_pyfunction!(kinematic_step, m)?)?;
    Ok(())
}
