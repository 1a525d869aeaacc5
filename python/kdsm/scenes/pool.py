"""pool: a ball drops into a tank of water, then the walking bear wades through it. The scene
is the scene file `files/pool.toml` (the tank, the keyed ball, the bear without its fur as a
moving solid); this module holds the bear's motion there."""
from __future__ import annotations

import numpy as np

from kdsm.scenes import bear

#: Frames the bear stands at its first pose before it trots (1 s: the ball's fall).
WAIT = 24


def stand_trot(frames: int):
    """The bear standing at the trot's first pose for WAIT frames, then trotting
    (kdsm.scenes.bear.animation): (rotations (F,J,3,3), local translations (F,J,3))."""
    rot, trans = bear.animation(max(frames - WAIT, 1))
    pad = min(WAIT, frames)
    rot = np.concatenate([np.repeat(rot[:1], pad, axis=0), rot])[:frames]
    trans = np.concatenate([np.repeat(trans[:1], pad, axis=0), trans])[:frames]
    return rot, trans
