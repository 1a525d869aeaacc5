"""Independent inside/outside and distance on a triangle mesh, in plain numpy (brute force).

Used to check pushout without the engine's own distance code or the KDSM-interpolated field.
"""
import numpy as np


def winding_numbers(vertices, triangles, points, chunk=32):
    """Generalized winding number of each point (van Oosterom–Strackee solid angles / 4π)."""
    v = vertices.astype(np.float64)[triangles.astype(np.int64)]  # (T,3,3)
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk].astype(np.float64)[:, None, None, :]
        d = v[None] - p  # (c,T,3,3)
        a, b, c = d[:, :, 0], d[:, :, 1], d[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("ctk,ctk->ct", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ctk,ctk->ct", a, b) * lc + np.einsum("ctk,ctk->ct", b, c) * la \
            + np.einsum("ctk,ctk->ct", c, a) * lb
        out[s:s + chunk] = 2.0 * np.arctan2(det, den).sum(axis=1) / (4 * np.pi)
    return out


def distances(vertices, triangles, points, chunk=64):
    """Unsigned distance from each point to the mesh (closest point on each triangle, Ericson)."""
    tri = vertices.astype(np.float64)[triangles.astype(np.int64)]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk].astype(np.float64)[:, None, :]
        out[s:s + chunk] = np.sqrt(_closest_sq(p, a[None], b[None], c[None]).min(axis=1))
    return out


def _closest_sq(p, a, b, c):
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("...k,...k", ab, ap)
    d2 = np.einsum("...k,...k", ac, ap)
    bp = p - b
    d3 = np.einsum("...k,...k", ab, bp)
    d4 = np.einsum("...k,...k", ac, bp)
    cp = p - c
    d5 = np.einsum("...k,...k", ab, cp)
    d6 = np.einsum("...k,...k", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    with np.errstate(divide="ignore", invalid="ignore"):
        v = vb / denom
        w = vc / denom
        q = a + ab * v[..., None] + ac * w[..., None]  # interior
        # Edge and vertex regions.
        t_ab = np.clip(d1 / (d1 - d3), 0, 1)
        t_ac = np.clip(d2 / (d2 - d6), 0, 1)
        t_bc = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0, 1)
    cand = [
        np.where((va >= 0) & (vb >= 0) & (vc >= 0) & (denom > 0), np.einsum("...k,...k", p - q, p - q), np.inf),
        _seg_sq(p, a, ab, t_ab), _seg_sq(p, a, ac, t_ac), _seg_sq(p, b, c - b, t_bc),
        np.einsum("...k,...k", ap, ap), np.einsum("...k,...k", bp, bp), np.einsum("...k,...k", cp, cp),
    ]
    return np.minimum.reduce([np.nan_to_num(x, nan=np.inf) for x in cand])


def _seg_sq(p, a, d, t):
    t = np.nan_to_num(t, nan=0.0)
    q = a + d * t[..., None]
    return np.einsum("...k,...k", p - q, p - q)
