"""USD import: a body as UsdSkel (SkelRoot, Skeleton, SkelAnimation, skinned Mesh) or as a Mesh
with time-sampled points (a point cache), and a groom as BasisCurves.

Everything comes out in kdsm's frame: metres (the stage's metersPerUnit honoured) and +Y up
(a Z-up stage is rotated -90 degrees about X). Polygons are fan-triangulated and coincident
vertices welded (Body.extras["weld_map"] maps each source point to its welded index).
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from kdsm.body import Body, Skeleton
from kdsm.errors import KdsmError
from kdsm.io.body_check import check_body_mesh, check_weights, dense_weights, weld

log = logging.getLogger("kdsm")

MAX_FRAMES = 100_000
# Row-vector basis matrices, p(t) = [t^3 t^2 t 1] M [p0 p1 p2 p3].
_BASES = {
    "bezier": (np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 3, 0, 0], [1, 0, 0, 0]], float), 3),
    "bspline": (np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]], float) / 6, 1),
    "catmullRom": (np.array([[-1, 3, -3, 1], [2, -5, 4, -1], [-1, 0, 1, 0], [0, 2, 0, 0]], float) / 2, 1),
}


def _open(path: str | Path):
    from pxr import Usd

    path = Path(path)
    if not path.exists():
        raise KdsmError(f"{path}: file not found")
    try:
        stage = Usd.Stage.Open(str(path))
    except Exception as e:  # pxr raises Tf.ErrorException with a multi-line message
        raise KdsmError(f"{path.name}: cannot open the USD stage ({str(e).strip().splitlines()[-1][:160]})") from None
    if stage is None:
        raise KdsmError(f"{path.name}: cannot open the USD stage")
    return stage


def stage_conversion(stage) -> np.ndarray:
    """(4,4) column-vector matrix from stage units and axes to kdsm's metres, +Y up."""
    from pxr import UsdGeom

    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not (math.isfinite(mpu) and mpu > 0):
        raise KdsmError(f"metersPerUnit: expected a positive number, found {mpu}")
    c = np.diag([mpu, mpu, mpu, 1.0])
    if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z:
        rot = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], float)
        c = rot @ c
    return c


def _m(gf) -> np.ndarray:
    """Gf matrix (row vectors) -> numpy (4,4) column-vector matrix."""
    return np.array(gf, dtype=np.float64).reshape(4, 4).T


def _triangulate(name: str, counts: np.ndarray, indices: np.ndarray, n_points: int, left_handed: bool) -> np.ndarray:
    counts = np.asarray(counts, np.int64)
    indices = np.asarray(indices, np.int64)
    if (counts < 0).any() or counts.sum() != len(indices):
        raise KdsmError(f"{name}: faceVertexCounts sum to {counts.sum()}, faceVertexIndices has {len(indices)}")
    if len(indices) and (indices.min() < 0 or indices.max() >= n_points):
        raise KdsmError(f"{name}: faceVertexIndices: an index is outside the {n_points} points")
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    tri_per = np.maximum(counts - 2, 0)
    face = np.repeat(np.arange(len(counts)), tri_per)
    k = np.arange(tri_per.sum()) - np.repeat(np.cumsum(tri_per) - tri_per, tri_per)
    s = start[face]
    t = np.stack([indices[s], indices[s + k + 1], indices[s + k + 2]], 1)
    return t[:, [0, 2, 1]] if left_handed else t


def _time_codes(stage, fps: float, time_start, time_end, samples: list[float]) -> np.ndarray:
    tcps = stage.GetTimeCodesPerSecond()
    if stage.HasAuthoredTimeCodeRange():
        lo, hi = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    elif samples:
        lo, hi = min(samples), max(samples)
    else:
        lo = hi = 0.0
    lo = lo if time_start is None else float(time_start) * tcps
    hi = hi if time_end is None else float(time_end) * tcps
    if not hi >= lo:
        raise KdsmError(f"time range: {lo / tcps:g}..{hi / tcps:g} s is empty")
    frames = int(math.floor((hi - lo) / tcps * fps + 1e-6)) + 1
    if frames > MAX_FRAMES:
        raise KdsmError(f"time range: {frames} frames at {fps:g} fps is more than {MAX_FRAMES}")
    return lo + np.arange(frames) * tcps / fps


