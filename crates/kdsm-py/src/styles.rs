//! Bindings of `kdsm_core::styles`: blendshape hair, lagged wetness, attribute blending and
//! the style makers (clump, matte, sag). Conversions and checks only.
use kdsm_core::geometry::body_distance::BodyDistance;
use kdsm_core::hair::kinematic::KinematicParams;
use kdsm_core::styles::{attributes, blend, clump, lengths, matte, ramp, sag, wetness};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{check_count, check_index_list, check_indices, contiguous, flat, rows, to_numpy_rows, out_flat, out_rows};
use crate::core::{
    deformed_kdsm_args, points_and_report, root_triangle_arg, roots_and_body_args, strand_offsets_arg, with_pushout_body,
};

/// CSR strand offsets from 0 to `p`, non-decreasing.
fn knots_of<'a>(arr: &'a PyReadonlyArray1<'_, f32>) -> PyResult<&'a [f32]> {
    let k = flat(arr, "knots", None)?;
    if !ramp::valid_knots(k) {
        return Err(PyValueError::new_err("knots: expected a non-empty, finite, strictly increasing ramp"));
    }
    Ok(k)
}

/// One frame of blendshape hair: every style (lists of (P,) tet, (P,3) bary, (P,) rest
/// lengths) through the deformed KDSM, blended by `wetness` (P,) along `knots` (S,), then
/// length preservation and pushout (by `kdsm_phi` when given, as in `kinematic_step`).
/// Returns ((P,3) float32 points, report dict).
#[pyfunction]
#[pyo3(signature = (kdsm_vertices, tets, strand_offsets_, style_tet, style_bary, style_rest_lengths, knots, wetness,
                    roots, body_vertices, body_triangles, thickness, pushout_iterations, kdsm_phi = None,
                    root_triangle = None, out = None))]
#[allow(clippy::too_many_arguments)]
fn style_blend_step<'py>(
    py: Python<'py>,
    kdsm_vertices: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    strand_offsets_: PyReadonlyArray1<'py, u32>,
    style_tet: Vec<PyReadonlyArray1<'py, u32>>,
    style_bary: Vec<PyReadonlyArray2<'py, f32>>,
    style_rest_lengths: Vec<PyReadonlyArray1<'py, f32>>,
    knots: PyReadonlyArray1<'py, f32>,
    wetness: PyReadonlyArray1<'py, f32>,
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
    let k = knots_of(&knots)?;
    let w = flat(&wetness, "wetness", None)?;
    let p = w.len();
    let off = strand_offsets_arg(&strand_offsets_, p)?;
    let n = k.len();
    check_count("style_tet", style_tet.len(), n, "arrays, one per knot")?;
    check_count("style_bary", style_bary.len(), n, "arrays, one per knot")?;
    check_count("style_rest_lengths", style_rest_lengths.len(), n, "arrays, one per knot")?;
    let mut styles = Vec::with_capacity(n);
    for s in 0..n {
        let e = flat(&style_tet[s], "style_tet", Some(p))?;
        check_index_list(e, t.len(), "style_tet", "tets")?;
        let b = rows::<f32, 3>(&style_bary[s], "style_bary", "float32")?;
        check_count("style_bary", b.len(), p, "rows, one per particle")?;
        let l = flat(&style_rest_lengths[s], "style_rest_lengths", Some(p))?;
        styles.push(blend::StyleEmbedding { tet: e, bary: b, rest_lengths: l });
    }
    let (r, bv, bt) = roots_and_body_args(&roots, off, &body_vertices, &body_triangles, thickness)?;
    let rt = root_triangle_arg(root_triangle.as_ref(), r.len(), bt.len())?;
    let mut out = out_rows::<f32, 3>(py, out, p, "out")?;
    let o = out.rows::<3>();
    let report = py.detach(|| {
        let params = KinematicParams { thickness, pushout_iterations };
        with_pushout_body(bv, bt, rt, (v, t, phi), thickness, off, pushout_iterations, o, |body, o| {
            blend::blend_step(v, t, off, &styles, k, w, r, body, &params, o)
        })
    });
    points_and_report(py, out, &report)
}

