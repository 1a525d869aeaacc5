"""bear-water: the bear walks out of water up a bank. The scene is the scene file
`files/bear-water.toml` over the built-in bear; this module holds its motion, `walk-out`,
which carries the trot along that file's bank (its `[[water.solids]]` ground)."""
from __future__ import annotations

import numpy as np

from kdsm.scenes import bear
from kdsm.scenes.skeleton import rotation


def bank():
    """The ground of files/bear-water.toml (a kdsm.water_solids.Ground): where the paws step."""
    from kdsm.scenes import scene_file
    from kdsm.water_solids import Ground

    ground, = (s for s in scene_file("bear-water").water["solids"] if s["kind"] == "ground")
    return Ground(tuple(map(tuple, ground["profile"])))


def walk_out(frames: int):
    """The bear's trot (kdsm.scenes.bear.animation) carried along the bank: the root at the
    mean ground height under the front and back paws (0.46 m ahead and behind), pitched to
    the slope between them, so all four paws stay on the ground."""
    rot, trans = bear.animation(frames)
    z = bear.SPEED * np.arange(frames) / bear.FPS
    ground = bank().height
    front, back = ground(z + 0.46), ground(z - 0.46)
    root = bear.JOINTS.index("root")
    trans[:, root, 1] += 0.5 * (front + back)
    rot[:, root] = rotation("x", -np.arctan2(front - back, 0.92)) @ rot[:, root]
    return rot, trans
