"""The box KDSM (`[kdsm] box = true`): one box of 8 vertices / 5 tets around the body and its
hair, the paper's KDSM for flat pieces such as its carpet (docs/design.md §3.1), instead of
the lattice."""
from __future__ import annotations

import numpy as np

#: A cube split into five tets (corner i at (i&1, i>>1&1, i>>2&1)).
BOX_TETS = np.array([[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]], np.uint32)
#: Padding of the box on every side, as a fraction of its largest extent.
PAD = 0.05


def box_kdsm(body, groom, cell_size=None):
    """(Kdsm, Embedding): the axis-aligned box around the rest body and `groom` (or the body
    alone when None), padded by PAD of its largest extent, split into 5 positively oriented
    tets; `cell_size` is not used (the box has one cell)."""
    from kdsm.io.meshes import kdsm_from_tets

    pts = body.rest_vertices if groom is None else np.concatenate([body.rest_vertices, groom.points])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = PAD * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    corners = np.array([[(hi if (i >> k) & 1 else lo)[k] for k in range(3)] for i in range(8)], np.float32)
    tets = BOX_TETS.copy()
    a, b, c, d = (corners[tets[:, k]].astype(np.float64) for k in range(4))
    flip = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) < 0
    tets[flip, 2], tets[flip, 3] = BOX_TETS[flip, 3], BOX_TETS[flip, 2]
    return kdsm_from_tets(body, groom, corners, tets, name="box KDSM")