/// (P,) float32: each particle's lagged look at time `t` (s) for the water curve (`times`,
/// `values`), `clamp(scale·(C − level), 0, 1)` followed at `speed` (P,) 1/s (inf: no lag); into
/// `out` (P,) when given.
#[pyfunction]
#[pyo3(signature = (times, values, scale, level, speed, t, out = None))]
fn lagged_wetness<'py>(
    py: Python<'py>,
    times: Vec<f32>,
    values: Vec<f32>,
    scale: f32,
    level: PyReadonlyArray1<'py, f32>,
    speed: PyReadonlyArray1<'py, f32>,
    t: f64,
    out: Option<PyReadwriteArray1<'py, f32>>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let curve = wetness::Curve { times, values };
    if !curve.is_valid() {
        return Err(PyValueError::new_err("curve: expected as many values as times, finite, times strictly increasing"));
    }
    if !scale.is_finite() || !t.is_finite() {
        return Err(PyValueError::new_err("scale and t must be finite"));
    }
    let lv = flat(&level, "level", None)?;
    let sp = flat(&speed, "speed", Some(lv.len()))?;
    let mut out = out_flat::<f32>(py, out, lv.len(), "out")?;
    let o = out.as_mut_slice();
    py.detach(|| wetness::lagged_wetness(&curve, scale, lv, sp, t, o));
    Ok(out.into_array())
}

/// (P,) float32: each particle's lagged look at time `t` (s) when every body region has its
/// own wetness curve: particle p follows curve `region[p]` (keys `times[r]`, s, and
/// `values[r]`, wetness) at `speed` (P,) 1/s (inf: no lag); into `out` (P,) when given.
#[pyfunction]
#[pyo3(signature = (times, values, region, speed, t, out = None))]
fn lagged_wetness_regions<'py>(
    py: Python<'py>,
    times: Vec<Vec<f32>>,
    values: Vec<Vec<f32>>,
    region: PyReadonlyArray1<'py, u32>,
    speed: PyReadonlyArray1<'py, f32>,
    t: f64,
    out: Option<PyReadwriteArray1<'py, f32>>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    if times.len() != values.len() || times.is_empty() {
        return Err(PyValueError::new_err("times, values: expected one curve each per region, at least one"));
    }
    let curves: Vec<wetness::Curve> = times.into_iter().zip(values).map(|(times, values)| wetness::Curve { times, values }).collect();
    if let Some(i) = curves.iter().position(|c| !c.is_valid()) {
        return Err(PyValueError::new_err(format!("curve {i}: expected as many values as times, finite, times strictly increasing")));
    }
    if !t.is_finite() {
        return Err(PyValueError::new_err("t must be finite"));
    }
    let rg = flat(&region, "region", None)?;
    if rg.iter().any(|&r| r as usize >= curves.len()) {
        return Err(PyValueError::new_err(format!("region: expected indices below {} (one per curve)", curves.len())));
    }
    let sp = flat(&speed, "speed", Some(rg.len()))?;
    let mut out = out_flat::<f32>(py, out, rg.len(), "out")?;
    let o = out.as_mut_slice();
    py.detach(|| wetness::lagged_wetness_regions(&curves, rg, sp, t, o));
    Ok(out.into_array())
}

/// (P,C) float32: per-particle attributes, the ramp blend at `wetness` (P,) of the styles'
/// rows of `values` (S,C) along `knots` (S,).
#[pyfunction]
fn blend_attributes<'py>(
    py: Python<'py>,
    knots: PyReadonlyArray1<'py, f32>,
    values: PyReadonlyArray2<'py, f32>,
    wetness: PyReadonlyArray1<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let k = knots_of(&knots)?;
    let shape = values.shape().to_vec();
    check_count("values", shape[0], k.len(), "rows, one per knot")?;
    let c = shape[1];
    let vals = contiguous(&values, "values")?;
    let w = flat(&wetness, "wetness", None)?;
    let mut out = vec![0f32; w.len() * c];
    py.detach(|| attributes::blend_attributes(k, vals, c, w, &mut out));
    Ok(PyArray1::from_vec(py, out).reshape([w.len(), c])?.into_any())
}

