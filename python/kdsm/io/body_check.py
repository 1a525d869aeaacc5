"""Checks and documented repairs of an imported body mesh, shared by every importer.

Each repair is logged as a warning; what cannot be repaired raises KdsmError naming the file.
All loops are vectorized numpy over vertices, triangles and edges.
"""
from __future__ import annotations

import logging

import numpy as np

from kdsm.errors import KdsmError

log = logging.getLogger("kdsm")

# float32 keeps ~7 digits: a body whose coordinates exceed this multiple of its size loses
# more than about 1e-3 of its size to rounding.
MAX_OFFSET_RATIO = 1e4


def weld(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merges exactly coincident vertices (a triangle soup, or seams split for UVs/normals).

    positions  (N,3) float32
    Returns (welded (W,3) float32 in order of first occurrence, weld_map (N,) int64 with
    welded[weld_map[i]] == positions[i]).
    """
    positions = np.ascontiguousarray(positions, np.float32) + np.float32(0.0)  # -0.0 -> 0.0
    if len(positions) == 0:
        return positions.reshape(0, 3), np.zeros(0, np.int64)
    _, first, inverse = np.unique(positions, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return positions[first[order]], rank[inverse].astype(np.int64)


def check_body_mesh(name: str, vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, dict]:
    """Validates a welded body mesh and repairs what has a documented repair.

    vertices (N,3) float32 metres, triangles (M,3) integer indices.
    Errors: non-finite coordinates, no triangles, all vertices coincident, coordinates far from
    the origin relative to the body size (float32 cannot resolve the body there).
    Repairs (warning in the log): degenerate and zero-area triangles dropped; a mesh whose
    triangles face inward (negative enclosed volume) flipped.
    Reported (warning, the run goes on): boundary edges (open body), non-manifold edges and
    inconsistently oriented edges; pushout and the KDSM's signed distance assume a closed body.
    Returns (triangles (M',3) uint32, report dict).
    """
    v = np.asarray(vertices, np.float64)
    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    if not np.isfinite(v).all():
        bad = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
        raise KdsmError(f"{name}: vertex {bad} has a non-finite coordinate (NaN or infinity)")
    if len(t) == 0:
        raise KdsmError(f"{name}: the body has no triangles")
    if t.min() < 0 or t.max() >= len(v):
        raise KdsmError(f"{name}: a triangle index is outside the {len(v)} vertices")
    lo, hi = v.min(axis=0), v.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    if not size > 0:
        raise KdsmError(f"{name}: every vertex is at the same point: the body has no size")
    if not np.isfinite(size) or size > 1e30:
        raise KdsmError(f"{name}: the body is {size:.3g} across: coordinates overflow single precision")
    reach = float(np.abs(v).max())
    if reach > MAX_OFFSET_RATIO * size:
        raise KdsmError(f"{name}: coordinates reach {reach:.3g} but the body is only {size:.3g} across: float32 "
                        f"positions cannot resolve it that far from the origin; move the character near the origin")
    report = {"dropped_degenerate": 0, "dropped_zero_area": 0, "flipped": False,
              "boundary_edges": 0, "nonmanifold_edges": 0, "misoriented_edges": 0}
    degenerate = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    cross = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    area2 = np.linalg.norm(cross, axis=1)
    zero = ~degenerate & (area2 <= (1e-7 * size) ** 2)
    if degenerate.any() or zero.any():
        report["dropped_degenerate"], report["dropped_zero_area"] = int(degenerate.sum()), int(zero.sum())
        log.warning("%s: dropped %d degenerate and %d zero-area triangles", name, degenerate.sum(), zero.sum())
        keep = ~(degenerate | zero)
        t, cross = t[keep], cross[keep]
        if len(t) == 0:
            raise KdsmError(f"{name}: every triangle has zero area")
    volume = float(np.einsum("ij,ij->", v[t[:, 0]] - (lo + hi) / 2, cross)) / 6.0
    if volume < 0:
        t = t[:, [0, 2, 1]]
        report["flipped"] = True
        log.warning("%s: the triangles face inward (enclosed volume %.3g); flipped them", name, volume)
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    undirected = np.sort(directed, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    _, dcounts = np.unique(directed, axis=0, return_counts=True)
    report["boundary_edges"] = int((counts == 1).sum())
    report["nonmanifold_edges"] = int((counts > 2).sum())
    report["misoriented_edges"] = int((dcounts > 1).sum())
    if report["boundary_edges"] or report["nonmanifold_edges"] or report["misoriented_edges"]:
        log.warning("%s: the body is not a closed, consistently oriented manifold (%d boundary, %d non-manifold, "
                    "%d misoriented edges): inside/outside near those edges is approximate", name,
                    report["boundary_edges"], report["nonmanifold_edges"], report["misoriented_edges"])
    return np.ascontiguousarray(t, np.uint32), report


def dense_weights(n: int, joints: int, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n, joints) float32 with values summed at (rows, cols): sparse influences made dense
    without a float64 copy of the whole matrix."""
    dense = np.zeros((n, joints), np.float32)
    np.add.at(dense, (np.asarray(rows, np.int64), np.asarray(cols, np.int64)), np.asarray(values, np.float32))
    return dense


def check_weights(name: str, weights: np.ndarray) -> np.ndarray:
    """Dense LBS weights (N,J): negative entries clamped to 0 and rows renormalized to sum 1;
    rows with no weight bound wholly to joint 0 (warnings in the log). Returns float32."""
    w = np.array(weights, np.float32)
    if not np.isfinite(w).all():
        raise KdsmError(f"{name}: skin weights are not finite")
    if (w < 0).any():
        log.warning("%s: %d negative skin weights clamped to 0", name, int((w < 0).sum()))
        np.maximum(w, 0.0, out=w)
    s = w.sum(axis=1, dtype=np.float64)
    empty = s <= 1e-12
    if empty.any():
        log.warning("%s: %d vertices have no skin weight; bound to joint 0", name, int(empty.sum()))
        w[empty, 0] = 1.0
        s[empty] = 1.0
    w /= s[:, None].astype(np.float32)
    return w
