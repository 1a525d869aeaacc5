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


def _set_stage_metadata(stage, fps: float, start: int, end: int, meters_per_unit: float) -> None:
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    stage.SetStartTimeCode(start)
    stage.SetEndTimeCode(end)


def define_rest_prims(stage, *, body_vertices, triangles, hair_points, strand_offsets, widths, kdsm_vertices, tets):
    """Defines /World, /World/Body, /World/Hair and /World/Kdsm with the rest pose as the
    attribute defaults; returns the (Mesh, BasisCurves, TetMesh) schema objects."""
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
    curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy(np.ascontiguousarray(widths, np.float32)))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
    curves.CreateExtentAttr(_hair_extent(hair_points, np.asarray(widths, np.float32)))

    tet = UsdGeom.TetMesh.Define(stage, "/World/Kdsm")
    tets32 = np.ascontiguousarray(tets, np.int32)
    tet.CreateTetVertexIndicesAttr(Vt.Vec4iArray.FromNumpy(tets32))
    tet.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(kdsm_vertices, np.float32)))
    tet.CreateExtentAttr(_extent(kdsm_vertices))
    surface = UsdGeom.TetMesh.ComputeSurfaceFaces(tet, Usd.TimeCode.Default())
    tet.CreateSurfaceFaceVertexIndicesAttr(surface)
    # The KDSM is a working structure: visible on request, not in renders.
    UsdGeom.Imageable(tet).CreatePurposeAttr(UsdGeom.Tokens.guide)
    return mesh, curves, tet


class StageWriter:
    """Writes `/World/Body` (Mesh), `/World/Hair` (linear BasisCurves with widths) and
    `/World/Kdsm` (TetMesh) to `path`, through a temporary file renamed on `close()`.

    body_vertices (N,3), triangles (M,3); hair_points (P,3), strand_offsets (S+1,), widths (P,);
    kdsm_vertices (V,3), tets (T,4); all in the rest pose. `fps` sets timeCodesPerSecond.
    """

    def __init__(self, path: str | os.PathLike, *, body_vertices, triangles, hair_points, strand_offsets,
                 widths, kdsm_vertices, tets, fps: float, start: int, end: int, meters_per_unit: float = 1.0):
        self.path = Path(path)
        self._tmp, layer = _atomic_layer(self.path)
        stage = Usd.Stage.Open(layer)
        _set_stage_metadata(stage, fps, start, end, meters_per_unit)
        mesh, curves, tet = define_rest_prims(
            stage, body_vertices=body_vertices, triangles=triangles, hair_points=hair_points,
            strand_offsets=strand_offsets, widths=widths, kdsm_vertices=kdsm_vertices, tets=tets)
        self._widths = np.asarray(widths, np.float32)
        self._stage, self._layer = stage, layer
        self._mesh, self._curves, self._tet = mesh, curves, tet

    def add_frame(self, time_code: float, body_vertices, hair_points, kdsm_vertices) -> None:
        """Time samples of one frame's positions (each (n,3), same counts as the rest pose)."""
        t = Usd.TimeCode(time_code)
        self._mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(body_vertices, np.float32)), t)
        self._mesh.GetExtentAttr().Set(_extent(body_vertices), t)
        self._curves.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(hair_points, np.float32)), t)
        self._curves.GetExtentAttr().Set(_hair_extent(hair_points, self._widths), t)
        self._tet.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(kdsm_vertices, np.float32)), t)
        self._tet.GetExtentAttr().Set(_extent(kdsm_vertices), t)

    def close(self) -> Path:
        """Saves the stage and moves it into place."""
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


# --- Streaming layout: a rest layer, one layer per frame, and a top-level stage of clips ---

REST_LAYER = "rest.usdc"
MANIFEST_LAYER = "manifest.usda"


def _atomic_layer(path: Path):
    """A new layer at a temporary name beside `path`; `os.replace` it into place after Save()."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    if tmp.exists():
        tmp.unlink()
    return tmp, Sdf.Layer.CreateNew(str(tmp))


def write_rest_layer(path, *, body_vertices, triangles, hair_points, strand_offsets, widths, kdsm_vertices,
                     tets) -> Path:
    """Writes the rest pose (topology, widths, rest positions as defaults) as its own layer."""
    path = Path(path)
    tmp, layer = _atomic_layer(path)
    stage = Usd.Stage.Open(layer)
    define_rest_prims(stage, body_vertices=body_vertices, triangles=triangles, hair_points=hair_points,
                      strand_offsets=strand_offsets, widths=widths, kdsm_vertices=kdsm_vertices, tets=tets)
    layer.Save()
    del stage
    os.replace(tmp, path)
    return path


def write_frame_layer(path, frame: int, *, body_vertices, hair_points, widths, kdsm_vertices) -> Path:
    """Writes one frame's positions and extents as time samples at `frame` (overs only)."""
    path = Path(path)
    tmp, layer = _atomic_layer(path)
    stage = Usd.Stage.Open(layer)
    t = Usd.TimeCode(frame)
    for prim_path, points, extent in (
        ("/World/Body", body_vertices, _extent(body_vertices)),
        ("/World/Hair", hair_points, _hair_extent(hair_points, np.asarray(widths, np.float32))),
        ("/World/Kdsm", kdsm_vertices, _extent(kdsm_vertices)),
    ):
        prim = stage.OverridePrim(prim_path)
        prim.CreateAttribute("points", Sdf.ValueTypeNames.Point3fArray).Set(
            Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, np.float32)), t)
        prim.CreateAttribute("extent", Sdf.ValueTypeNames.Float3Array).Set(extent, t)
    layer.Save()
    del stage
    os.replace(tmp, path)
    return path


