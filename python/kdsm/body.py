"""The animated character: a rest triangle mesh, a skeleton with LBS weights, an animation."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Skeleton:
    """Joints of a skeleton in the rest (bind) pose.

    names       J names
    parents     (J,) int32, index of the parent joint, -1 for a root; parents come first
    bind_world  (J,4,4) float64, joint-to-world transform in the rest pose (column vectors:
                world = M @ [x, y, z, 1])
    """

    names: list[str]
    parents: np.ndarray
    bind_world: np.ndarray

    @property
    def joint_count(self) -> int:
        return len(self.names)


@dataclass
class Body:
    """A welded, closed triangle mesh with its animation.

    rest_vertices  (N,3) float32, metres, rest pose
    triangles      (M,3) uint32, counter-clockwise seen from outside (normals point out)
    skeleton       Skeleton or None for a point-cached body
    skin_weights   (N,J) float32, rows sum to 1 (None without a skeleton)
    joint_world    (F,J,4,4) float64, joint-to-world transforms per frame
    point_cache    (F,N,3) float32, per-frame vertex positions when there is no skeleton
    fps            frames per second of the animation
    """

    rest_vertices: np.ndarray
    triangles: np.ndarray
    skeleton: Skeleton | None = None
    skin_weights: np.ndarray | None = None
    joint_world: np.ndarray | None = None
    point_cache: np.ndarray | None = None
    fps: float = 24.0
    name: str = "body"
    extras: dict = field(default_factory=dict)

    @property
    def frame_count(self) -> int:
        if self.joint_world is not None:
            return int(self.joint_world.shape[0])
        if self.point_cache is not None:
            return int(self.point_cache.shape[0])
        return 1

    def size(self) -> float:
        """Length of the rest-pose bounding-box diagonal, metres: the scale every default follows."""
        lo = self.rest_vertices.min(axis=0)
        hi = self.rest_vertices.max(axis=0)
        return float(np.linalg.norm(hi - lo))

    def skinning_matrices(self, frame: int) -> np.ndarray:
        """(J,4,4) float64: joint_world[frame] @ inverse(bind_world), the LBS matrices of a frame."""
        if self.skeleton is None or self.joint_world is None:
            raise ValueError(f"body '{self.name}' has no skeleton animation")
        return self.joint_world[frame] @ np.linalg.inv(self.skeleton.bind_world)
