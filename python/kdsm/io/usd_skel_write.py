"""Writes a kdsm Body as a UsdSkel stage (SkelRoot, Skeleton, SkelAnimation, skinned Mesh), as a
Mesh with time-sampled points (a point cache), and a Groom as linear BasisCurves: test assets
and hand-off to DCCs. `meters_per_unit` and `up_axis` set the stage metadata; the data are
converted into those units and axes so that reading the stage back gives the same body."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from kdsm.body import Body
from kdsm.groom import Groom
from kdsm.io.gltf_write import decompose


def _conversion(meters_per_unit: float, up_axis: str) -> np.ndarray:
    """(4,4): kdsm (metres, Y up) -> stage units and axes."""
    c = np.diag([1 / meters_per_unit] * 3 + [1.0])
    if up_axis == "Z":
        c = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float) @ c
    return c


def _new_stage(path, meters_per_unit, up_axis, fps, frames):
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up_axis == "Z" else UsdGeom.Tokens.y)
    stage.SetTimeCodesPerSecond(fps)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(max(frames - 1, 0))
    return stage


def _gf(m: np.ndarray):
    from pxr import Gf

    return Gf.Matrix4d(*np.asarray(m, float).T.reshape(-1).tolist())


def write_usdskel(path: str | Path, body: Body, *, meters_per_unit: float = 1.0, up_axis: str = "Y") -> Path:
    """Writes `body` (skeleton, weights, joint_world) as /Root (SkelRoot) with /Root/Skel and
    /Root/Skel/Anim and /Root/Body, one time code per frame at body.fps."""
    from pxr import Gf, UsdGeom, UsdSkel, Vt

    c = _conversion(meters_per_unit, up_axis)
    ci = np.linalg.inv(c)
    sk = body.skeleton
    J = sk.joint_count
    F = body.frame_count
    stage = _new_stage(path, meters_per_unit, up_axis, body.fps, F)
    root = UsdSkel.Root.Define(stage, "/Root")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
    paths = []
    for j in range(J):
        p = sk.parents[j]
        paths.append(sk.names[j] if p < 0 else f"{paths[p]}/{sk.names[j]}")
    skel.CreateJointsAttr(paths)
    bind = c @ sk.bind_world @ ci
    world = c @ body.joint_world @ ci
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([_gf(m) for m in bind]))
    parents = np.asarray(sk.parents)
    rest_local = np.array([bind[j] if parents[j] < 0 else np.linalg.inv(bind[parents[j]]) @ bind[j] for j in range(J)])
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([_gf(m) for m in rest_local]))
    anim = UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
    anim.CreateJointsAttr(paths)
    local = world.copy()
    for j in range(J):
        if parents[j] >= 0:
            local[:, j] = np.linalg.inv(world[:, parents[j]]) @ world[:, j]
    t, q, s = decompose(local)
    ta, ra, sa = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    for f in range(F):
        ta.Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, x)) for x in t[f]]), f)
        ra.Set(Vt.QuatfArray([Gf.Quatf(float(x[3]), float(x[0]), float(x[1]), float(x[2])) for x in q[f]]), f)
        sa.Set(Vt.Vec3hArray([Gf.Vec3h(*map(float, x)) for x in s[f]]), f)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])

    mesh = UsdGeom.Mesh.Define(stage, "/Root/Body")
    v = np.asarray(body.rest_vertices, np.float64) @ c[:3, :3].T + c[:3, 3]
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(v.astype(np.float32)))
    tri = np.asarray(body.triangles, np.int32)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tri.reshape(-1)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    w = np.asarray(body.skin_weights, np.float32)
    k = int(min(J, max(1, (w > 0).sum(axis=1).max())))
    top = np.argsort(-w, axis=1, kind="stable")[:, :k]
    tw = np.take_along_axis(w, top, axis=1)
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    binding.CreateJointIndicesPrimvar(False, k).Set(Vt.IntArray.FromNumpy(top.astype(np.int32).reshape(-1)))
    binding.CreateJointWeightsPrimvar(False, k).Set(Vt.FloatArray.FromNumpy(tw.reshape(-1)))
    binding.CreateGeomBindTransformAttr(_gf(np.eye(4)))
    stage.GetRootLayer().Save()
    return Path(path)


def write_point_cache(path: str | Path, body: Body, frames: np.ndarray, *, meters_per_unit: float = 1.0,
                      up_axis: str = "Y") -> Path:
    """Writes /Body as a Mesh whose points are time-sampled: `frames` (F,N,3) metres."""
    from pxr import UsdGeom, Vt

    c = _conversion(meters_per_unit, up_axis)
    stage = _new_stage(path, meters_per_unit, up_axis, body.fps, len(frames))
    mesh = UsdGeom.Mesh.Define(stage, "/Body")
    stage.SetDefaultPrim(mesh.GetPrim())
    tri = np.asarray(body.triangles, np.int32)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tri.reshape(-1)))
    pts = mesh.CreatePointsAttr()
    conv = lambda x: (np.asarray(x, np.float64) @ c[:3, :3].T + c[:3, 3]).astype(np.float32)  # noqa: E731
    pts.Set(Vt.Vec3fArray.FromNumpy(conv(body.rest_vertices)))
    for f, x in enumerate(frames):
        pts.Set(Vt.Vec3fArray.FromNumpy(conv(x)), f)
    stage.GetRootLayer().Save()
    return Path(path)


def write_curves(path: str | Path, groom: Groom, *, meters_per_unit: float = 1.0, up_axis: str = "Y") -> Path:
    """Writes the groom's rest strands as /Groom (linear BasisCurves with vertex widths)."""
    from pxr import UsdGeom, Vt

    c = _conversion(meters_per_unit, up_axis)
    stage = _new_stage(path, meters_per_unit, up_axis, 24.0, 1)
    curves = UsdGeom.BasisCurves.Define(stage, "/Groom")
    stage.SetDefaultPrim(curves.GetPrim())
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    counts = np.diff(np.asarray(groom.strand_offsets, np.int64)).astype(np.int32)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
    p = (np.asarray(groom.points, np.float64) @ c[:3, :3].T + c[:3, 3]).astype(np.float32)
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(p))
    curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy((np.asarray(groom.widths) / meters_per_unit).astype(np.float32)))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
    stage.GetRootLayer().Save()
    return Path(path)