def write_clip_stage(path, frame_layers: list[tuple[int, str]], *, fps: float, meters_per_unit: float = 1.0) -> Path:
    """Writes the top-level stage: /World references the rest layer beside `path` (the
    defaults) and takes its animation from the frame layers as value clips.
    `frame_layers` lists (frame, path relative to the stage's directory), in frame order."""
    path = Path(path)
    frames = [f for f, _ in frame_layers]
    first = Sdf.Layer.FindOrOpen(str(path.parent / frame_layers[0][1]))
    manifest = Usd.ClipsAPI.GenerateClipManifestFromLayers([first], "/World")
    manifest_tmp = path.parent / f".{MANIFEST_LAYER}.{os.getpid()}.tmp.usda"
    manifest.Export(str(manifest_tmp))
    os.replace(manifest_tmp, path.parent / MANIFEST_LAYER)
    tmp, layer = _atomic_layer(path)
    stage = Usd.Stage.Open(layer)
    _set_stage_metadata(stage, fps, frames[0], frames[-1], meters_per_unit)
    world = stage.OverridePrim("/World")
    world.GetReferences().AddReference(f"./{REST_LAYER}")
    stage.SetDefaultPrim(world)
    clips = Usd.ClipsAPI(world)
    clips.SetClipAssetPaths([Sdf.AssetPath(f"./{p}") for _, p in frame_layers])
    clips.SetClipPrimPath("/World")
    clips.SetClipActive([(float(f), float(i)) for i, f in enumerate(frames)])
    clips.SetClipTimes([(float(f), float(f)) for f in frames])
    clips.SetClipManifestAssetPath(Sdf.AssetPath(f"./{MANIFEST_LAYER}"))
    layer.Save()
    del stage
    os.replace(tmp, path)
    return path


class WaterStageWriter:
    """Writes `/World/Water` (Mesh, its topology and points time-sampled per frame, since the
    surface changes topology) and, when given, `/World/Body` to `path` on `close()`."""

    def __init__(self, path, *, fps: float = 24.0):
        self.path = Path(path)
        self.fps = fps
        self.stage = Usd.Stage.CreateNew(str(self.path))
        self.frames: list[int] = []
        UsdGeom.Xform.Define(self.stage, "/World")
        self.water = UsdGeom.Mesh.Define(self.stage, "/World/Water")
        self.water.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        self.body = None

    def add_frame(self, frame: int, vertices, triangles, body_vertices=None, body_triangles=None) -> None:
        t = Usd.TimeCode(frame)
        v = np.asarray(vertices, np.float32).reshape(-1, 3)
        tri = np.asarray(triangles, np.int32).reshape(-1, 3)
        self.water.CreatePointsAttr().Set(Vt.Vec3fArray.FromNumpy(v), t)
        self.water.CreateFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)), t)
        self.water.CreateFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(tri.ravel()), t)
        self.water.CreateExtentAttr().Set(_extent(v) if len(v) else Vt.Vec3fArray([(0, 0, 0), (0, 0, 0)]), t)
        if body_vertices is not None:
            if self.body is None:
                self.body = UsdGeom.Mesh.Define(self.stage, "/World/Body")
                self.body.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
                bt = np.asarray(body_triangles, np.int32)
                self.body.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(bt), 3, np.int32)))
                self.body.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(bt.ravel()))
            bv = np.asarray(body_vertices, np.float32)
            self.body.CreatePointsAttr().Set(Vt.Vec3fArray.FromNumpy(bv), t)
            self.body.CreateExtentAttr().Set(_extent(bv), t)
        self.frames.append(frame)

    def close(self) -> Path:
        if self.frames:
            _set_stage_metadata(self.stage, self.fps, min(self.frames), max(self.frames), 1.0)
        self.stage.SetDefaultPrim(self.stage.GetPrimAtPath("/World"))
        self.stage.GetRootLayer().Save()
        return self.path
