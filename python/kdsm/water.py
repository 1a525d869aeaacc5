"""Water: orchestration of the particle level set solver (kdsm._core.WaterSim).

A `WaterScene` is a grid, an initial level set and, per frame, the moving solids (signed
distance and velocity at the cell centres). `run_water` steps it frame by frame into a run
directory of the kinematic pipeline's model (kdsm.pipeline), resumable:
    run.json          what the run is; a rerun of another is refused unless overwrite
    rest.usdc         /World/Water (the surface is all per frame) and, when the scene has a
                      body, /World/Body's topology
    frames/NNNN.usdc  one frame's water surface mesh (and body points); NNNN.json its stats
                      (written last: the frame is complete)
    checkpoint.npz    the solver's state after the last complete frame (kdsm.checkpoint): a
                      rerun continues from it and ends bit for bit as an uninterrupted run
    scene.usdc        rest.usdc + the frames as value clips, rewritten after every frame
    stats.json        per-frame `water_volume` (m³), `max_divergence` (1/s),
                      `pressure_iterations`, `substeps`, and from frame 1 the frame's volume
                      change by cause (`volume_sources`, `volume_outflow`,
                      `volume_correction`, `volume_unexplained`) and by phase
                      (`volume_solid`, `volume_advection`, `volume_particles`,
                      `volume_reinit`), m³ (assembled at the end)
    levelset/NNNN.npz optionally, φ as (nz,ny,nx) m with `h` and `origin` (φ is a signed
                      distance in a narrow band around the surface and ±the band's cap beyond
                      it). npz rather than VDB: no maintained OpenVDB writer installs from the
                      package registry for Python 3.11 (`openvdb` is not there; `pyopenvdb`
                      has no installable file).
Every loop over cells or particles runs in Rust; numpy does the rest.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from kdsm import _core
from kdsm.errors import KdsmError


@dataclass
class Solid:
    """Solids of one frame at the cell centres: `phi` (N,) m (negative inside), `velocity`
    (N,3) m/s, and for output the body mesh (`vertices` (V,3) f32, `triangles` (T,3) u32)."""

    phi: np.ndarray
    velocity: np.ndarray
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None


@dataclass
class WaterScene:
    """A water scene: `dims` cells of `h` m from `origin`, `walls` (-x,+x,-y,+y,-z,+z, each
    "closed" or "open"), initial level set `phi` (N,) m with x fastest, `frames` at `fps`,
    `solids(frame)` -> Solid or None, solver keyword options `params`, `sources`: pours,
    each a dict of WaterSim.add_source's keywords (position m, radius m, velocity m/s, rate
    m³/s or None, start s, end s)."""

    name: str
    dims: tuple[int, int, int]
    h: float
    origin: tuple[float, float, float]
    walls: tuple[str, ...]
    phi: np.ndarray
    frames: int
    fps: float = 24.0
    solids: Callable[[int], Solid | None] | None = None
    params: dict = field(default_factory=dict)
    description: str = ""
    sources: tuple = ()


def cell_centers(dims, h: float, origin) -> np.ndarray:
    """Cell centres (N,3) float64 in the solver's order (x fastest)."""
    nx, ny, nz = dims
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    ijk = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(np.float64)
    return np.asarray(origin, np.float64) + h * (ijk + 0.5)


