"""USD output: the body, the hair and the KDSM of a run as one animated stage.

Each prim's attribute default is the reference (rest) pose and its time samples are the
animation, so a DCC shows the rest pose outside the frame range and the shot inside it.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt


def _extent(points: np.ndarray) -> Vt.Vec3fArray:
    lo = points.min(axis=0) if len(points) else np.zeros(3, np.float32)
    hi = points.max(axis=0) if len(points) else np.zeros(3, np.float32)
    return Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


def _hair_extent(points: np.ndarray, widths: np.ndarray) -> Vt.Vec3fArray:
    pad = float(widths.max()) * 0.5 if len(widths) else 0.0
    lo = (points.min(axis=0) - pad) if len(points) else np.zeros(3)
    hi = (points.max(axis=0) + pad) if len(points) else np.zeros(3)
    return Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


class StageWriter:
    """Writes `/World/Body` (Mesh), `/World/Hair` (linear BasisCurves with widths) and
    `/World/Kdsm` (TetMesh) to `path`, through a temporary file renamed on `close()`.

    body_vertices (N,3), triangles (M,3); hair_points (P,3), strand_offsets (S+1,), widths (P,);
    kdsm_vertices (V,3), tets (T,4); all in the rest pose. `fps` sets timeCodesPerSecond.
    """

    def __init__(self, path: str | os.PathLike, *, body_vertices, triangles, hair_points, strand_offsets,
                 widths, kdsm_vertices, tets, fps: float, start: int, end: int, meters_per_unit: float = 1.0,
                 primvars: dict | None = None, velocities: bool = True):
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp{self.path.suffix}")
        layer = Sdf.Layer.CreateNew(str(self._tmp))
        stage = Usd.Stage.Open(layer)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
        stage.SetTimeCodesPerSecond(fps)
        stage.SetFramesPerSecond(fps)
        stage.SetStartTimeCode(start)
        stage.SetEndTimeCode(end)
        world = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(world.GetPrim())

        mesh = UsdGeom.Mesh.Define(stage, "/World/Body")
        tri = np.ascontiguousarray(triangles, np.int32)
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tri.reshape(-1)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(body_vertices, np.float32)))
        mesh.CreateExtentAttr(_extent(body_vertices))

        curves = UsdGeom.BasisCurves.Define(stage, "/World/Hair")
        curves.CreateTypeAttr(UsdGeom.Tokens.linear)
        counts = np.diff(np.asarray(strand_offsets, np.int64)).astype(np.int32)
        curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
        curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(hair_points, np.float32)))
        w = curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy(np.ascontiguousarray(widths, np.float32)))
        curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
        self._widths = np.asarray(widths, np.float32)
        curves.CreateExtentAttr(_hair_extent(hair_points, self._widths))
        del w

        tet = UsdGeom.TetMesh.Define(stage, "/World/Kdsm")
        tets32 = np.ascontiguousarray(tets, np.int32)
        tet.CreateTetVertexIndicesAttr(Vt.Vec4iArray.FromNumpy(tets32))
        tet.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(kdsm_vertices, np.float32)))
        tet.CreateExtentAttr(_extent(kdsm_vertices))
        surface = UsdGeom.TetMesh.ComputeSurfaceFaces(tet, Usd.TimeCode.Default())
        tet.CreateSurfaceFaceVertexIndicesAttr(surface)
        # The KDSM is a working structure: visible on request, not in renders.
        UsdGeom.Imageable(tet).CreatePurposeAttr(UsdGeom.Tokens.guide)

        self._stage, self._layer = stage, layer
        self._mesh, self._curves, self._tet = mesh, curves, tet
        self._fps = float(fps)
        self._velocities = velocities
        self._previous: tuple[float, list[np.ndarray]] | None = None
        self._first_velocity_pending = False
        self._primvars: dict[str, UsdGeom.Primvar] = {}
        self._strands = len(counts)
        self._particles = len(hair_points)
        for name, values in (primvars or {}).items():
            self._write_primvar(name, values, Usd.TimeCode.Default())

    def _write_primvar(self, name: str, values, t) -> None:
        """Hair primvar `name`: (P,) or (P,3) per particle (vertex), (S,) or (S,3) per strand
        (uniform); "color"/"colour" become displayColor. Other shapes are skipped."""
        values = np.asarray(values)
        if values.dtype.kind not in "fiub" or values.ndim not in (1, 2) or (values.ndim == 2 and values.shape[1] != 3):
            return
        n = len(values)
        if n == self._particles:
            interp = UsdGeom.Tokens.vertex
        elif n == self._strands:
            interp = UsdGeom.Tokens.uniform
        else:
            return
        key = "displayColor" if name in ("color", "colour") else name
        if key not in self._primvars:
            api = UsdGeom.PrimvarsAPI(self._curves)
            vtype = Sdf.ValueTypeNames.Color3fArray if key == "displayColor" else (
                Sdf.ValueTypeNames.Float3Array if values.ndim == 2 else Sdf.ValueTypeNames.FloatArray)
            self._primvars[key] = api.CreatePrimvar(key, vtype, interp)
        data = np.ascontiguousarray(values, np.float32)
        arr = Vt.Vec3fArray.FromNumpy(data) if data.ndim == 2 else Vt.FloatArray.FromNumpy(data)
        self._primvars[key].Set(arr, t)

    def _write_velocities(self, t0: float, t1: float, before: list[np.ndarray], after: list[np.ndarray],
                          at: float) -> None:
        dt = (t1 - t0) / self._fps
        for prim, a, b in zip((self._mesh, self._curves, self._tet), before, after):
            v = (b.astype(np.float64) - a) / dt if dt > 0 else np.zeros_like(b)
            attr = prim.GetVelocitiesAttr() if prim.GetVelocitiesAttr().IsAuthored() else prim.CreateVelocitiesAttr()
            attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(v, np.float32)), Usd.TimeCode(at))

    def add_frame(self, time_code: float, body_vertices, hair_points, kdsm_vertices, *,
                  primvars: dict | None = None) -> None:
        """Time samples of one frame's positions (each (n,3), same counts as the rest pose),
        velocities (m/s, the difference from the previous frame added; the first frame gets the
        difference to the second) and optional per-frame hair primvars (see _write_primvar)."""
        t = Usd.TimeCode(time_code)
        for name, values in (primvars or {}).items():
            self._write_primvar(name, values, t)
        if self._velocities:
            current = [np.asarray(x, np.float32) for x in (body_vertices, hair_points, kdsm_vertices)]
            if self._previous is not None:
                t_prev, prev = self._previous
                self._write_velocities(t_prev, time_code, prev, current, time_code)
                if self._first_velocity_pending:
                    self._write_velocities(t_prev, time_code, prev, current, t_prev)
                    self._first_velocity_pending = False
            else:
                self._first_velocity_pending = True
            self._previous = (float(time_code), [c.copy() for c in current])
        self._mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(body_vertices, np.float32)), t)
        self._mesh.GetExtentAttr().Set(_extent(body_vertices), t)
        self._curves.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(hair_points, np.float32)), t)
        self._curves.GetExtentAttr().Set(_hair_extent(hair_points, self._widths), t)
        self._tet.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(kdsm_vertices, np.float32)), t)
        self._tet.GetExtentAttr().Set(_extent(kdsm_vertices), t)

    def close(self) -> Path:
        """Saves the stage and moves it into place."""
        if self._velocities and self._first_velocity_pending and self._previous is not None:
            t, prev = self._previous  # a single frame: at rest
            self._write_velocities(t, t, prev, prev, t)
        self._layer.Save()
        del self._stage
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drops the partial stage."""
        try:
            self._tmp.unlink()
        except FileNotFoundError:
            pass


def write_stage(path, body, groom, kdsm, frames, *, start: int | None = None, end: int | None = None) -> Path:
    """Writes a whole run at once: `frames` is a list of (frame, body_vertices (N,3),
    hair_points (P,3), kdsm_vertices (V,3)); the rest pose comes from body, groom and kdsm."""
    frames = list(frames)
    codes = [f for f, *_ in frames] or [0]
    writer = StageWriter(
        path, body_vertices=body.rest_vertices, triangles=body.triangles, hair_points=groom.points,
        strand_offsets=groom.strand_offsets, widths=groom.widths, kdsm_vertices=kdsm.vertices, tets=kdsm.tets,
        fps=body.fps, start=min(codes) if start is None else start, end=max(codes) if end is None else end)
    try:
        for f, b, h, k in frames:
            writer.add_frame(f, b, h, k)
    except BaseException:
        writer.abort()
        raise
    return writer.close()
