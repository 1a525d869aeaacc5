"""Carpet: a flat pad covered in upright hair (2,145 strands / 113,693 particles) with a rod
brushing through it. `carpet` simulates every hair; `carpet-adaptive` at most 150 at once,
the rest kinematic or returning analytically to their targets."""
from __future__ import annotations

import numpy as np

from kdsm.body import Body, Skeleton
from kdsm.fur import generate_fur
from kdsm.scenes.skeleton import bind_pose, forward_kinematics
from kdsm.scenes.solid import Solid

STRANDS = 2_145
PARTICLES = 113_693
FPS = 24.0
FRAMES = 48
HAIR = 0.05        # hair length, m
HALF = 0.25        # pad half extent, m
ROD_RADIUS = 0.008
MAX_ACTIVE = 150


def rod(frame: int, frames: int = FRAMES):
    """The brushing rod at `frame`: a capsule along x at 60% of the hair height sweeping
    across the carpet in z over the animation. Returns (a, b, radius)."""
    z = -HALF - 0.05 + (2 * HALF + 0.1) * np.clip(frame / max(frames - 1, 1), 0.0, 1.0)
    y = 0.6 * HAIR
    return (np.array([-0.08, y, z]), np.array([0.08, y, z]), ROD_RADIUS)


# A cube split into five tets (corner i at (i&1, i>>1&1, i>>2&1)): the paper's carpet KDSM.
BOX_TETS = np.array([[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]], np.uint32)


def box_kdsm(body, groom, cell_size=None):
    """The carpet's KDSM: one box of 8 vertices / 5 tets around the pad and its hair."""
    from kdsm.io.meshes import kdsm_from_tets

    pts = np.concatenate([body.rest_vertices, groom.points])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    corners = np.array([[(hi if (i >> k) & 1 else lo)[k] for k in range(3)] for i in range(8)], np.float32)
    tets = BOX_TETS.copy()
    a, b, c, d = (corners[tets[:, k]].astype(np.float64) for k in range(4))
    flip = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) < 0
    tets[flip, 2], tets[flip, 3] = BOX_TETS[flip, 3], BOX_TETS[flip, 2]
    return kdsm_from_tets(body, groom, corners, tets, name="carpet box")


def build(scale: float = 1.0, seed: int = 0, frames: int = FRAMES, adaptive: bool = False):
    """The carpet body and groom; round(2145 * scale) strands, round(113693 * scale) particles."""
    from kdsm.scenes import SceneSpec

    s = Solid(blend=0.005)
    s.ellipsoid((0.0, -0.012, 0.0), (HALF * 1.15, 0.012, HALF * 1.15), "root")
    vertices, triangles = s.mesh(0.02)
    weights = np.ones((len(vertices), 1), np.float32)
    parents = np.array([-1], np.int32)
    rest = np.zeros((1, 3))
    skeleton = Skeleton(names=["root"], parents=parents, bind_world=bind_pose(parents, rest))
    rot = np.tile(np.eye(3), (frames, 1, 1, 1))
    dyn = {"mode": "strands", "mass": 2e-6, "capsule": (lambda f: rod(f, frames)),
           "max_active": max(1, round(MAX_ACTIVE * scale)) if adaptive else None,
           "contact_margin": 0.006, "deviation": 3e-4, "settle_time": 0.1, "return_time": 0.3}
    extras = s.extras()
    extras["dynamics"] = dyn
    body = Body(rest_vertices=vertices, triangles=triangles, skeleton=skeleton, skin_weights=weights,
                joint_world=forward_kinematics(parents, rest, rot), fps=FPS, name="carpet", extras=extras)
    x, y, z = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    density = ((y > -0.002) & (np.abs(x) < HALF) & (np.abs(z) < HALF)).astype(np.float32)
    groom = generate_fur(body, max(1, round(STRANDS * scale)), max(2, round(PARTICLES * scale)), length=HAIR,
                         length_jitter=0.05, density=density, bend=0.05, comb=(0.0, 1.0, 0.0), noise=0.0005,
                         root_width=3e-4, seed=seed)
    name = "carpet-adaptive" if adaptive else "carpet"
    return SceneSpec(name=name, body=body, groom=groom, frames=frames, kdsm_cell_size=0.1, build_kdsm=box_kdsm,
                     description="A carpet of upright hair brushed by a rod (dynamic, sequential in time).")


def build_adaptive(scale: float = 1.0, seed: int = 0, frames: int = FRAMES):
    """`carpet` with at most 150 (x scale) hairs simulated at any time."""
    return build(scale, seed, frames, adaptive=True)