def box_phi(points: np.ndarray, lo, hi) -> np.ndarray:
    """Signed distance (P,) of `points` (P,3) to the box [lo, hi], m (negative inside)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    q = np.abs(points - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return np.where(q.max(axis=1) > 0, outside, q.max(axis=1))


def mesh_solid(centers: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, previous: np.ndarray | None,
               fps: float, band: float, cutoff: float | None = None) -> Solid:
    """The solid of a closed triangle mesh: signed distance at `centers` (exact, BVH; beyond
    `cutoff` m of the surface, when given, only its side: ±cutoff, by the winding number) and
    the velocity (vertices - previous) * fps of the closest surface point within `band` m (0
    elsewhere; `band` <= `cutoff`)."""
    v = np.ascontiguousarray(vertices, np.float32)
    t = np.ascontiguousarray(triangles, np.uint32)
    p = np.ascontiguousarray(centers, np.float32)
    if cutoff is None:
        # One closest-point query gives both the distance and, within the band, where the
        # velocity comes from (a BVH build and a pass over the cells, not two of each).
        _, d, tri, bary = _core.closest_points(v, t, p)
    else:
        d, tri, bary = _core.band_signed_distance(v, t, p, float(max(cutoff, band)))
    phi = d.astype(np.float64)
    vel = np.zeros((len(p), 3))
    if previous is not None:
        vv = (v.astype(np.float64) - np.asarray(previous, np.float64)) * fps
        near = (tri >= 0) & (np.abs(d) <= band)
        corners = vv[t[tri[near]]]  # (n,3 corners,3)
        vel[near] = np.einsum("nc,ncd->nd", bary[near].astype(np.float64), corners)
    return Solid(phi, vel, v, t)


def make_sim(scene: WaterScene) -> "_core.WaterSim":
    """The solver for `scene` at its initial state, its sources added."""
    sim = _core.WaterSim(tuple(scene.dims), scene.h, tuple(scene.origin), np.ascontiguousarray(scene.phi, np.float64),
                         list(scene.walls), **scene.params)
    for s in scene.sources:
        sim.add_source(**s)
    return sim


def _apply_solid(sim, solid: Solid | None, n: int) -> None:
    if solid is None:
        sim.set_solid(np.full(n, np.inf), np.zeros((n, 3)))
    else:
        sim.set_solid(np.ascontiguousarray(solid.phi, np.float64), np.ascontiguousarray(solid.velocity, np.float64))


class WaterRun:
    """The frame solver of a water run (kdsm.sequence): the solver of `scene` at its initial
    state, advanced frame by frame with the scene's solids and `forcing` (see `simulate`);
    `on_frame(frame, sim, solid, stats)` writes a frame's files in a run directory."""

    def __init__(self, scene: WaterScene, forcing: Callable | None = None, on_frame: Callable | None = None):
        self.scene, self.forcing, self.on_frame = scene, forcing, on_frame
        self.sim = make_sim(scene)
        self.cells = int(np.prod(scene.dims))

    def export(self) -> dict:
        return {"water": self.sim.state()}

    def restore(self, ck) -> None:
        self.sim.set_state(ck.part("water"))

    def advance(self, f: int) -> tuple[dict, Solid | None]:
        """Frame `f` (the next in order; frame 0 is the initial state): its stats and solid."""
        sim, scene = self.sim, self.scene
        solid = scene.solids(f) if scene.solids else None
        _apply_solid(sim, solid, self.cells)
        extra = self.forcing(f, sim, solid) if self.forcing else None
        t0 = time.perf_counter()
        if f == 0:
            st = {"substeps": 0, "pressure_iterations": 0, "max_pressure_iterations": 0, "max_residual": 0.0,
                  "converged": True, "max_divergence": 0.0, "water_volume": sim.volume(),
                  "particles": sim.particle_count, "max_speed": 0.0}
        else:
            st = dict(sim.advance(1.0 / scene.fps))
        st["frame"] = f
        st["time_s"] = time.perf_counter() - t0
        if extra is not None:
            st.update(extra(sim, st) if callable(extra) else extra)
        return st, solid

    def frame(self, f: int, run_dir: Path) -> dict:
        st, solid = self.advance(f)
        self.on_frame(f, self.sim, solid, st)
        return st


def simulate(scene: WaterScene, frames: int | None = None, on_frame: Callable | None = None,
             forcing: Callable | None = None, resume=None) -> list[dict]:
    """Runs `scene` for `frames` (default all) in memory, nothing written; calls
    on_frame(frame, sim, solid, stats) after each. Frame 0 is the initial state.
    `forcing(frame, sim, solid)`, when given, runs before each frame's advance so a coupling
    can call sim.set_forcing(...); it may return a dict, or a function (sim, stats) -> dict
    called after the advance, merged into that frame's stats. `resume`: a
    kdsm.checkpoint.Checkpoint with the solver's state (part "water") after its frame, to
    continue from. Returns the per-frame stats of the frames run."""
    run = WaterRun(scene, forcing)
    first = 0
    if resume is not None:
        run.restore(resume)
        first = resume.frame + 1
    out = []
    for f in range(first, frame_count(scene, frames)):
        st, solid = run.advance(f)
        out.append(st)
        if on_frame:
            on_frame(f, run.sim, solid, st)
    return out


def frame_count(scene: WaterScene, frames: int | None) -> int:
    """The frames a run of `scene` computes: `frames` (default all) up to the scene's."""
    return scene.frames if frames is None else min(int(frames), scene.frames)