/// The render primvars in one fused pass: the ramp blend at `wetness` (P,) of the styles'
/// render rows `values` (S,6) (colour r, g, b, specular, roughness, width scale) along `knots`
/// (S,), with `widths` (P,) m the groom's widths. Returns ((P,3) colour, (P,) specular,
/// (P,) roughness, (P,) widths), float32; into `out` (those four arrays) when given.
#[pyfunction]
#[pyo3(signature = (knots, values, wetness, widths, out = None))]
fn style_primvars<'py>(
    py: Python<'py>,
    knots: PyReadonlyArray1<'py, f32>,
    values: PyReadonlyArray2<'py, f32>,
    wetness: PyReadonlyArray1<'py, f32>,
    widths: PyReadonlyArray1<'py, f32>,
    out: Option<(PyReadwriteArray2<'py, f32>, PyReadwriteArray1<'py, f32>, PyReadwriteArray1<'py, f32>, PyReadwriteArray1<'py, f32>)>,
) -> PyResult<Bound<'py, PyAny>> {
    let k = knots_of(&knots)?;
    let vals = rows::<f32, 6>(&values, "values", "float32")?;
    check_count("values", vals.len(), k.len(), "rows, one per knot")?;
    let w = flat(&wetness, "wetness", None)?;
    let p = w.len();
    let bw = flat(&widths, "widths", Some(p))?;
    let (oc, os, or, ow) = match out {
        Some((c, s, r, w)) => (Some(c), Some(s), Some(r), Some(w)),
        None => (None, None, None, None),
    };
    let (mut col, mut spec, mut rough, mut wid) =
        (out_rows::<f32, 3>(py, oc, p, "out colour")?, out_flat(py, os, p, "out specular")?,
         out_flat(py, or, p, "out roughness")?, out_flat(py, ow, p, "out widths")?);
    let (c, s, r, wd) = (col.rows::<3>(), spec.as_mut_slice(), rough.as_mut_slice(), wid.as_mut_slice());
    py.detach(|| attributes::blend_primvars(k, vals, w, bw, c, s, r, wd));
    Ok((col.into_array(), spec.into_array(), rough.into_array(), wid.into_array())
        .into_pyobject(py)?
        .into_any())
}

/// (C,) uint32: cluster-centre strands about `spacing` m apart among `roots` (S,3).
#[pyfunction]
fn clump_centres<'py>(py: Python<'py>, roots: PyReadonlyArray2<'py, f32>, spacing: f32) -> PyResult<Bound<'py, PyArray1<u32>>> {
    let r = rows::<f32, 3>(&roots, "roots", "float32")?;
    if !(spacing > 0.0 && spacing.is_finite()) {
        return Err(PyValueError::new_err(format!("spacing: expected a positive length, got {spacing}")));
    }
    let c = py.detach(|| clump::centres_by_spacing(r, spacing));
    Ok(PyArray1::from_vec(py, c))
}

/// (S,) uint32: for each root (S,3), the position in `centres` of the nearest centre root.
#[pyfunction]
fn clump_assign<'py>(py: Python<'py>, roots: PyReadonlyArray2<'py, f32>, centres: PyReadonlyArray1<'py, u32>) -> PyResult<Bound<'py, PyArray1<u32>>> {
    let r = rows::<f32, 3>(&roots, "roots", "float32")?;
    let c = flat(&centres, "centres", None)?;
    if c.is_empty() {
        return Err(PyValueError::new_err("centres: expected at least one cluster centre"));
    }
    check_index_list(c, r.len(), "centres", "strands")?;
    let a = py.detach(|| clump::assign_nearest(r, c));
    Ok(PyArray1::from_vec(py, a))
}

