"""Forward kinematics of small procedural skeletons (a few dozen joints, numpy per joint)."""
from __future__ import annotations

import numpy as np


def rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a world axis 'x', 'y' or 'z'.

    angle  (...,) radians  ->  (..., 3, 3) float64, right-handed
    """
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    rows = {
        "x": [[o, z, z], [z, c, -s], [z, s, c]],
        "y": [[c, z, s], [z, o, z], [-s, z, c]],
        "z": [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def bind_pose(parents: np.ndarray, rest_positions: np.ndarray) -> np.ndarray:
    """Rest joint transforms: joints at `rest_positions` (J,3) metres with world-aligned axes.

    Returns (J,4,4) float64 joint-to-world matrices.
    """
    bind = np.tile(np.eye(4), (len(parents), 1, 1))
    bind[:, :3, 3] = rest_positions
    return bind


def forward_kinematics(
    parents: np.ndarray,
    rest_positions: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray | None = None,
) -> np.ndarray:
    """Joint-to-world transforms of an animation.

    parents         (J,) parent index, -1 for roots, parents before children
    rest_positions  (J,3) metres, joint positions in the rest pose (world-aligned axes)
    rotations       (F,J,3,3) local rotation of each joint about its own origin
    translations    (F,J,3) metres, extra local translation added to the rest offset (or None)
    Returns (F,J,4,4) float64; with identity rotations and no translation it equals the bind
    pose of `bind_pose` at every frame.
    """
    parents = np.asarray(parents)
    rest = np.asarray(rest_positions, dtype=np.float64)
    f_count, j_count = rotations.shape[:2]
    offsets = rest.copy()
    has_parent = parents >= 0
    offsets[has_parent] -= rest[parents[has_parent]]
    local = np.tile(np.eye(4), (f_count, j_count, 1, 1))
    local[..., :3, :3] = rotations
    local[..., :3, 3] = offsets[None]
    if translations is not None:
        local[..., :3, 3] += translations
    world = np.empty_like(local)
    for j in range(j_count):
        p = parents[j]
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return world