def _mesh_arrays(name: str, prim, time) -> tuple[np.ndarray, np.ndarray]:
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh(prim)
    points = mesh.GetPointsAttr().Get(time)
    if points is None or len(points) == 0:
        raise KdsmError(f"{name}: {prim.GetPath()}: the mesh has no points")
    pts = np.array(points, np.float64)
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get() or [], np.int64)
    idx = np.array(mesh.GetFaceVertexIndicesAttr().Get() or [], np.int64)
    left = mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
    return pts, _triangulate(f"{name}: {prim.GetPath()}", counts, idx, len(pts), left)


def _finish(name: str, positions: np.ndarray, triangles: np.ndarray):
    if not np.isfinite(positions).all():
        raise KdsmError(f"{name}: a point is not finite (NaN or infinity)")
    welded, weld_map = weld(positions.astype(np.float32))
    tris, report = check_body_mesh(name, welded, weld_map[triangles])
    return welded, weld_map, tris, report


def _usd_errors(fn):
    """Turns a USD runtime error (Tf.ErrorException) raised inside `fn` into one KdsmError line."""
    import functools

    @functools.wraps(fn)
    def wrapper(path, *args, **kwargs):
        from pxr import Tf

        try:
            return fn(path, *args, **kwargs)
        except Tf.ErrorException as e:
            lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
            raise KdsmError(f"{Path(path).name}: USD error: {(lines[-1] if lines else 'unknown')[:200]}") from None

    return wrapper


