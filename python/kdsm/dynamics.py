"""Dynamics orchestration (docs/design.md §3.5–3.6): the dynamic KDSM (`_core.DynamicMesh`, a
copy of the KDSM tied to its skinned twin by zero-length springs, the hair hardbound to it
through the embedding) and individual mass-spring hairs anchored to their kinematic targets
(`_core.HairSim`), stepped frame by frame in Rust.

Dynamic runs are sequential in time: frame N starts from the state frame N-1 left, so a
dynamic run must compute its frames in order in one process and cannot be split across
frames in parallel.

Hair modes (MODES): "kinematic" (no dynamics), "strands" (individual hairs targeting the
skinned KDSM), "dynamic-mesh" (the hair hardbound to the dynamic KDSM, then length
preservation and pushout as usual) and "dynamic-mesh+strands" (individual hairs targeting
the hair reconstructed through the dynamic KDSM).

A scene asks for dynamics through `body.extras["dynamics"]`, a dict with
    mode          the scene's default mode (one of MODES but "kinematic")
    modes         the modes it supports (default: `mode`); "kinematic" always is
    mesh          dynamic KDSM settings (see MESH_DEFAULTS), needed by the dynamic-mesh modes
    mass          particle mass, kg (default 1e-5)
    max_active    most strands simulated at once (None: every strand, always active)
    colliders     moving capsules that push the simulated hairs out and wake the strands they
                  touch (kdsm.sections.colliders_section: kind, radius m, keys [(t s, a (3,) m,
                  b (3,) m), ...]); () for none
    contact_margin, deviation, settle_time, return_time   activation triggers (m, m, s, s)
    active_from, active_until   the activation window, s of scene time (frame k at k / fps):
                  strands are simulated only on frames inside it (None: open)
    active_region  ((lo (3,), hi (3,)) m or None: with max_active, a strand with a target
                  particle in this world box is activated
    guide_fraction, clump_fraction, guide_k, clump_k      hardbound / shape-preserving guides
                  and cluster centres (fractions of strands, stiffness N)
"""
from __future__ import annotations

import numpy as np

from kdsm import _core
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.modes import HAIR_MODES as MODES
from kdsm.modes import STRAND_MODES
from kdsm.tetmesh import Kdsm


# Dynamic KDSM: paper stiffnesses (§3.5, N), critically damped; vertex masses from `density`
# (kg/m³) over the tet volumes; gravity along y (m/s²); `drag` N·s/m per vertex toward still
# air; `preroll` frames settled on the first pose before the first frame.
MESH_DEFAULTS = {
    "density": 200.0, "k_edge": 41.4, "k_altitude": 4.14, "k_anchor": 41.4, "zeta": 1.0, "gravity": -9.81,
    "max_substeps": 8, "drag": 0.0, "preroll": 0,
}

DEFAULTS = {
    "mode": "strands", "mass": 1e-5, "max_active": None, "colliders": (), "contact_margin": 0.004,
    "deviation": 5e-4, "settle_time": 0.25, "return_time": 0.5, "guide_fraction": 0.0, "clump_fraction": 0.0,
    "guide_k": 0.0414, "clump_k": 0.0, "gravity": -9.81, "max_substeps": 16, "active_from": None,
    "active_until": None, "active_region": None,
}


def supported_modes(extras: dict) -> tuple[str, ...]:
    """The hair modes a body's extras support: "kinematic" and those its dynamics list."""
    cfg = extras.get("dynamics") if extras else None
    if cfg is None:
        return ("kinematic",)
    listed = tuple(cfg.get("modes", (cfg.get("mode", DEFAULTS["mode"]),)))
    return ("kinematic",) + tuple(m for m in listed if m != "kinematic")


def config(extras: dict, mode: str | None = None) -> dict | None:
    """The dynamics settings of a body's extras merged over DEFAULTS (and `mesh` over
    MESH_DEFAULTS) for hair `mode` (None: the scene's default), or None for a kinematic run.
    Raises KdsmError when the scene does not support `mode`."""
    cfg = extras.get("dynamics") if extras else None
    if mode is not None and mode not in MODES:
        raise KdsmError(f"hair.mode: unknown mode {mode!r} (expected one of {', '.join(MODES)})")
    if mode not in supported_modes(extras) and mode is not None:
        raise KdsmError(f"hair.mode: this scene does not support {mode!r}; it supports "
                        f"{', '.join(supported_modes(extras))}")
    if cfg is None or mode == "kinematic":
        return None
    out = dict(DEFAULTS)
    out.update(cfg)
    if mode is not None:
        out["mode"] = mode
    out["mesh"] = {**MESH_DEFAULTS, **(cfg.get("mesh") or {})}
    return out