/// (P,3) float32: the groom (`points` (P,3), `strand_offsets`) clumped toward each strand's
/// centre strand `centre_of` (S,), `strength` at the tip growing as t^`profile`.
#[pyfunction]
fn clump_strands<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets_: PyReadonlyArray1<'py, u32>,
    centre_of: PyReadonlyArray1<'py, u32>,
    strength: f32,
    profile: f32,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let off = strand_offsets_arg(&strand_offsets_, pts.len())?;
    let c = flat(&centre_of, "centre_of", Some(off.len() - 1))?;
    check_index_list(c, off.len() - 1, "centre_of", "strands")?;
    if !(0.0..=1.0).contains(&strength) || !(profile > 0.0) {
        return Err(PyValueError::new_err("strength must be in [0, 1] and profile positive"));
    }
    let mut out = vec![[0f32; 3]; pts.len()];
    py.detach(|| clump::clump(pts, off, c, &clump::ClumpParams { strength, profile }, &mut out));
    Ok(to_numpy_rows(py, out)?.into_any())
}

/// ((P,3) float32, float): a style groom (`points` (P,3), `strand_offsets`) rescaled along
/// each strand to the groom's `rest_lengths` (P,) m (each segment keeps its direction), and
/// the largest relative deviation of its segments from those lengths before.
#[pyfunction]
fn style_rescale_lengths<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets_: PyReadonlyArray1<'py, u32>,
    rest_lengths: PyReadonlyArray1<'py, f32>,
) -> PyResult<(Bound<'py, PyAny>, f64)> {
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let off = strand_offsets_arg(&strand_offsets_, pts.len())?;
    let rest = flat(&rest_lengths, "rest_lengths", Some(pts.len()))?;
    if rest.iter().any(|l| !(l.is_finite() && *l >= 0.0)) {
        return Err(PyValueError::new_err("rest_lengths: expected finite, non-negative lengths"));
    }
    let mut out = vec![[0f32; 3]; pts.len()];
    let before = py.detach(|| {
        let before = lengths::max_length_deviation(pts, off, rest);
        lengths::rescale_to_lengths(pts, off, rest, &mut out);
        before
    });
    Ok((to_numpy_rows(py, out)?.into_any(), before))
}

/// (P,3) float32: the groom matted onto the body (`body_vertices` (N,3), `body_triangles`
/// (M,3)) at `offset` m, `strength` of the way, lengths kept.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn matte_strands<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f32>,
    strand_offsets_: PyReadonlyArray1<'py, u32>,
    body_vertices: PyReadonlyArray2<'py, f32>,
    body_triangles: PyReadonlyArray2<'py, u32>,
    offset: f32,
    strength: f32,
    iterations: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = rows::<f32, 3>(&points, "points", "float32")?;
    let off = strand_offsets_arg(&strand_offsets_, pts.len())?;
    let bv = rows::<f32, 3>(&body_vertices, "body_vertices", "float32")?;
    let bt = rows::<u32, 3>(&body_triangles, "body_triangles", "uint32")?;
    check_indices(bt, bv.len(), "body_triangles")?;
    if bt.is_empty() {
        return Err(PyValueError::new_err("body_triangles: matting needs a body mesh"));
    }
    if !(offset >= 0.0) || !(0.0..=1.0).contains(&strength) {
        return Err(PyValueError::new_err("offset must be non-negative and strength in [0, 1]"));
    }
    let mut out = vec![[0f32; 3]; pts.len()];
    py.detach(|| {
        let body = BodyDistance::new(bv, bt);
        let params = matte::MatteParams { offset, strength, iterations, ..Default::default() };
        matte::matte(pts, off, &body, &params, &mut out)
    });
    Ok(to_numpy_rows(py, out)?.into_any())
}

