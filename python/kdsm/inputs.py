"""A scene file's [body], [groom], [groom.generate] and [kdsm] turned into a Body, a Groom and
the options of a run (see docs/scene-files.md)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.scene import SceneFile

BODY_FORMATS = {".glb": "gltf", ".gltf": "gltf", ".usd": "usd", ".usda": "usd", ".usdc": "usd", ".usdz": "usd"}
GROOM_FORMATS = (".usd", ".usda", ".usdc", ".usdz")


@dataclass
class Inputs:
    """What a scene file asks to run: name, body, groom, the KDSM cell size (None: default) and
    a KDSM builder replacing the lattice (a user tet mesh), or None."""

    name: str
    body: Body
    groom: Groom
    kdsm_cell_size: float | None = None
    build_kdsm: Callable | None = None


def scale_body(body: Body, scale: float) -> Body:
    """A copy of `body` with every length multiplied by `scale` (vertices, point cache, joint
    translations); joint frames stay rigid, so skinning is unchanged up to the scale."""
    if scale == 1.0:
        return body
    c = np.diag([scale, scale, scale, 1.0])
    ci = np.diag([1 / scale, 1 / scale, 1 / scale, 1.0])
    skeleton = body.skeleton
    if skeleton is not None:
        skeleton = dataclasses.replace(skeleton, bind_world=c @ skeleton.bind_world @ ci)
    return dataclasses.replace(
        body, rest_vertices=(body.rest_vertices * np.float32(scale)).astype(np.float32), skeleton=skeleton,
        joint_world=None if body.joint_world is None else c @ body.joint_world @ ci,
        point_cache=None if body.point_cache is None else (body.point_cache * np.float32(scale)).astype(np.float32))


def load_body(sf: SceneFile) -> Body:
    """The [body] of a scene file as a Body (glTF, USD, or a static mesh meshio reads)."""
    b = sf.body
    path = b["file"]
    kind = BODY_FORMATS.get(path.suffix.lower(), "mesh")
    fps = float(b.get("fps", 24.0))
    static = bool(b.get("static", False))
    t0, t1 = b.get("time_start"), b.get("time_end")
    if kind == "gltf":
        from kdsm.io.gltf import read_gltf

        if "prim" in b:
            raise KdsmError(f"{sf.path}: body.prim: only for USD files, found a {path.suffix} file")
        body = read_gltf(path, animation=b.get("animation"), fps=fps, time_start=t0, time_end=t1, static=static)
    elif kind == "usd":
        from kdsm.io.usd_import import read_usd_body

        if "animation" in b:
            raise KdsmError(f"{sf.path}: body.animation: a USD stage has one animation; use body.prim or the time "
                            f"range instead")
        body = read_usd_body(path, prim=b.get("prim"), fps=fps, time_start=t0, time_end=t1, static=static)
    else:
        from kdsm.io.meshes import read_mesh_body

        for key in ("animation", "prim", "time_start", "time_end"):
            if key in b:
                raise KdsmError(f"{sf.path}: body.{key}: not used for a {path.suffix} file (a static mesh)")
        body = read_mesh_body(path, static=static, fps=fps)
    return scale_body(body, float(b.get("scale", 1.0)))


def load_groom(sf: SceneFile, body: Body) -> Groom:
    """The [groom] of a scene file: a BasisCurves file bound to the body, or generated fur (on
    a built-in body, its counts multiplied by scene.scale as the body's own fur is)."""
    if sf.generate is not None:
        from kdsm.fur import generate_fur, region_density

        gen = dict(sf.generate)
        strands = gen.pop("strands")
        particles = gen.pop("particles", 10 * strands)
        if sf.body_builtin is not None:
            strands = max(1, round(strands * sf.scale))
            particles = max(2 * strands, round(particles * sf.scale))
        gen.setdefault("seed", sf.seed)
        region = gen.pop("region", None)
        if region is not None:
            gen["density"] = region_density(body.rest_vertices, region["min"], region["max"], region["falloff"])
            if not gen["density"].any():
                raise KdsmError(f"{sf.path}: groom.generate.region: expected a box that holds some of the body's "
                                f"vertices (the body spans {body.rest_vertices.min(axis=0).tolist()} .. "
                                f"{body.rest_vertices.max(axis=0).tolist()} m), found none inside")
        if "comb" in gen:
            comb = np.asarray(gen["comb"], float)
            if not np.isfinite(comb).all() or np.linalg.norm(comb) == 0:
                raise KdsmError(f"{sf.path}: groom.generate.comb: expected a non-zero direction, found {gen['comb']}")
            gen["comb"] = tuple(comb.tolist())
        return generate_fur(body, strands, particles, **gen)
    g = sf.groom
    path = g["file"]
    if path.suffix.lower() not in GROOM_FORMATS:
        raise KdsmError(f"{sf.path}: groom.file: expected a USD file with BasisCurves "
                        f"({', '.join(GROOM_FORMATS)}), found {path.name}")
    from kdsm.io.groom_bind import bind_groom
    from kdsm.io.usd_import import read_usd_curves

    attributes: dict = {}
    points, offsets, widths = read_usd_curves(path, prim=g.get("prim"), time=g.get("time"), primvars=attributes)
    scale = float((sf.body or {}).get("scale", 1.0))  # the body file's units (a built-in body is in metres)
    points = points * scale
    widths = None if widths is None else widths * scale
    return bind_groom(path.name, body, points, offsets, widths, max_root_distance=g.get("max_root_distance"),
                      attributes=attributes)


def load_inputs(sf: SceneFile) -> Inputs:
    """Body, groom and KDSM choice of a scene file that has a [body] (not a built-in scene)."""
    if sf.body is None:
        raise KdsmError(f"{sf.path}: body: the scene file has no [body]")
    body = load_body(sf)
    if sf.cell_size is not None:
        extent = body.rest_vertices.max(axis=0) - body.rest_vertices.min(axis=0)
        cells = float(np.prod(np.maximum(extent / sf.cell_size, 1.0) + 4))
        if cells > 5e7:
            raise KdsmError(f"{sf.path}: kdsm.cell_size: {sf.cell_size:g} m makes about {cells:.2g} lattice cubes for a "
                            f"body {body.size():.3g} m across; expected a cell size of at least "
                            f"{body.size() / 300:.3g} m")
    groom = load_groom(sf, body) if (sf.groom is not None or sf.generate is not None) else None
    return Inputs(name=sf.name or sf.path.stem, body=body, groom=groom, kdsm_cell_size=sf.cell_size,
                  build_kdsm=kdsm_builder(sf))


def kdsm_builder(sf: SceneFile) -> Callable | None:
    """The KDSM builder [kdsm] asks for instead of the lattice, f(body, groom, cell_size=) ->
    (Kdsm, Embedding): a user tet mesh (in the body file's units), the box
    (kdsm.box_kdsm), or None for the lattice."""
    if sf.kdsm_box:
        from kdsm.box_kdsm import box_kdsm

        return box_kdsm
    if sf.tet_mesh is None:
        return None
    from kdsm.io.meshes import kdsm_from_tets, read_tet_mesh

    vertices, tets = read_tet_mesh(sf.tet_mesh)
    vertices = (vertices * np.float32((sf.body or {}).get("scale", 1.0))).astype(np.float32)
    name = sf.tet_mesh.name

    def from_tet_mesh(body, groom, cell_size=None):
        return kdsm_from_tets(body, groom, vertices, tets, name=name)

    return from_tet_mesh
