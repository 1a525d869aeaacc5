"""Bear: a furry quadruped (about 1 m at the shoulder, 2.3 m nose to tail) trotting forward."""
from __future__ import annotations

import numpy as np

from kdsm.body import Body, Skeleton
from kdsm.fur import generate_fur
from kdsm.scenes.skeleton import bind_pose, forward_kinematics, rotation
from kdsm.scenes.solid import Solid

STRANDS = 540_078
PARTICLES = 20_885_989
FPS = 24.0
KDSM_CELL = 0.1  # BCC cube edge, m: a KDSM near the paper's 3,727 vertices / 16,170 tets
FRAMES = 48
GAIT_PERIOD = 1.0  # seconds per stride
SPEED = 0.9  # m/s forward (+z)
SPACING = 0.034  # marching-tetrahedra grid, metres: ~37k triangles
LEGS = {  # name: (x, z of the shoulder/hip, parent)
    "front_l": (0.19, 0.46, "chest"),
    "front_r": (-0.19, 0.46, "chest"),
    "back_l": (0.19, -0.46, "pelvis"),
    "back_r": (-0.19, -0.46, "pelvis"),
}
# Diagonal gait: each front leg moves with the opposite back leg.
LEG_PHASE = {"front_l": 0.0, "back_r": 0.0, "front_r": np.pi, "back_l": np.pi}


def _joints() -> tuple[list[str], np.ndarray, np.ndarray]:
    spec = [
        ("root", None, (0.0, 0.0, 0.0)),
        ("pelvis", "root", (0.0, 0.70, -0.40)),
        ("spine", "pelvis", (0.0, 0.72, 0.0)),
        ("chest", "spine", (0.0, 0.76, 0.40)),
        ("neck", "chest", (0.0, 0.80, 0.64)),
        ("head", "neck", (0.0, 0.88, 0.92)),
        ("tail_1", "pelvis", (0.0, 0.78, -0.76)),
        ("tail_2", "tail_1", (0.0, 0.74, -0.90)),
    ]
    for leg, (x, z, parent) in LEGS.items():
        back = z < 0
        spec += [
            (f"{leg}_upper", parent, (x, 0.66, z)),
            (f"{leg}_lower", f"{leg}_upper", (x, 0.36 if back else 0.34, z - 0.06 if back else z + 0.04)),
            (f"{leg}_paw", f"{leg}_lower", (x, 0.10, z - 0.02 if back else z + 0.02)),
        ]
    names = [n for n, _, _ in spec]
    parents = np.array([-1 if p is None else names.index(p) for _, p, _ in spec], dtype=np.int32)
    rest = np.array([pos for _, _, pos in spec], dtype=np.float64)
    return names, parents, rest


JOINTS, PARENTS, REST = _joints()


def solid() -> Solid:
    """Torso, head with snout and ears, four legs with paws, tail; facing +z."""
    s = Solid(blend=0.05)
    s.ellipsoid((0, 0.70, -0.38), (0.32, 0.30, 0.38), "pelvis")
    s.ellipsoid((0, 0.70, 0.0), (0.34, 0.32, 0.50), "spine")
    s.ellipsoid((0, 0.74, 0.40), (0.34, 0.33, 0.36), "chest")
    s.ellipsoid((0, 0.88, 0.32), (0.22, 0.15, 0.24), "chest")  # shoulder hump
    s.round_cone((0, 0.80, 0.62), (0, 0.86, 0.86), 0.22, 0.17, "neck")
    s.ellipsoid((0, 0.88, 0.98), (0.19, 0.18, 0.20), "head")
    s.round_cone((0, 0.84, 1.08), (0, 0.80, 1.24), 0.11, 0.07, "head")  # snout
    for x in (-0.12, 0.12):
        s.ellipsoid((x, 1.05, 0.94), (0.065, 0.065, 0.04), "head")  # ears
    s.round_cone((0, 0.78, -0.76), (0, 0.75, -0.88), 0.08, 0.06, "tail_1")
    s.ellipsoid((0, 0.73, -0.94), (0.06, 0.06, 0.07), "tail_2")
    for leg, (x, z, _) in LEGS.items():
        back = z < 0
        knee = (x, 0.36, z - 0.06) if back else (x, 0.34, z + 0.04)
        ankle = (x, 0.10, z - 0.02) if back else (x, 0.10, z + 0.02)
        s.round_cone((x, 0.66, z), knee, 0.15 if back else 0.13, 0.105, f"{leg}_upper")
        s.round_cone(knee, ankle, 0.10, 0.085, f"{leg}_lower")
        s.ellipsoid((x, 0.065, ankle[2] + 0.06), (0.095, 0.065, 0.13), f"{leg}_paw")
    return s