@_usd_errors
def read_usd_body(path: str | Path, *, prim: str | None = None, fps: float = 24.0, time_start: float | None = None,
                  time_end: float | None = None, static: bool = False) -> Body:
    """Reads a body from a USD stage.

    A SkelRoot with a bound Skeleton (and SkelAnimation) gives a skinned Body: joint_world
    from the animation, bind_world from the skeleton's bind transforms, LBS weights from the
    meshes' skel:jointIndices/jointWeights. Otherwise a Mesh (`prim`, or the first mesh) whose
    points are time-sampled gives a point-cached Body. A stage with neither animation gives
    one still frame when `static`, else KdsmError.
    fps: frames per second sampled; time_start/time_end: seconds (default the stage's range).
    """
    from pxr import Usd, UsdGeom, UsdSkel

    name = Path(path).name
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise KdsmError(f"{name}: fps: expected a positive number, found {fps!r}")
    stage = _open(path)
    conv = stage_conversion(stage)
    conv_inv = np.linalg.inv(conv)
    roots = [p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]
    if prim is not None:
        target = stage.GetPrimAtPath(prim)
        if not target or not target.IsValid():
            raise KdsmError(f"{name}: prim {prim} does not exist")
        roots = [r for r in roots if str(target.GetPath()).startswith(str(r.GetPath()))
                 or str(r.GetPath()).startswith(str(target.GetPath()))]
    cache = UsdSkel.Cache()
    bindings = []
    for r in roots:
        root = UsdSkel.Root(r)
        cache.Populate(root, Usd.PrimDefaultPredicate)
        bindings += [b for b in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate) if b.GetSkinningTargets()]
    if bindings:
        return _skinned_body(name, stage, cache, bindings, conv, conv_inv, fps, time_start, time_end, static)
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    if prim is not None:
        meshes = [p for p in meshes if str(p.GetPath()) == prim]
    if not meshes:
        raise KdsmError(f"{name}: no Mesh{' at ' + prim if prim else ''} and no skinned SkelRoot in the stage")
    if len(meshes) > 1:
        log.warning("%s: %d meshes; using %s (set body.prim to choose)", name, len(meshes), meshes[0].GetPath())
    mesh_prim = meshes[0]
    attr = UsdGeom.Mesh(mesh_prim).GetPointsAttr()
    samples = list(attr.GetTimeSamples())
    xf = UsdGeom.Xformable(mesh_prim)
    rest_time = Usd.TimeCode.Default() if attr.HasAuthoredValue() and attr.Get(Usd.TimeCode.Default()) is not None \
        else Usd.TimeCode(samples[0] if samples else 0.0)
    pts, tris = _mesh_arrays(name, mesh_prim, rest_time)
    world0 = conv @ _m(xf.ComputeLocalToWorldTransform(rest_time))
    rest = pts @ world0[:3, :3].T + world0[:3, 3]
    welded, weld_map, triangles, report = _finish(name, rest, tris)
    first = np.zeros(len(welded), np.int64)
    first[weld_map[::-1]] = np.arange(len(weld_map))[::-1]
    extras = {"source": str(path), "weld_map": weld_map, "mesh_report": report, "prim": str(mesh_prim.GetPath())}
    if not samples and not xf.TransformMightBeTimeVarying():
        if not static:
            raise KdsmError(f"{name}: {mesh_prim.GetPath()}: no skeleton and no time-sampled points: the body is "
                            f"static (set body.static = true to run it as one still frame)")
        return _static_body(Path(path).stem, welded, triangles, fps, extras)
    codes = _time_codes(stage, float(fps), time_start, time_end, samples)
    cache_frames = np.empty((len(codes), len(welded), 3), np.float32)
    for f, code in enumerate(codes):
        p = attr.Get(Usd.TimeCode(code))
        p = np.array(p, np.float64) if p is not None else np.zeros((0, 3))
        if len(p) != len(pts):
            raise KdsmError(f"{name}: {mesh_prim.GetPath()}.points at time {code:g}: {len(p)} points, the rest "
                            f"pose has {len(pts)}")
        w = conv @ _m(xf.ComputeLocalToWorldTransform(Usd.TimeCode(code)))
        p = p @ w[:3, :3].T + w[:3, 3]
        if not np.isfinite(p).all():
            raise KdsmError(f"{name}: {mesh_prim.GetPath()}.points at time {code:g}: a point is not finite")
        cache_frames[f] = p[first]
    extras["time_codes"] = codes
    return Body(rest_vertices=welded, triangles=triangles, point_cache=cache_frames, fps=float(fps),
                name=Path(path).stem, extras=extras)


def _static_body(name: str, vertices, triangles, fps, extras) -> Body:
    skeleton = Skeleton(names=["static"], parents=np.array([-1], np.int32), bind_world=np.eye(4)[None])
    return Body(rest_vertices=vertices, triangles=triangles, skeleton=skeleton,
                skin_weights=np.ones((len(vertices), 1), np.float32), joint_world=np.eye(4)[None, None].copy(),
                fps=float(fps), name=name, extras=extras)


