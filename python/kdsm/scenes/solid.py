"""Procedural bodies: smooth unions of primitives meshed by marching tetrahedra, skinned by
proximity to the primitives. The numerics run in kdsm._core."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kdsm import _core

ELLIPSOID, CAPSULE, ROUND_CONE = 0, 1, 2


@dataclass
class Solid:
    """A smooth union of primitives, each bound to a bone.

    kinds   list of K primitive kinds (ELLIPSOID, CAPSULE, ROUND_CONE)
    params  list of K rows of 8 floats, metres (see kdsm._core.implicit_sample_grid)
    bones   list of K joint names
    blend   smooth-min radius, metres
    """

    blend: float
    kinds: list[int] = field(default_factory=list)
    params: list[list[float]] = field(default_factory=list)
    bones: list[str] = field(default_factory=list)

    def ellipsoid(self, center, radii, bone: str) -> None:
        self._add(ELLIPSOID, [*center, *radii, 0.0, 0.0], bone)

    def capsule(self, a, b, radius: float, bone: str) -> None:
        self._add(CAPSULE, [*a, *b, radius, 0.0], bone)

    def round_cone(self, a, b, ra: float, rb: float, bone: str) -> None:
        self._add(ROUND_CONE, [*a, *b, ra, rb], bone)

    def _add(self, kind: int, row: list[float], bone: str) -> None:
        self.kinds.append(kind)
        self.params.append([float(x) for x in row])
        self.bones.append(bone)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(kinds (K,) uint32, params (K,8) float32) for the _core implicit functions."""
        return np.asarray(self.kinds, dtype=np.uint32), np.asarray(self.params, dtype=np.float32)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Smooth-union signed distance (N,) float32 at points (N,3), metres, negative inside."""
        kinds, params = self.arrays()
        pts = np.ascontiguousarray(points, dtype=np.float32)
        return _core.implicit_distance(kinds, params, float(self.blend), pts)

    def mesh(self, spacing: float) -> tuple[np.ndarray, np.ndarray]:
        """Closed surface by marching tetrahedra on a grid of `spacing` metres padded past the
        primitives' bounds. Returns (vertices (N,3) float32, triangles (M,3) uint32)."""
        kinds, params = self.arrays()
        lo, hi = self._bounds()
        pad = 2.0 * spacing + self.blend
        origin = lo - pad
        dims = np.ceil((hi - lo + 2.0 * pad) / spacing).astype(int) + 1
        values = _core.implicit_sample_grid(
            kinds, params, float(self.blend), tuple(map(float, origin)), float(spacing), tuple(map(int, dims))
        )
        vertices, triangles = _core.marching_tetrahedra(values, tuple(map(float, origin)), float(spacing))
        return vertices, triangles

    def skin_weights(self, vertices: np.ndarray, joint_names: list[str], falloff: float) -> np.ndarray:
        """Smooth LBS weights (N,J) float32 from proximity to each bone's primitives (rows sum
        to 1, at most 4 influences)."""
        kinds, params = self.arrays()
        bone_index = np.asarray([joint_names.index(b) for b in self.bones], dtype=np.uint32)
        return _core.implicit_proximity_weights(
            kinds, params, np.ascontiguousarray(vertices, dtype=np.float32), bone_index,
            len(joint_names), float(falloff), 4,
        )

    def extras(self) -> dict:
        """Description stored in Body.extras so tests and tools can re-evaluate the solid."""
        kinds, params = self.arrays()
        return {"solid_kinds": kinds, "solid_params": params, "solid_blend": float(self.blend),
                "solid_bones": list(self.bones)}

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for kind, p in zip(self.kinds, self.params):
            p = np.asarray(p)
            if kind == ELLIPSOID:
                pts, r = [p[:3]], p[3:6]
            else:
                pts, r = [p[:3], p[3:6]], np.full(3, max(p[6], p[7]))
            for c in pts:
                lo = np.minimum(lo, c - r)
                hi = np.maximum(hi, c + r)
        return lo, hi
