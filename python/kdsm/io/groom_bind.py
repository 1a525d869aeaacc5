"""An imported groom as a kdsm Groom: checked, repaired, and its roots bound to the body.

Input strands are CSR arrays (points (P,3) metres, strand_offsets (S+1,)). Checks and
documented repairs (each a warning in the log):
- an empty groom, non-finite points: KdsmError;
- strands of one point: dropped;
- zero-length segments (a point repeating the previous one): the repeated point dropped;
- roots within `max_root_distance` of the body: bound to the closest body triangle and the
  root point snapped onto the surface; roots farther: KdsmError naming the worst strand.
"""
from __future__ import annotations

import logging

import numpy as np

from kdsm import _core
from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom

log = logging.getLogger("kdsm")


def bind_groom(name: str, body: Body, points: np.ndarray, strand_offsets: np.ndarray,
               widths: np.ndarray | None = None, *, max_root_distance: float | None = None,
               attributes: dict | None = None) -> Groom:
    """Builds a Groom from rest-pose strands and binds each root to its closest body triangle.

    name               file name for messages
    points             (P,3) metres, root first in each strand
    strand_offsets     (S+1,) CSR offsets
    widths             (P,) metres, or None for 5e-4 x body size tapering to 15% at the tip
    max_root_distance  metres (default 1e-2 x body size): roots farther from the body fail
    attributes         per-particle arrays (P,...) kept through the repairs
    """
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    off = np.asarray(strand_offsets, np.int64).reshape(-1)
    if len(off) < 2 or len(pts) == 0:
        raise KdsmError(f"{name}: the groom is empty (no strands)")
    if off[0] != 0 or off[-1] != len(pts) or (np.diff(off) < 0).any():
        raise KdsmError(f"{name}: strand offsets do not describe the {len(pts)} points")
    if not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise KdsmError(f"{name}: point {bad} has a non-finite coordinate (NaN or infinity)")
    size = body.size()
    attributes = {k: np.asarray(v) for k, v in (attributes or {}).items()}
    if widths is not None:
        widths = np.asarray(widths, np.float32).reshape(-1)
        if len(widths) != len(pts) or not np.isfinite(widths).all() or (widths < 0).any():
            raise KdsmError(f"{name}: widths: expected {len(pts)} non-negative finite values")
    strand_of = np.repeat(np.arange(len(off) - 1), np.diff(off))
    is_root = np.zeros(len(pts), bool)
    is_root[off[:-1][np.diff(off) > 0]] = True
    # Zero-length segments: drop a point equal (within 1e-9 x size) to the previous one of its strand.
    seg = np.zeros(len(pts))
    seg[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    repeat = ~is_root & (seg <= 1e-9 * size)
    if repeat.any():
        log.warning("%s: dropped %d repeated points (zero-length segments)", name, int(repeat.sum()))
    keep = ~repeat
    counts = np.bincount(strand_of[keep], minlength=len(off) - 1)
    short = counts < 2
    if short.any():
        log.warning("%s: dropped %d strands of fewer than two distinct points", name, int(short.sum()))
        keep &= ~short[strand_of]
        counts = np.where(short, 0, counts)
    counts = counts[counts > 0]
    if len(counts) == 0:
        raise KdsmError(f"{name}: no strand has two distinct points: the groom is empty")
    pts = pts[keep]
    widths = widths[keep] if widths is not None else None
    attributes = {k: v[keep] for k, v in attributes.items() if len(v) == len(keep)}
    offsets = np.zeros(len(counts) + 1, np.int64)
    offsets[1:] = np.cumsum(counts)
    roots = np.ascontiguousarray(pts[offsets[:-1]], np.float32)
    limit = 1e-2 * size if max_root_distance is None else float(max_root_distance)
    cp, signed, tri, bary = _core.closest_points(body.rest_vertices, body.triangles, roots)
    dist = np.abs(signed)
    far = ~(dist <= limit)
    if far.any():
        worst = int(np.argmax(np.where(np.isfinite(dist), dist, np.inf)))
        raise KdsmError(f"{name}: {int(far.sum())} of {len(roots)} strand roots are farther than {limit:.3g} m from "
                        f"the body (strand {worst} at {dist[worst]:.3g} m); expected roots on the skin "
                        f"(groom.max_root_distance sets the tolerance)")
    moved = dist > 1e-6 * size
    if moved.any():
        log.info("%s: snapped %d roots onto the body (at most %.3g m)", name, int(moved.sum()), float(dist.max()))
    pts[offsets[:-1]] = cp
    if widths is None:
        widths = _core.taper_widths(offsets.astype(np.uint32), 5e-4 * size, 0.15 * 5e-4 * size)
    return Groom(
        points=np.ascontiguousarray(pts, np.float32), strand_offsets=offsets.astype(np.uint32),
        root_triangle=tri.astype(np.uint32), root_bary=np.ascontiguousarray(bary, np.float32),
        widths=np.ascontiguousarray(widths, np.float32), attributes=attributes,
    )