def _skinned_body(name, stage, cache, bindings, conv, conv_inv, fps, time_start, time_end, static) -> Body:
    from pxr import Usd, UsdGeom

    skeletons = {str(b.GetSkeleton().GetPrim().GetPath()) for b in bindings}
    if len(skeletons) > 1:
        raise KdsmError(f"{name}: meshes are bound to {len(skeletons)} skeletons ({', '.join(sorted(skeletons))}); "
                        f"one skeleton per body is supported")
    skel = bindings[0].GetSkeleton()
    query = cache.GetSkelQuery(skel)
    if not query:
        raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}: invalid skeleton")
    order = [str(j) for j in query.GetJointOrder()]
    J = len(order)
    if J == 0:
        raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}: the skeleton has no joints")
    parents = np.array(query.GetTopology().GetParentIndices(), np.int32)
    if (parents >= np.arange(J)).any():
        raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}.joints: a parent comes after its child")
    bind_skel = np.array(query.GetJointWorldBindTransforms(), np.float64).reshape(J, 4, 4).transpose(0, 2, 1)
    if not np.isfinite(bind_skel).all():
        raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}.bindTransforms: not finite")
    skel_xf = UsdGeom.Xformable(skel.GetPrim())
    anim = query.GetAnimQuery()
    samples = list(anim.GetJointTransformTimeSamples()) if anim else []
    rest_code = Usd.TimeCode(samples[0]) if samples else Usd.TimeCode.Default()
    to_world0 = conv @ _m(skel_xf.ComputeLocalToWorldTransform(rest_code))
    index = {j: i for i, j in enumerate(order)}
    positions, triangles, w_rows, w_cols, w_vals, base = [], [], [], [], [], 0
    for binding in bindings:
        for sq in binding.GetSkinningTargets():
            mp = sq.GetPrim()
            where = f"{name}: {mp.GetPath()}"
            if not mp.IsA(UsdGeom.Mesh):
                log.warning("%s: skinned prim is not a Mesh; ignored", where)
                continue
            pts, tris = _mesh_arrays(name, mp, Usd.TimeCode.Default())
            n = len(pts)
            geom = _m(sq.GetGeomBindTransform(Usd.TimeCode.Default()))
            p = pts @ geom[:3, :3].T + geom[:3, 3]
            p = p @ to_world0[:3, :3].T + to_world0[:3, 3]
            result = sq.ComputeJointInfluences()
            if not result:
                raise KdsmError(f"{where}: skel:jointIndices / skel:jointWeights are missing or malformed")
            ji, jw = result
            ji = np.array(ji, np.int64)
            jw = np.array(jw, np.float64)
            k = sq.GetNumInfluencesPerComponent()
            if sq.IsRigidlyDeformed():
                ji, jw = np.tile(ji, n), np.tile(jw, n)
            if len(ji) != n * k or len(jw) != n * k:
                raise KdsmError(f"{where}: expected {n * k} joint influences ({k} per point), found {len(ji)}")
            local_order = sq.GetJointOrder()
            if local_order:
                missing = [str(j) for j in local_order if str(j) not in index]
                if missing:
                    raise KdsmError(f"{where}: skel:joints: joint {missing[0]!r} is not in the skeleton")
                jmap = np.array([index[str(j)] for j in local_order], np.int64)
            else:
                jmap = np.arange(J)
            used = jw != 0
            if used.any() and (ji[used].min() < 0 or ji[used].max() >= len(jmap)):
                raise KdsmError(f"{where}: primvars:skel:jointIndices: an index is outside the {len(jmap)} joints")
            if not np.isfinite(jw).all():
                raise KdsmError(f"{where}: primvars:skel:jointWeights: not finite")
            w_rows.append(np.repeat(np.arange(n), k)[used] + base)
            w_cols.append(jmap[ji[used]])
            w_vals.append(jw[used])
            positions.append(p)
            triangles.append(tris + base)
            base += n
    if not positions:
        raise KdsmError(f"{name}: no skinned Mesh under the SkelRoot")
    welded, weld_map, tris, report = _finish(name, np.concatenate(positions), np.concatenate(triangles))
    rows = weld_map[np.concatenate(w_rows)]
    dense = dense_weights(len(welded), J, rows, np.concatenate(w_cols), np.concatenate(w_vals))
    weights = check_weights(name, dense)
    if not samples and not skel_xf.TransformMightBeTimeVarying():
        if not static:
            raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}: the skeleton has no animation: the body is static "
                            f"(set body.static = true to run it as one still frame)")
        codes = np.array([rest_code.GetValue() if samples else 0.0])
    else:
        codes = _time_codes(stage, float(fps), time_start, time_end, samples)
    joint_world = np.empty((len(codes), J, 4, 4))
    for f, code in enumerate(codes):
        tc = Usd.TimeCode(code)
        xf = query.ComputeJointSkelTransforms(tc)
        m = np.array(xf, np.float64).reshape(J, 4, 4).transpose(0, 2, 1)
        joint_world[f] = conv @ _m(skel_xf.ComputeLocalToWorldTransform(tc)) @ m @ conv_inv
    if not np.isfinite(joint_world).all():
        raise KdsmError(f"{name}: {skel.GetPrim().GetPath()}: the animation produces non-finite joint transforms")
    bind_world = to_world0 @ bind_skel @ conv_inv
    skeleton = Skeleton(names=[j.rsplit("/", 1)[-1] for j in order], parents=parents, bind_world=bind_world)
    return Body(rest_vertices=welded, triangles=tris, skeleton=skeleton, skin_weights=weights,
                joint_world=joint_world, fps=float(fps), name=Path(name).stem,
                extras={"weld_map": weld_map, "mesh_report": report, "time_codes": codes,
                        "skeleton": str(skel.GetPrim().GetPath())})