def region_strands(body, groom: Groom, regions, what: str = "hair.simulate_regions") -> np.ndarray:
    """(S,) bool: the strands whose root's dominant joint (by the skin weights of its root
    triangle, interpolated at the root) has a name containing one of `regions`. Errors name
    the field `what`."""
    if body.skeleton is None or body.skin_weights is None:
        raise KdsmError(f"{what}: the body has no skeleton to take regions from")
    names = body.skeleton.names
    hit = np.array([any(r in n for r in regions) for n in names], bool)
    if not hit.any():
        raise KdsmError(f"{what}: no joint name contains any of {list(regions)} "
                        f"(joints: {', '.join(names)})")
    tri = body.triangles[groom.root_triangle.astype(np.int64)]
    w = np.einsum("sc,scj->sj", groom.root_bary.astype(np.float64), body.skin_weights[tri].astype(np.float64))
    return hit[w.argmax(axis=1)]


def uses_mesh(cfg: dict) -> bool:
    """Whether the run's mode simulates the dynamic KDSM."""
    return cfg["mode"] in ("dynamic-mesh", "dynamic-mesh+strands")


def uses_strands(cfg: dict) -> bool:
    """Whether the run's mode simulates individual hairs."""
    return cfg["mode"] in STRAND_MODES


def vertex_masses(kdsm: Kdsm, density: float) -> np.ndarray:
    """(V,) float64 kg: a quarter of each incident tet's reference volume times `density`
    (kg/m³), floored at 1e-9 kg so no vertex is massless."""
    v = kdsm.vertices.astype(np.float64)
    t = kdsm.tets.astype(np.int64)
    e = v[t[:, 1:]] - v[t[:, :1]]
    vol = np.abs(np.linalg.det(e)) / 6.0
    mass = np.zeros(len(v))
    np.add.at(mass, t.ravel(), np.repeat(vol * density / 4.0, 4))
    return np.maximum(mass, 1e-9)