def animation(frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Walk cycle: (rotations (F,J,3,3), local translations (F,J,3)) for forward_kinematics."""
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * t / GAIT_PERIOD
    j = {n: i for i, n in enumerate(JOINTS)}
    rot = np.tile(np.eye(3), (frames, len(JOINTS), 1, 1))
    trans = np.zeros((frames, len(JOINTS), 3))
    trans[:, j["root"], 2] = SPEED * t
    # Two bobs per stride (one per footfall pair) and a slight roll of the spine.
    trans[:, j["pelvis"], 1] = 0.02 * np.cos(2 * phase)
    rot[:, j["spine"]] = rotation("z", 0.03 * np.sin(phase))
    rot[:, j["head"]] = rotation("y", 0.12 * np.sin(phase)) @ rotation("x", 0.05 * np.cos(2 * phase))
    rot[:, j["tail_1"]] = rotation("y", 0.35 * np.sin(phase))
    rot[:, j["tail_2"]] = rotation("y", 0.45 * np.sin(phase - 0.8))
    for leg, offset in LEG_PHASE.items():
        p = phase + offset
        swing = 0.32 * np.sin(p)
        # The knee folds while the leg swings forward (lifted), straight in stance.
        fold = 0.45 * np.maximum(0.0, np.cos(p))
        knee = fold if leg.startswith("front") else -fold
        rot[:, j[f"{leg}_upper"]] = rotation("x", -swing)
        rot[:, j[f"{leg}_lower"]] = rotation("x", knee)
        rot[:, j[f"{leg}_paw"]] = rotation("x", swing - knee)  # keeps the paw roughly level
    return rot, trans


def build(scale: float = 1.0, seed: int = 0, frames: int = FRAMES, motion=animation):
    """Body and full-body fur; round(540078 * scale) strands, round(20885989 * scale) particles.
    `motion(frames)` gives the animation as (rotations (F,J,3,3), local translations (F,J,3))."""
    from kdsm.scenes import SceneSpec

    s = solid()
    vertices, triangles = s.mesh(SPACING)
    weights = s.skin_weights(vertices, JOINTS, falloff=0.04)
    skeleton = Skeleton(names=list(JOINTS), parents=PARENTS.copy(), bind_world=bind_pose(PARENTS, REST))
    rot, trans = motion(frames)
    body = Body(
        rest_vertices=vertices, triangles=triangles, skeleton=skeleton, skin_weights=weights,
        joint_world=forward_kinematics(PARENTS, REST, rot, trans), fps=FPS, name="bear",
        extras=s.extras(),
    )
    groom = generate_fur(
        body, max(1, round(STRANDS * scale)), max(2, round(PARTICLES * scale)),
        length=0.08, length_jitter=0.25, bend=0.5, comb=(0.0, -0.6, -1.0),
        curl=0.004, curl_turns=1.5, noise=0.003, root_width=1.2e-3, seed=seed,
    )
    return SceneSpec(
        name="bear", body=body, groom=groom, frames=frames, kdsm_cell_size=KDSM_CELL,
        description="Quadruped (1 m shoulder, 2.3 m long) trotting forward; 8 cm fur over the whole body.",
    )
