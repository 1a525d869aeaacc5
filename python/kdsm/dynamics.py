"""Dynamic hair orchestration (DESIGN.md §3.6): individual mass-spring hairs anchored to
their kinematic targets, stepped frame by frame in Rust (`_core.HairSim`).

Dynamic runs are sequential in time: frame N starts from the state frame N-1 left, so a
dynamic run must compute its frames in order in one process and cannot be split across
frames in parallel.

A scene asks for dynamics through `body.extras["dynamics"]`, a dict with
    mode          "strands"
    mass          particle mass, kg (default 1e-5)
    max_active    most strands simulated at once (None: every strand, always active)
    capsule       callable frame -> (a (3,), b (3,), radius m), a brushing object (optional)
    contact_margin, deviation, settle_time, return_time   activation triggers (m, m, s, s)
    guide_fraction, clump_fraction, guide_k, clump_k      hardbound / shape-preserving guides
                  and cluster centres (fractions of strands, stiffness N)
"""
from __future__ import annotations

import numpy as np

from kdsm import _core
from kdsm.groom import Groom

DEFAULTS = {
    "mode": "strands", "mass": 1e-5, "max_active": None, "capsule": None, "contact_margin": 0.004,
    "deviation": 5e-4, "settle_time": 0.25, "return_time": 0.5, "guide_fraction": 0.0, "clump_fraction": 0.0,
    "guide_k": 0.0414, "clump_k": 0.0, "gravity": -9.81, "max_substeps": 16,
}


def config(extras: dict) -> dict | None:
    """The dynamics settings of a body's extras merged over DEFAULTS, or None (kinematic)."""
    cfg = extras.get("dynamics") if extras else None
    if cfg is None:
        return None
    out = dict(DEFAULTS)
    out.update(cfg)
    return out


def _structure(groom: Groom, cfg: dict, seed: int = 0):
    """Strand kinds (0 hardbound, 1 shape preserving, 2 simulated) and guide / cluster-centre
    links: every k-th strand is a guide (alternately hardbound and shape preserving); each
    simulated strand is softly tied to the nearest guide root and pulled toward the nearest
    cluster-centre root."""
    s = groom.strand_count
    roots = groom.points[groom.strand_offsets[:-1].astype(np.int64)].astype(np.float64)
    kinds = np.full(s, 2, np.uint8)
    guide = np.full(s, -1, np.int64)
    clump = np.full(s, -1, np.int64)

    def nearest(centres: np.ndarray) -> np.ndarray:
        # Chunked nearest-root search (vectorized; the centre set is small).
        out = np.empty(s, np.int64)
        for a in range(0, s, 4096):
            d = ((roots[a:a + 4096, None, :] - roots[None, centres, :]) ** 2).sum(-1)
            out[a:a + 4096] = centres[d.argmin(1)]
        return out

    if cfg["guide_fraction"] > 0:
        step = max(1, int(round(1.0 / cfg["guide_fraction"])))
        g = np.arange(0, s, step)
        kinds[g[0::2]] = 0
        kinds[g[1::2]] = 1
        guide = nearest(g)
        guide[g] = -1
    if cfg["clump_fraction"] > 0 and cfg["clump_k"] > 0:
        step = max(1, int(round(1.0 / cfg["clump_fraction"])))
        c = np.arange(step // 2, s, step)
        clump = nearest(c)
        clump[kinds != 2] = -1
    return kinds, guide, clump


class DynamicHair:
    """The individual-hair simulation of a groom, started at rest on `targets` (P,3)."""

    def __init__(self, groom: Groom, cfg: dict, targets: np.ndarray):
        self.cfg = cfg
        kinds, guide, clump = _structure(groom, cfg)
        p = groom.particle_count
        max_active = -1 if cfg["max_active"] is None else int(cfg["max_active"])
        self.sim = _core.HairSim(
            groom.strand_offsets, np.ascontiguousarray(groom.points, np.float32), np.full(p, float(cfg["mass"])),
            kinds, guide, float(cfg["guide_k"]), clump, float(cfg["clump_k"]), np.ascontiguousarray(targets, np.float32),
            max_active, float(cfg["contact_margin"]), float(cfg["deviation"]), float(cfg["settle_time"]),
            float(cfg["return_time"]), float(cfg["gravity"]), int(cfg["max_substeps"]))
        self.kinds = kinds

    def capsule_row(self, frame: int) -> np.ndarray:
        """(C,13) float64: the brushing capsule moving from frame-1 to frame (empty when none)."""
        cap = self.cfg.get("capsule")
        if cap is None:
            return np.zeros((0, 13), np.float64)
        a0, b0, r = cap(frame - 1)
        a1, b1, _ = cap(frame)
        return np.array([[*a0, *a1, *b0, *b1, r]], np.float64)

    def step(self, frame: int, targets: np.ndarray, frame_dt: float, body_vertices: np.ndarray,
             body_triangles: np.ndarray, thickness: float) -> tuple[np.ndarray, dict]:
        """Advances to `frame` (the next frame in order): hair (P,3) float32 and the report
        (active_strands, returning_strands, substeps, max_penetration, failed_solves)."""
        return self.sim.step(np.ascontiguousarray(targets, np.float32), float(frame_dt), self.capsule_row(frame),
                             np.ascontiguousarray(body_vertices, np.float32),
                             np.ascontiguousarray(body_triangles, np.uint32), float(thickness))


def capsule_penetration(points: np.ndarray, a, b, radius: float) -> float:
    """Deepest point of `points` (P,3) inside the capsule a-b of `radius` m (0 when none)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    e = b - a
    t = np.clip(((points - a) @ e) / max(float(e @ e), 1e-300), 0.0, 1.0)
    d = np.linalg.norm(points - (a + t[:, None] * e), axis=1)
    return float(max(0.0, (radius - d).max())) if len(points) else 0.0
