"""Mohawk: a head on a neck (about 0.32 m tall) with a strip of standing hair over the top."""
from __future__ import annotations

import numpy as np

from kdsm.body import Body, Skeleton
from kdsm.fur import generate_fur, region_density
from kdsm.scenes.skeleton import bind_pose, forward_kinematics, rotation
from kdsm.scenes.solid import Solid

STRANDS = 1_263
PARTICLES = 15_784
FPS = 24.0
KDSM_CELL = 0.09  # BCC cube edge, m: a KDSM near the paper's 262 vertices / 895 tets
FRAMES = 48
JOINTS = ["root", "neck", "head"]
PARENTS = np.array([-1, 0, 1], dtype=np.int32)
REST = np.array([[0.0, 0.0, 0.0], [0.0, 0.06, 0.0], [0.0, 0.14, 0.0]])
SPACING = 0.012  # marching-tetrahedra grid, metres: ~9.7k triangles


def solid() -> Solid:
    """The head and neck; the face looks toward +z."""
    s = Solid(blend=0.015)
    s.round_cone((0, 0.0, -0.005), (0, 0.06, 0.0), 0.056, 0.052, "root")
    s.round_cone((0, 0.06, 0.0), (0, 0.13, 0.005), 0.052, 0.05, "neck")
    s.ellipsoid((0, 0.19, 0.005), (0.078, 0.095, 0.098), "head")
    s.ellipsoid((0, 0.135, 0.04), (0.06, 0.045, 0.06), "head")
    s.ellipsoid((0, 0.175, 0.1), (0.014, 0.024, 0.022), "head")
    for x in (-0.077, 0.077):
        s.ellipsoid((x, 0.18, 0.0), (0.012, 0.028, 0.018), "head")
    return s


def animation(frames: int) -> np.ndarray:
    """(F,J,3,3) local rotations: one left-right head turn and two nods over 2 s."""
    t = np.arange(frames) / FPS
    yaw = 0.6 * np.sin(2 * np.pi * t / 2.0)
    pitch = 0.25 * np.sin(2 * np.pi * t / 1.0)
    rot = np.tile(np.eye(3), (frames, len(JOINTS), 1, 1))
    # The neck takes 40% of the motion and the head the rest, so the neck bends smoothly.
    for j, share in ((1, 0.4), (2, 0.6)):
        rot[:, j] = rotation("y", share * yaw) @ rotation("x", share * pitch)
    return rot


def build(scale: float = 1.0, seed: int = 0, frames: int = FRAMES):
    """Body and mohawk groom; round(1263 * scale) strands, round(15784 * scale) particles."""
    from kdsm.scenes import SceneSpec

    s = solid()
    vertices, triangles = s.mesh(SPACING)
    weights = s.skin_weights(vertices, JOINTS, falloff=0.012)
    skeleton = Skeleton(names=list(JOINTS), parents=PARENTS.copy(), bind_world=bind_pose(PARENTS, REST))
    body = Body(
        rest_vertices=vertices, triangles=triangles, skeleton=skeleton, skin_weights=weights,
        joint_world=forward_kinematics(PARENTS, REST, animation(frames)), fps=FPS, name="mohawk",
        extras=s.extras(),
    )
    # A strip about 4 cm wide along the midline, from the brow to the back of the crown.
    density = region_density(vertices, (-0.026, 0.2, -np.inf), (0.026, np.inf, 0.085), (0.01, 0.02, 0.02))
    groom = generate_fur(
        body, max(1, round(STRANDS * scale)), max(2, round(PARTICLES * scale)),
        length=0.1, length_jitter=0.15, density=density, bend=0.12, comb=(0.0, 1.0, -0.3),
        noise=0.002, root_width=4e-4, seed=seed,
    )
    return SceneSpec(
        name="mohawk", body=body, groom=groom, frames=frames, kdsm_cell_size=KDSM_CELL,
        description="Head and neck (0.32 m) turning and nodding; a standing 10 cm mohawk strip.",
    )