def sample_cubic(points: np.ndarray, counts: np.ndarray, basis: str, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples nonperiodic cubic curves (CSR by `counts`) to polylines, `samples` points per
    segment plus the end point. bezier: 3k+1 control points per curve; bspline/catmullRom:
    at least 4. Curves too short for one segment keep their control points.
    Returns (points (Q,3), counts (C,))."""
    m, step = _BASES[basis]
    counts = np.asarray(counts, np.int64)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    nseg = np.where(counts >= 4, (counts - 4) // step + 1, 0)
    seg_curve = np.repeat(np.arange(len(counts)), nseg)
    seg_first = start[seg_curve] + step * (np.arange(nseg.sum()) - np.repeat(np.cumsum(nseg) - nseg, nseg))
    u = np.arange(samples) / samples
    powers = np.stack([u ** 3, u ** 2, u, np.ones_like(u)], 1) @ m          # (k,4)
    ctrl = points[seg_first[:, None] + np.arange(4)]                          # (G,4,3)
    sampled = np.einsum("kc,gcd->gkd", powers, ctrl)                          # (G,k,3)
    end_w = np.array([1.0, 1.0, 1.0, 1.0]) @ m                                # t = 1
    out_counts = np.where(nseg > 0, nseg * samples + 1, counts)
    out_start = np.concatenate([[0], np.cumsum(out_counts)[:-1]])
    out = np.empty((int(out_counts.sum()), 3))
    local = np.arange(nseg.sum()) - np.repeat(np.cumsum(nseg) - nseg, nseg)
    idx = out_start[seg_curve][:, None] + local[:, None] * samples + np.arange(samples)
    out[idx.reshape(-1)] = sampled.reshape(-1, 3)
    has = nseg > 0
    last_first = start + step * (nseg - 1)
    ends = np.einsum("c,gcd->gd", end_w, points[last_first[has][:, None] + np.arange(4)])
    out[(out_start + out_counts - 1)[has]] = ends
    for c in np.flatnonzero(~has):  # rare: curves too short to be cubic
        out[out_start[c]: out_start[c] + counts[c]] = points[start[c]: start[c] + counts[c]]
    return out, out_counts


PRIMVARS = {"wetness": "wetness", "specular": "specular", "displayColor": "color"}


@_usd_errors
def read_usd_curves(path: str | Path, *, prim: str | None = None, time: float | None = None,
                    samples_per_segment: int = 4, primvars: dict | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Reads a groom's BasisCurves (`prim`, or every BasisCurves in the stage) at time code `time`
    (default: the authored default, else the first sample) as linear strands in metres, +Y up.
    Cubic curves are sampled to polylines. Returns (points (P,3), strand_offsets (S+1,),
    widths (P,) metres or None). When `primvars` is a dict, the per-vertex primvars wetness,
    specular and displayColor (as "color") of linear curves are stored in it ((P,) / (P,3))."""
    from pxr import Usd, UsdGeom

    name = Path(path).name
    stage = _open(path)
    conv = stage_conversion(stage)
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if prim is not None:
        p = stage.GetPrimAtPath(prim)
        if not p or not p.IsA(UsdGeom.BasisCurves):
            raise KdsmError(f"{name}: groom.prim: {prim} is not a BasisCurves prim")
        prims = [p]
    else:
        prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.BasisCurves)]
    if not prims:
        raise KdsmError(f"{name}: no BasisCurves in the stage: the groom is empty")
    all_pts, all_counts, all_w, have_w = [], [], [], True
    for p in prims:
        curves = UsdGeom.BasisCurves(p)
        attr = curves.GetPointsAttr()
        ts = attr.GetTimeSamples()
        code = Usd.TimeCode(time) if time is not None else (
            Usd.TimeCode.Default() if attr.Get(Usd.TimeCode.Default()) is not None or not ts else Usd.TimeCode(ts[0]))
        pts = attr.Get(code)
        pts = np.array(pts if pts is not None else [], np.float64).reshape(-1, 3)
        counts = np.array(curves.GetCurveVertexCountsAttr().Get(code) or [], np.int64)
        where = f"{name}: {p.GetPath()}"
        if (counts < 0).any() or counts.sum() != len(pts):
            raise KdsmError(f"{where}: curveVertexCounts sum to {counts.sum()}, the curves have {len(pts)} points")
        widths = curves.GetWidthsAttr().Get(code)
        interp = curves.GetWidthsInterpolation()
        w = None
        if widths is not None and len(widths):
            widths = np.array(widths, np.float64)
            if interp == UsdGeom.Tokens.constant or len(widths) == 1:
                w = np.full(len(pts), widths[0])
            elif len(widths) == len(pts):
                w = widths
            else:
                log.warning("%s: widths with %s interpolation not used; default widths", where, interp)
        kind = curves.GetTypeAttr().Get(code)
        if kind == UsdGeom.Tokens.cubic:
            basis = str(curves.GetBasisAttr().Get(code))
            if basis not in _BASES:
                raise KdsmError(f"{where}.basis: expected bezier, bspline or catmullRom, found {basis!r}")
            if curves.GetWrapAttr().Get(code) == UsdGeom.Tokens.periodic:
                raise KdsmError(f"{where}.wrap: periodic curves are not hair strands")
            sampled, new_counts = sample_cubic(pts, counts, basis, int(samples_per_segment))
            if w is not None:
                w = sample_cubic(np.repeat(w[:, None], 3, 1), counts, basis, int(samples_per_segment))[0][:, 0]
            pts, counts = sampled, new_counts
        elif primvars is not None:
            api = UsdGeom.PrimvarsAPI(p)
            for usd_name, key in PRIMVARS.items():
                pv = api.GetPrimvar(usd_name)
                if pv and pv.HasValue():
                    v = np.array(pv.ComputeFlattened(code), np.float32)
                    if len(v) == len(pts) and np.isfinite(v).all():
                        primvars.setdefault(key, []).append(v)
                    else:
                        log.warning("%s: primvars:%s is not one finite value per point; not used", where, usd_name)
        m = conv @ _m(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(code))
        pts = pts @ m[:3, :3].T + m[:3, 3]
        if w is not None:
            w = w * mpu * abs(np.linalg.det(m[:3, :3]) / mpu ** 3) ** (1 / 3)
        all_pts.append(pts)
        all_counts.append(counts)
        all_w.append(w)
        have_w &= w is not None
    counts = np.concatenate(all_counts)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    widths = np.concatenate(all_w) if have_w else None
    if primvars is not None:
        for key in list(primvars):
            if len(primvars[key]) == len(prims):
                primvars[key] = np.concatenate(primvars[key])
            else:
                log.warning("%s: primvars for %s on only some BasisCurves prims; not used", name, key)
                del primvars[key]
    return np.concatenate(all_pts), offsets, widths
