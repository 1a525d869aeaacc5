"""meshio-based inputs: a static body from OBJ (or any surface format meshio reads) and a
user-supplied tet mesh for the KDSM (any volume format meshio reads: .vtk, .vtu, .msh, .mesh, ...).

A user tet mesh replaces the lattice construction: the KDSM gets its signed distance, skin
weights (closest body point, smoothed over the tets) and held vertices exactly as a built one,
and the groom is embedded by point location.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from kdsm import _core
from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.io.body_check import check_body_mesh, weld

log = logging.getLogger("kdsm")


def _read(path: Path):
    import meshio

    if not path.is_file():
        raise KdsmError(f"{path}: file not found")
    try:
        return meshio.read(str(path))
    except Exception as e:  # meshio raises ReadError, ValueError, KeyError, ... on bad files
        msg = str(e).strip().splitlines()[0][:160] if str(e).strip() else e.__class__.__name__
        raise KdsmError(f"{path.name}: cannot read the mesh ({msg})") from None


def read_mesh_body(path: str | Path, *, static: bool = False, fps: float = 24.0) -> Body:
    """A static Body (one still frame, a one-joint skeleton) from a surface mesh meshio reads
    (OBJ, PLY, STL, OFF, ...). Triangles, quads and polygons are fan-triangulated and
    coincident vertices welded. Without `static`, KdsmError: such a file has no animation."""
    from kdsm.io.usd_import import _static_body

    path = Path(path)
    m = _read(path)
    pts = np.asarray(m.points, np.float64)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise KdsmError(f"{path.name}: expected 3D points, found shape {pts.shape}")
    pts = pts[:, :3]
    tris = []
    for block in m.cells:
        data = np.asarray(block.data, np.int64)
        if block.type == "triangle":
            tris.append(data)
        elif block.type in ("quad", "polygon") or block.type.startswith("polygon"):
            k = data.shape[1]
            tris += [data[:, [0, i, i + 1]] for i in range(1, k - 1)]
        elif block.type in ("vertex", "line"):
            continue
        else:
            log.warning("%s: %s cells ignored", path.name, block.type)
    if not tris:
        raise KdsmError(f"{path.name}: no triangles or polygons in the file")
    if not np.isfinite(pts).all():
        raise KdsmError(f"{path.name}: a vertex has a non-finite coordinate (NaN or infinity)")
    welded, weld_map = weld(pts.astype(np.float32))
    t = np.concatenate(tris)
    if t.min() < 0 or t.max() >= len(pts):
        raise KdsmError(f"{path.name}: a face index is outside the {len(pts)} vertices")
    triangles, report = check_body_mesh(path.name, welded, weld_map[t])
    if not static:
        raise KdsmError(f"{path.name}: a {path.suffix or 'mesh'} file has no animation: the body is static "
                        f"(set body.static = true to run it as one still frame)")
    return _static_body(path.stem, welded, triangles, fps, {"source": str(path), "weld_map": weld_map,
                                                            "mesh_report": report})


def read_tet_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) float32 and tets (T,4) uint32 of a volume mesh meshio reads; negatively
    oriented tets are flipped, degenerate ones dropped (warnings), unused vertices kept."""
    path = Path(path)
    m = _read(path)
    pts = np.asarray(m.points, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.isfinite(pts).all():
        raise KdsmError(f"{path.name}: expected finite 3D points, found shape {pts.shape}")
    tets = [np.asarray(b.data, np.int64) for b in m.cells if b.type == "tetra"]
    if not tets:
        kinds = sorted({b.type for b in m.cells})
        raise KdsmError(f"{path.name}: expected tetra cells, found {', '.join(kinds) or 'no cells'}")
    t = np.concatenate(tets)
    if t.min() < 0 or t.max() >= len(pts):
        raise KdsmError(f"{path.name}: a tet index is outside the {len(pts)} points")
    a, b, c, d = (pts[t[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    scale = float(np.linalg.norm(pts.max(0) - pts.min(0))) ** 3
    degenerate = np.abs(vol) <= 1e-12 * scale
    if degenerate.any():
        log.warning("%s: dropped %d degenerate tets", path.name, int(degenerate.sum()))
        t, vol = t[~degenerate], vol[~degenerate]
    if len(t) == 0:
        raise KdsmError(f"{path.name}: every tet is degenerate")
    neg = vol < 0
    if neg.any():
        log.warning("%s: flipped %d negatively oriented tets", path.name, int(neg.sum()))
        t[neg] = t[neg][:, [0, 2, 1, 3]]
    return pts.astype(np.float32), np.ascontiguousarray(t, np.uint32)


def kdsm_from_tets(body: Body, groom: Groom | None, vertices: np.ndarray, tets: np.ndarray, *,
                   name: str = "tet mesh", hold_distance: float | None = None, smoothing_iterations: int = 4):
    """(Kdsm, Embedding) from a user tet mesh: vertices (V,3) float32 m, tets (T,4) uint32.

    phi is the body's signed distance at each vertex; skin weights come from the closest body
    point, smoothed over the tets; vertices with phi < hold_distance (default: half the mean
    tet edge) are held by inversion repair. Hair particles outside every tet are embedded with
    extrapolated weights and counted (Embedding.outside); a warning reports them.
    """
    from kdsm.tetmesh import Kdsm, embed, kdsm_skin_weights

    if body.skin_weights is None and body.point_cache is None:
        raise KdsmError(f"body '{body.name}': has no skin weights (a skeleton is needed to skin the KDSM)")
    v = np.ascontiguousarray(vertices, np.float32)
    t = np.ascontiguousarray(tets, np.uint32)
    edges = np.linalg.norm(v[t[:, [0, 0, 0, 1, 1, 2]]] - v[t[:, [1, 2, 3, 2, 3, 3]]], axis=2)
    h = float(edges.mean())
    phi = _core.signed_distance(body.rest_vertices, body.triangles, v)
    weights = kdsm_skin_weights(body, v, t, smoothing_iterations)
    hold = 0.5 * h if hold_distance is None else float(hold_distance)
    kdsm = Kdsm(vertices=v, tets=t, phi=phi, skin_weights=weights, fixed=phi < hold, cell_size=h,
                quality=_core.tet_quality(v, t))
    embedding = None
    if groom is not None:
        embedding = embed(kdsm, groom.points)
        if embedding.outside:
            log.warning("%s: %d of %d hair particles lie outside the tet mesh (extrapolated)", name,
                        embedding.outside, groom.particle_count)
    return kdsm, embedding