/// (V,) float64: hair mass at each KDSM vertex, kg, from the embedding (`tet` (P,), `bary`
/// (P,3)) and `particle_mass` kg.
#[pyfunction]
fn sag_vertex_mass<'py>(
    py: Python<'py>,
    vertex_count: usize,
    tets: PyReadonlyArray2<'py, u32>,
    tet: PyReadonlyArray1<'py, u32>,
    bary: PyReadonlyArray2<'py, f32>,
    particle_mass: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    check_indices(t, vertex_count, "tets")?;
    let b = rows::<f32, 3>(&bary, "bary", "float32")?;
    let e = flat(&tet, "tet", Some(b.len()))?;
    check_index_list(e, t.len(), "tet", "tets")?;
    let m = py.detach(|| sag::hair_mass_at_vertices(vertex_count, t, e, b, particle_mass));
    Ok(PyArray1::from_vec(py, m))
}

/// Settles the dynamic mesh of the KDSM (`rest` (V,3), `tets`) under gravity with dry mass
/// `mass` (V,) kg and water `water` (V,) kg for at most `frames` frames of `frame_dt` s (it
/// stops once no vertex moves 1e-6 m in a frame: kdsm_core::styles::sag::settle), the
/// zero-length springs to the reference pose of stiffness `k_anchor` N (edge and altitude
/// springs: the paper's). Returns
/// ((V,3) float32 settled vertices, report dict with the `frames` run).
#[pyfunction]
fn sag_settle<'py>(
    py: Python<'py>,
    rest: PyReadonlyArray2<'py, f32>,
    tets: PyReadonlyArray2<'py, u32>,
    mass: PyReadonlyArray1<'py, f64>,
    water: PyReadonlyArray1<'py, f64>,
    frames: usize,
    frame_dt: f64,
    k_anchor: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let v = rows::<f32, 3>(&rest, "rest", "float32")?;
    let t = rows::<u32, 4>(&tets, "tets", "uint32")?;
    check_indices(t, v.len(), "tets")?;
    let m = flat(&mass, "mass", Some(v.len()))?;
    let w = flat(&water, "water", Some(v.len()))?;
    if m.iter().any(|x| !(*x > 0.0)) || w.iter().any(|x| !(*x >= 0.0)) {
        return Err(PyValueError::new_err("mass: expected positive masses (kg); water: non-negative"));
    }
    if !(k_anchor > 0.0) {
        return Err(PyValueError::new_err(format!("k_anchor: expected a positive stiffness, got {k_anchor}")));
    }
    if !(frame_dt > 0.0) {
        return Err(PyValueError::new_err(format!("frame_dt: expected a positive time step, got {frame_dt}")));
    }
    let (x, report, settled_frames) = py.detach(|| {
        let mut params = sag::SagParams { frames, frame_dt, ..Default::default() };
        params.mesh.k_anchor = k_anchor;
        sag::settle(v, t, m, w, &params)
    });
    let d = PyDict::new(py);
    d.set_item("max_offset", report.max_offset)?;
    d.set_item("frames", settled_frames)?;
    d.set_item("substeps", report.substeps)?;
    d.set_item("cg_iterations", report.cg_iterations)?;
    d.set_item("cg_residual", report.cg_residual)?;
    Ok((to_numpy_rows(py, x)?, d).into_pyobject(py)?.into_any())
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(style_blend_step, m)?)?;
    m.add_function(wrap_pyfunction!(lagged_wetness, m)?)?;
    m.add_function(wrap_pyfunction!(lagged_wetness_regions, m)?)?;
    m.add_function(wrap_pyfunction!(blend_attributes, m)?)?;
    m.add_function(wrap_pyfunction!(style_primvars, m)?)?;
    m.add_function(wrap_pyfunction!(clump_centres, m)?)?;
    m.add_function(wrap_pyfunction!(clump_assign, m)?)?;
    m.add_function(wrap_pyfunction!(clump_strands, m)?)?;
    m.add_function(wrap_pyfunction!(style_rescale_lengths, m)?)?;
    m.add_function(wrap_pyfunction!(matte_strands, m)?)?;
    m.add_function(wrap_pyfunction!(sag_vertex_mass, m)?)?;
    m.add_function(wrap_pyfunction!(sag_settle, m)?)?;
    Ok(())
}