def run_water(scene: WaterScene, out_dir, frames: int | None = None, levelset: bool = False,
              forcing: Callable | None = None, extra_stats: dict | None = None, overwrite: bool = False,
              previews: int = 0, width: int = 960, height: int = 540) -> dict:
    """Simulates `scene` (with `forcing`, see `simulate`) into the run directory `out_dir`
    (see the module doc; `extra_stats` is added to stats.json's top level). A directory
    holding the same run continues after its checkpoint; one holding another run is refused
    unless `overwrite`. `previews` frames, evenly spaced, also go to `preview_NNNN.png`
    (`width` x `height`: the water drawn as water in its tank, with the body). Returns the
    stats dictionary."""
    from kdsm import checkpoint
    from kdsm.frames import frame_layer_path, frame_stats_path, write_json
    from kdsm.io.usd import write_water_frame_layer, write_water_rest_layer
    from kdsm.pipeline import RUN_FORMAT, _prepare_run_dir, _progress
    from kdsm.sequence import run_in_order

    run_dir = Path(out_dir)
    n = frame_count(scene, frames)
    if n < 1:
        raise KdsmError(f"{scene.name}: --frames: expected at least 1 frame")
    # The frame count is not part of it: a longer rerun continues the shorter one.
    identity = json.loads(json.dumps({
        "format": RUN_FORMAT, "run": "water", "scene": scene.name, "water_scene": checkpoint.describe(scene),
        "levelset": levelset,
        "forcing": checkpoint.describe(forcing), "extra_stats": checkpoint.describe(extra_stats)}))
    _prepare_run_dir(run_dir, identity, overwrite)
    picks = {int(round(i * (n - 1) / max(previews - 1, 1))) for i in range(previews)} if previews else set()
    lo = np.asarray(scene.origin, float)
    box = (lo, lo + scene.h * np.asarray(scene.dims, float))
    camera = None
    if picks:
        from kdsm import preview

        camera = preview.frame_camera(*box, width, height)

    def on_frame(f, sim, solid, st):
        v, t = sim.surface()
        body = None if solid is None else solid.vertices
        rest = run_dir / "rest.usdc"
        if f == 0 or not rest.exists():
            write_water_rest_layer(rest, body_triangles=None if solid is None else solid.triangles, body_vertices=body)
        write_water_frame_layer(frame_layer_path(run_dir, f), f, v, t, body)
        st["surface_triangles"] = int(len(t))
        if levelset:
            dst = run_dir / "levelset" / f"{f:04d}.npz"
            dst.parent.mkdir(exist_ok=True)
            tmp = dst.with_name(f".{dst.stem}.{os.getpid()}.tmp.npz")
            np.savez_compressed(tmp, phi=sim.phi().reshape(scene.dims[::-1]), h=scene.h, origin=np.asarray(scene.origin))
            os.replace(tmp, dst)
        if f in picks:
            t0 = time.perf_counter()
            image = preview.render_water_frame(camera, v, t, body, None if solid is None else solid.triangles, box=box)
            preview.write_png(run_dir / f"preview_{f:04d}.png", image)
            st["preview_s"] = time.perf_counter() - t0
        write_json(frame_stats_path(run_dir, f), st)

    progress = _progress(n, scene.name)
    try:
        run_in_order(run_dir, WaterRun(scene, forcing, on_frame), list(range(n)), scene.fps,
                     on_done=lambda st: progress.advance(st["frame"] + 1, f"water {st['water_volume']:.4f} m³"))
    finally:
        progress.close()
    stats = {"scene": scene.name, "grid": {"dims": list(scene.dims), "h": scene.h, "origin": list(scene.origin)},
             **(extra_stats or {}), "frames": [json.loads(frame_stats_path(run_dir, f).read_text()) for f in range(n)]}
    write_json(run_dir / "stats.json", stats)
    return stats


def summary(stats: dict, out) -> str:
    """One line about a water run."""
    fr = stats["frames"]
    v0, v1 = fr[0]["water_volume"], fr[-1]["water_volume"]
    return (f"{stats['scene']}: grid {'x'.join(map(str, stats['grid']['dims']))}, {len(fr)} frames, "
            f"{sum(f['substeps'] for f in fr)} substeps, {sum(f['time_s'] for f in fr) / max(len(fr) - 1, 1):.2f} s/frame; "
            f"volume {v0:.4f} -> {v1:.4f} m³, max divergence {max(f['max_divergence'] for f in fr):.1e} 1/s -> {out}")