class DynamicKdsm:
    """The dynamic KDSM (docs/design.md §3.5): a copy of `kdsm` started at rest on the skinned pose
    `start` (V,3) m, each vertex tied to its skinned twin by a zero-length spring, under
    gravity and drag, with the masses of `vertex_masses` plus an optional water mass.

    mesh_cfg   MESH_DEFAULTS-shaped settings
    """

    def __init__(self, kdsm: Kdsm, mesh_cfg: dict, start: np.ndarray, frame_dt: float):
        self.cfg = {**MESH_DEFAULTS, **mesh_cfg}
        c = self.cfg
        self.mass = vertex_masses(kdsm, float(c["density"]))
        self.mesh = _core.DynamicMesh(
            np.ascontiguousarray(kdsm.vertices, np.float32), np.ascontiguousarray(kdsm.tets, np.uint32), self.mass,
            np.ascontiguousarray(start, np.float32), float(c["k_edge"]), float(c["k_altitude"]),
            float(c["k_anchor"]), float(c["zeta"]), np.array([0.0, float(c["gravity"]), 0.0]),
            int(c["max_substeps"]))
        n = kdsm.vertex_count
        self._drag = np.full(n, float(c["drag"])) if c["drag"] > 0 else np.zeros(0)
        self._flow = np.zeros((n, 3)) if c["drag"] > 0 else np.zeros((0, 3))
        for _ in range(int(c["preroll"])):
            self.step(start, frame_dt)

    @property
    def vertices(self) -> np.ndarray:
        """(V,3) float32: the dynamic KDSM's vertices, m."""
        return self.mesh.vertices

    def step(self, kdsm_vertices: np.ndarray, frame_dt: float, extra_mass: np.ndarray | None = None,
             flow: np.ndarray | None = None, drag: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """One frame of `frame_dt` s toward the skinned KDSM `kdsm_vertices` (V,3) m, with water
        mass `extra_mass` (V,) kg and drag toward `flow` (V,3) m/s (still air when None), at
        the settings' drag or, when given, per-vertex `drag` (V,) N·s/m (the water's).
        Returns the dynamic vertices (V,3) float32 and the report (substeps, cg_iterations,
        cg_residual, max_offset m)."""
        em = np.zeros(0) if extra_mass is None else np.ascontiguousarray(extra_mass, np.float64)
        dr = self._drag if drag is None else np.ascontiguousarray(drag, np.float64)
        fl = self._flow if flow is None or not len(dr) else np.ascontiguousarray(flow, np.float64)
        return self.mesh.step(np.ascontiguousarray(kdsm_vertices, np.float32), float(frame_dt), em, dr, fl)


def follow(mesh: "DynamicKdsm | None", kdsm: Kdsm, mesh_cfg: dict, frame: int, skinned: np.ndarray, frame_dt: float,
           water: tuple | None = None) -> tuple["DynamicKdsm", np.ndarray, dict]:
    """One frame of the dynamic KDSM following the skinned KDSM `skinned` (V,3) m: made at
    rest on it (settled by its preroll) when `mesh` is None, else stepped, with `water` =
    (extra mass (V,) kg, drag (V,) N·s/m, flow (V,3) m/s) when in water. Returns the mesh, its
    vertices (V,3) float32 and the frame's stats (mesh_substeps, mesh_cg_iterations,
    mesh_max_offset m); KdsmError on non-finite positions."""
    if mesh is None:
        mesh = DynamicKdsm(kdsm, mesh_cfg, skinned, frame_dt)
        x, rep = mesh.vertices, {"substeps": 0, "cg_iterations": 0}
    elif water is None:
        x, rep = mesh.step(skinned, frame_dt)
    else:
        em, drag, flow = water
        x, rep = mesh.step(skinned, frame_dt, extra_mass=em, flow=flow, drag=drag)
    if not np.isfinite(x).all():
        raise KdsmError(f"frame {frame}: the dynamic KDSM produced non-finite positions")
    off = rep.get("max_offset")
    if off is None:
        off = float(np.linalg.norm(x.astype(np.float64) - skinned, axis=1).max())
    return mesh, x, {"mesh_substeps": int(rep["substeps"]), "mesh_cg_iterations": int(rep["cg_iterations"]),
                     "mesh_max_offset": float(off)}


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
    if cfg.get("simulated_strands") is not None:  # a selection by body region: the rest hardbound
        kinds[~np.asarray(cfg["simulated_strands"], bool)] = 0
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
        window = (-np.inf if cfg.get("active_from") is None else float(cfg["active_from"]),
                  np.inf if cfg.get("active_until") is None else float(cfg["active_until"]))
        self.sim = _core.HairSim(
            groom.strand_offsets, np.ascontiguousarray(groom.points, np.float32), np.full(p, float(cfg["mass"])),
            kinds, guide, float(cfg["guide_k"]), clump, float(cfg["clump_k"]), np.ascontiguousarray(targets, np.float32),
            max_active, float(cfg["contact_margin"]), float(cfg["deviation"]), float(cfg["settle_time"]),
            float(cfg["return_time"]), float(cfg["gravity"]), int(cfg["max_substeps"]), *window,
            np.array([] if cfg.get("active_region") is None else [*cfg["active_region"][0], *cfg["active_region"][1]],
                     np.float64))
        self.kinds = kinds

    def collider_rows(self, frame: int, frame_dt: float) -> np.ndarray:
        """(C,13) float64: each collider moving from frame-1 to `frame` (a at both, b at both,
        radius m), frames `frame_dt` s apart; empty without colliders."""
        cols = self.cfg.get("colliders") or ()
        a0, b0, r = capsules_at(cols, frame - 1, frame_dt)
        a1, b1, _ = capsules_at(cols, frame, frame_dt)
        return np.concatenate([a0, a1, b0, b1, r[:, None]], axis=1)

    def step(self, frame: int, targets: np.ndarray, frame_dt: float, body_vertices: np.ndarray,
             body_triangles: np.ndarray, thickness: float) -> tuple[np.ndarray, dict]:
        """Advances to `frame` (the next frame in order, at scene time frame * frame_dt s):
        hair (P,3) float32 and the report (active_strands, returning_strands, substeps,
        max_penetration, failed_solves)."""
        return self.sim.step(np.ascontiguousarray(targets, np.float32), float(frame_dt),
                             self.collider_rows(frame, frame_dt), np.ascontiguousarray(body_vertices, np.float32),
                             np.ascontiguousarray(body_triangles, np.uint32), float(thickness), frame * float(frame_dt))


def capsules_at(colliders, frame: float, frame_dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The capsule colliders at `frame` (scene time frame * frame_dt s): end points a, b (C,3)
    float64 m, linear between their keys and held before the first and after the last, and
    radii (C,) m. Interpolated in frames (a key at t s sits at frame t / frame_dt), so keys
    on frames give the end points a frame-based motion gives, to the last bit."""
    a = np.zeros((len(colliders), 3))
    b = np.zeros((len(colliders), 3))
    for i, c in enumerate(colliders):  # a handful of colliders, a few keys each
        at = np.array([k[0] for k in c["keys"]]) / frame_dt
        j = int(np.searchsorted(at, frame, side="right"))  # keys j-1 and j bracket the frame
        for end, out in ((1, a), (2, b)):
            if j == 0 or j == len(at):
                out[i] = c["keys"][max(j - 1, 0)][end]
            else:
                p0, p1 = np.array(c["keys"][j - 1][end]), np.array(c["keys"][j][end])
                out[i] = p0 + (frame - at[j - 1]) / (at[j] - at[j - 1]) * (p1 - p0)
    return a, b, np.array([float(c["radius"]) for c in colliders], np.float64)


def capsule_penetration(points: np.ndarray, a, b, radius: float) -> float:
    """Deepest point of `points` (P,3) inside the capsule a-b of `radius` m (0 when none)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    e = b - a
    t = np.clip(((points - a) @ e) / max(float(e @ e), 1e-300), 0.0, 1.0)
    d = np.linalg.norm(points - (a + t[:, None] * e), axis=1)
    return float(max(0.0, (radius - d).max())) if len(points) else 0.0
