"""KDSM skinning of a point-cached body (no skeleton, DESIGN §3.2): each KDSM vertex is bound to
the local frame of its closest rest body triangle and rebuilt from the deformed triangle.
The loops run in kdsm._core (triangle_frame_bind / triangle_frame_deform)."""
from __future__ import annotations

import numpy as np

from kdsm import _core
from kdsm.body import Body


def skin_by_triangle_frames(kdsm_vertices: np.ndarray, body: Body, frame: int) -> np.ndarray:
    """(V,3) float32: rest KDSM vertices (V,3) metres carried by the body's point cache to `frame`.
    The binding (closest rest triangle, barycentric anchor, offset in the triangle's frame) is
    recomputed from the rest pose, so a frame depends only on its own body positions."""
    rest = np.ascontiguousarray(body.rest_vertices, np.float32)
    tris = np.ascontiguousarray(body.triangles, np.uint32)
    points = np.ascontiguousarray(kdsm_vertices, np.float32)
    _, _, tri, bary = _core.closest_points(rest, tris, points)
    tri = tri.astype(np.uint32)
    offsets = _core.triangle_frame_bind(rest, tris, points, tri, bary)
    deformed = np.ascontiguousarray(body.point_cache[frame], np.float32)
    return _core.triangle_frame_deform(deformed, tris, tri, bary, offsets)
