"""Carpet: a flat pad 0.5 m square covered in upright hair 5 cm long (2,145 strands / 113,693
particles at scale 1), the built-in body `carpet`. It does not move: the scenes `carpet` and
`carpet-adaptive` (files/carpet.toml, files/carpet-adaptive.toml) brush it with a rod, a
[[colliders]] capsule, on its box KDSM."""
from __future__ import annotations

import numpy as np

from kdsm.body import Body, Skeleton
from kdsm.fur import generate_fur, region_density
from kdsm.scenes.skeleton import bind_pose, forward_kinematics
from kdsm.scenes.solid import Solid

STRANDS = 2_145
PARTICLES = 113_693
FPS = 24.0
FRAMES = 48
HAIR = 0.05        # hair length, m
HALF = 0.25        # half extent of the furred square, m


def build(scale: float = 1.0, seed: int = 0, frames: int = FRAMES):
    """The carpet body (one joint, still) and its fur; round(2145 * scale) strands,
    round(113693 * scale) particles."""
    from kdsm.scenes import SceneSpec

    s = Solid(blend=0.005)
    s.ellipsoid((0.0, -0.012, 0.0), (HALF * 1.15, 0.012, HALF * 1.15), "root")
    vertices, triangles = s.mesh(0.02)
    weights = np.ones((len(vertices), 1), np.float32)
    parents = np.array([-1], np.int32)
    rest = np.zeros((1, 3))
    skeleton = Skeleton(names=["root"], parents=parents, bind_world=bind_pose(parents, rest))
    rot = np.tile(np.eye(3), (frames, 1, 1, 1))
    body = Body(rest_vertices=vertices, triangles=triangles, skeleton=skeleton, skin_weights=weights,
                joint_world=forward_kinematics(parents, rest, rot), fps=FPS, name="carpet", extras=s.extras())
    # The top face inside the square (the pad's rim stays bare).
    density = region_density(vertices, (-HALF, -0.002, -HALF), (HALF, np.inf, HALF), (0.0, 0.0, 0.0))
    groom = generate_fur(body, max(1, round(STRANDS * scale)), max(2, round(PARTICLES * scale)), length=HAIR,
                         length_jitter=0.05, density=density, bend=0.05, comb=(0.0, 1.0, 0.0), noise=0.0005,
                         root_width=3e-4, seed=seed)
    return SceneSpec(name="carpet", body=body, groom=groom, frames=frames,
                     description="A flat pad of upright hair.")
