"""Hair–water coupling through the KDSM (docs/design.md §3.8): a coupled run, frame by frame.

The KDSM moves with the hair, so it carries the hair to the water and the water back:

- hair → water: per KDSM tet porosity (hair volume fraction, `_core.hair_porosity`), the
  hair velocity at the KDSM nodes (their motion over the frame), and per water cell whose
  centre lies in a tet with hair an implicit drag rate k · porosity (1/s) toward that
  velocity, given to `WaterSim.set_forcing(drag_k=, drag_target=)`;
- water → hair: per-particle wetness (absorption while submerged, spreading along the
  strand, retention, drip and dry, `_core.wetness_step`), which drives the blendshape styles
  (through a lagged look that is dry under water, `_core.wetness_look`), the dynamic KDSM's
  water mass (the water retained out of the water) and its drag toward the water velocity
  (vertices whose hair is submerged), and the render primvars.

A coupled run is sequential in time (every state, the water's and the hair's, carries over to
the next frame). Per frame f: skin the body and the KDSM, step the dynamic KDSM with the water
mass and drag of frame f−1, blend the styles by the look of frame f−1 (the hair of frame f),
set the body solid and the hair drag, advance the water one frame, then update wetness and
look from the water level set at the hair. The hair's colour primvars are the look that
shaped the frame's hair; `wetness` is the state at the end of the frame.

Run directory (the kinematic pipeline's model, kdsm.pipeline; resumable):
    run.json          what the run is (scene, settings, inputs); a rerun of another is refused
                      unless overwrite
    rest.usdc         /World/Body, /World/Hair (topology, rest pose, primvars that do not
                      change: the groom's, and the declarations of the per-frame ones),
                      /World/Kdsm and /World/Water (its surface is all per frame)
    frames/NNNN.usdc  one frame: body, hair (points, widths, per-point primvars wetness,
                      displayColor, specular, roughness), KDSM and water surface; NNNN.json its
                      stats (written last: the frame is complete); NNNN.png its preview (picks)
    checkpoint.npz    the state after the last complete frame (kdsm.checkpoint): a rerun
                      continues from it and ends bit for bit as an uninterrupted run
    scene.usdc        rest.usdc + the frames as value clips, rewritten after every frame (so
                      it opens while the run goes on) and with velocities at the end
    stats.json        counts, settings and per frame wet_particles, active_strands, water_volume,
                      ... and seconds per stage, hair stages and water stages apart (at the end)
    preview_NNNN.png  a few frames (body, water surface and hair), when asked for
"""
from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from kdsm.modes import COUPLED_MODES
from kdsm import _core, checkpoint
from kdsm.errors import KdsmError
from kdsm.frames import (FrameContext, _Timer, compute_frame, frame_layer_path, frame_layers, frame_png_path,
                         frame_stats_path, velocity_layer_path, write_json)
from kdsm.sequence import run_in_order
from kdsm.water import Solid, WaterScene, box_phi, cell_centers, make_sim, mesh_solid



#: Hair modes of a coupled run: the skinned KDSM, the dynamic KDSM, and either of them plus
#: individual simulation of the strands touching the water (adaptive activation, water drag).
MODES = COUPLED_MODES


@dataclass
class CouplingParams:
    """Coupling constants (SI).

    drag_k            k, 1/s per unit porosity: a water cell in hair of porosity φ is pulled
                      toward the hair velocity at rate k·φ (k = C/ρ for a drag force C·φ·Δv per
                      unit volume on water of density ρ; Darcy flow through fibres of radius r
                      gives C ~ 10 μ/r², so k ~ 30 1/s for the 0.6 mm render radius of the bear's
                      strands, and water drains from fur at about g/(k·φ)). 0 turns hair →
                      water off.
    hair_radius       hair radius for the porosity, m; None: half the groom's render widths
    hairs_per_strand  real hairs each simulated strand stands for (porosity scales with it)
    absorption        wetting rate while submerged, 1/s
    retention         wetness the hair keeps by capillarity after dripping, [0, 1]
    drip              rate the water above the retention level drips off, 1/s
    dry               drying rate, 1/s
    diffusion         spreading of wetness along the strand, m²/s
    look_speed        interpolation speed of the style look toward the wetness, 1/s
    water_ratio       a fully wet coat carries this many times the dynamic KDSM's mass in water
    water_drag        rate, 1/s, at which the dynamic KDSM's submerged hair is dragged toward
                      the water velocity (vertex drag = rate × vertex mass × submerged share)
    strand_drag       the same for individually simulated strands, per particle: a particle
                      under water feels rate × particle mass × (water velocity − its velocity),
                      so its velocity relative to the water decays like e^(−rate·t); None: the
                      dynamic KDSM's `water_drag`; 0 turns it off
    wet_threshold     wetness above which a particle counts as wet in the stats
    start_soaked      particles under water at the first frame start fully wet
    """

    drag_k: float = 50.0
    hair_radius: float | None = None
    hairs_per_strand: float = 1.0
    absorption: float = 8.0
    retention: float = 0.6
    drip: float = 1.5
    dry: float = 0.02
    diffusion: float = 2e-4
    look_speed: float = 4.0
    water_ratio: float = 3.0
    water_drag: float = 20.0
    strand_drag: float | None = None
    wet_threshold: float = 0.05
    start_soaked: bool = False

    def strand_rate(self) -> float:
        """The water's drag rate on simulated strand particles, 1/s."""
        return float(self.water_drag if self.strand_drag is None else self.strand_drag)

    def check(self) -> None:
        """Raises KdsmError naming the first bad constant."""
        for name in ("drag_k", "hairs_per_strand", "absorption", "drip", "dry", "diffusion", "look_speed",
                     "water_ratio", "water_drag"):
            v = getattr(self, name)
            if not (np.isfinite(v) or (name == "look_speed" and v == np.inf)) or v < 0:
                raise KdsmError(f"coupling.{name}: expected a non-negative number, got {v}")
        if self.strand_drag is not None and not (np.isfinite(self.strand_drag) and self.strand_drag >= 0):
            raise KdsmError(f"coupling.strand_drag: expected a non-negative number, got {self.strand_drag}")
        if not 0.0 <= self.retention <= 1.0:
            raise KdsmError(f"coupling.retention: expected a wetness in [0, 1], got {self.retention}")
        if self.hair_radius is not None and not self.hair_radius > 0:
            raise KdsmError(f"coupling.hair_radius: expected a positive radius in m, got {self.hair_radius}")


@dataclass
class CoupledScene:
    """A hair scene in water.

    name, description
    spec        kdsm.scenes.SceneSpec: body (extras["styles"]: style makers, see
                kdsm.styles.build_style_run; extras["dynamics"]["mesh"]: dynamic KDSM
                settings, when `mode` is "dynamic-mesh"), groom, KDSM cell size
    water       kdsm.water.WaterScene: grid, initial level set, walls, solver params, fps,
                frames; its `solids(frame)` are the scene's own solids (the ground), the
                body is added by the run
    coupling    CouplingParams
    mode        "dynamic-mesh" (the hair on a dynamic KDSM that floats, sags and is dragged
                by the water), "dynamic-mesh+strands" (plus the strands within a cell of the
                water surface activated for individual simulation, at most
                extras["dynamics"]["max_active"], see kdsm.dynamics; the water drags their
                submerged particles, `CouplingParams.strand_drag`), "strands" (the same
                strands targeting the hair on the skinned KDSM) or "kinematic" (the hair on
                the skinned KDSM)
    """

    name: str
    spec: object
    water: WaterScene
    coupling: CouplingParams = field(default_factory=CouplingParams)
    mode: str = "dynamic-mesh"
    description: str = ""


def body_solid(centers: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, previous: np.ndarray | None,
               fps: float, band: float, h: float) -> Solid:
    """`kdsm.water.mesh_solid` of the body evaluated only at the cell centres within `band` + 2h
    (m) of its bounding box, exactly within that margin of the surface and by its side beyond
    it; the others get their distance to the box (a lower bound of the distance to the body,
    more than 2h: the solver only needs their sign there) and rest."""
    v = np.asarray(vertices, np.float64)
    margin = band + 2.0 * h
    lo, hi = v.min(axis=0), v.max(axis=0)
    near = np.all((centers >= lo - margin) & (centers <= hi + margin), axis=1)
    phi = np.maximum(box_phi(centers, lo, hi), margin)
    vel = np.zeros((len(centers), 3))
    s = mesh_solid(centers[near], vertices, triangles, previous, fps, band, cutoff=margin)
    phi[near] = s.phi
    vel[near] = s.velocity
    return Solid(phi, vel, s.vertices, s.triangles)


class _Look:
    """The style look of a coupled run in the shape `compute_frame` reads from a StyleRun:
    `styles`, `pushout_iterations` and `wetness(groom, frame)` (the current look)."""

    def __init__(self, style_run, particles: int):
        self.styles = style_run.styles
        self.pushout_iterations = style_run.pushout_iterations
        self.value = np.zeros(particles, np.float64)

    def wetness(self, groom, frame: int, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            return self.value.astype(np.float32)
        np.copyto(out, self.value, casting="same_kind")
        return out


def _styles_cfg(spec) -> dict:
    cfg = dict(spec.body.extras.get("styles") or {})
    if "makers" not in cfg:
        raise KdsmError(f"scene '{spec.name}': body.extras['styles'] needs 'makers' (the dry, sagged, matted styles)")
    # The wetness comes from the water here; build_style_run wants a source, which is unused.
    cfg.setdefault("wetness", {"times": [0.0], "values": [0.0]})
    cfg.setdefault("speed", {"default": 1.0})  # the lag here is CouplingParams.look_speed
    return cfg


class CoupledRun:
    """The state of a coupled run: the KDSM, styles, dynamic KDSM, water, wetness and look.
    `step(frame)` advances one frame (in order) and returns what the frame outputs."""

    def __init__(self, scene: CoupledScene, water: bool = True):
        from kdsm.styles import build_style_run
        from kdsm.tetmesh import build_kdsm

        if scene.mode not in MODES:
            raise KdsmError(f"{scene.name}: mode: expected one of {', '.join(MODES)}, got {scene.mode!r}")
        scene.coupling.check()
        self.scene, self.with_water = scene, water
        spec, ws = scene.spec, scene.water
        self.body, self.groom = spec.body, spec.groom
        self.fps = float(ws.fps)
        if abs(self.fps - float(self.body.fps)) > 1e-9:
            raise KdsmError(f"{scene.name}: the water runs at {ws.fps} fps but the body at {self.body.fps}")
        t0 = time.perf_counter()
        builder = spec.build_kdsm
        if builder is not None:
            self.kdsm, self.embedding = builder(self.body, self.groom, cell_size=spec.kdsm_cell_size)
        else:
            self.kdsm, self.embedding = build_kdsm(self.body, self.groom, cell_size=spec.kdsm_cell_size)
        self.thickness = _thickness(self.body)
        style_run = build_style_run(_styles_cfg(spec), self.body, self.groom, self.kdsm, self.embedding,
                                    thickness=self.thickness)
        self.setup_s = time.perf_counter() - t0
        p = self.groom.particle_count
        self.look = _Look(style_run, p)
        self.ctx = FrameContext(body=self.body, groom=self.groom, kdsm=self.kdsm, embedding=self.embedding,
                                rest_lengths=self.groom.rest_lengths(), thickness=self.thickness, styles=self.look)
        c = scene.coupling
        widths = np.asarray(self.groom.widths, np.float32)
        self.radius = np.ascontiguousarray(0.5 * widths if c.hair_radius is None else np.full(p, c.hair_radius),
                                           np.float32)
        self.wetness = np.zeros(p, np.float64)
        self.phi_hair = np.full(p, np.inf)
        self.offsets = np.ascontiguousarray(self.groom.strand_offsets, np.uint32)
        self.tets = np.ascontiguousarray(self.kdsm.tets, np.uint32)
        self.hint = np.ascontiguousarray(self.embedding.tet, np.uint32)  # where to look for each segment first
        nv = self.kdsm.vertex_count
        self.mesh = None
        self.mesh_inputs = (np.zeros(nv), np.zeros(nv), np.zeros((nv, 3)))  # water mass, drag, flow
        self.prev_kdsm = None
        self.prev_body = None
        self.centers = cell_centers(ws.dims, ws.h, ws.origin)
        self.sim = make_sim(ws) if water else None
        self.body_tri = np.ascontiguousarray(self.body.triangles, np.uint32)
        self.frame_dt = 1.0 / self.fps
        # The frames whose preview is drawn, and the camera (kdsm.preview) that draws them.
        self.picks: set = set()
        self.camera = None
        self.first_frame = 0  # the water's initial state: no step
        self.hair_cfg = None
        self.hair_sim = None
        self.touching = np.zeros(self.groom.strand_count, bool)
        # The water's drag on the simulated strands for the next frame: rate (P,) 1/s, flow (P,3) m/s.
        self.strand_drag = (np.zeros(0), np.zeros((0, 3)))
        from kdsm import dynamics

        self.uses_mesh = dynamics.uses_mesh({"mode": scene.mode})
        if dynamics.uses_strands({"mode": scene.mode}):
            self.hair_cfg = dynamics.config(self.body.extras, scene.mode)

    # --- checkpoint (kdsm.checkpoint) ---

    def export(self) -> dict:
        """The checkpoint parts: every state the next frame reads (the engine handles'
        `state()`, wetness, look, the previous poses, the next dynamic KDSM inputs)."""
        em, drag, flow = self.mesh_inputs
        own = {"wetness": self.wetness, "look": self.look.value, "phi_hair": self.phi_hair,
               "touching": self.touching, "water_mass": em, "water_drag": drag, "water_flow": flow,
               "strand_drag_rate": self.strand_drag[0], "strand_drag_flow": self.strand_drag[1]}
        if self.prev_kdsm is not None:
            own["prev_kdsm"] = self.prev_kdsm
            own["prev_body"] = self.prev_body
        return {"coupled": own, "mesh": None if self.mesh is None else self.mesh.mesh.state(),
                "hair": None if self.hair_sim is None else self.hair_sim.sim.state(),
                "water": None if self.sim is None else self.sim.state()}

    def restore(self, ck) -> None:
        """Continues from checkpoint `ck` (taken by `export` of the same run): each simulation
        is made as at the start, without its preroll, and given the saved state."""
        own = ck.part("coupled")
        self.wetness, self.look.value, self.phi_hair = own["wetness"], own["look"], own["phi_hair"]
        self.touching = own["touching"]
        self.mesh_inputs = (own["water_mass"], own["water_drag"], own["water_flow"])
        self.strand_drag = (own["strand_drag_rate"], own["strand_drag_flow"])
        self.prev_kdsm, self.prev_body = own.get("prev_kdsm"), own.get("prev_body")
        if ck.part("mesh") is not None:
            self.mesh = checkpoint.restored_mesh(self.kdsm, self._mesh_cfg(), self.frame_dt, ck.part("mesh"))
        if ck.part("hair") is not None:
            self.hair_sim = checkpoint.restored_hair(self.groom, self.hair_cfg, ck.part("hair"))
        if ck.part("water") is not None:
            self.sim.set_state(ck.part("water"))

    # --- dynamic KDSM ---

    def _mesh_cfg(self) -> dict:
        return (self.body.extras.get("dynamics") or {}).get("mesh") or {}

    def _deform(self, frame: int, skinned: np.ndarray):
        from kdsm import dynamics

        self.mesh, x, stats = dynamics.follow(self.mesh, self.kdsm, self._mesh_cfg(), frame, skinned, self.frame_dt,
                                              self.mesh_inputs if self.mesh is not None else None)
        return x, stats

    # --- one frame ---

    def step(self, frame: int) -> dict:
        """Advances to `frame`: returns {"body", "hair", "kdsm" (positions), "primvars",
        "water_surface" ((V,3), (T,3)) or None, "stats"}."""
        ws, c = self.scene.water, self.scene.coupling
        hair_t, water_t = _Timer(), _Timer()
        deform = self._deform if self.uses_mesh else None
        body_v, hair, kdsm_v, st = compute_frame(self.ctx, frame, hair_t, deform)
        active = 0
        if self.hair_cfg is not None:
            from kdsm.dynamics import DynamicHair

            with hair_t.stage("strands"):
                if self.hair_sim is None:
                    self.hair_sim = DynamicHair(self.groom, self.hair_cfg, hair)
                else:
                    self.hair_sim.sim.set_triggered(self.touching)
                    self.hair_sim.sim.set_drag(*self.strand_drag)
                    hair, rep = self.hair_sim.step(frame, hair, self.frame_dt, body_v, self.body.triangles,
                                                   self.thickness)
                    active = int(rep["active_strands"])
            if not np.isfinite(hair).all():
                raise KdsmError(f"frame {frame}: the hair simulation produced non-finite positions")
        look_used = self.look.value.astype(np.float32)
        kv = np.ascontiguousarray(kdsm_v, np.float32)
        node_vel = np.zeros((len(kv), 3)) if self.prev_kdsm is None else (
            kv.astype(np.float64) - self.prev_kdsm) * self.fps
        hair = np.ascontiguousarray(hair, np.float32)
        stats = {"frame": frame}
        drag = None
        if self.sim is not None:
            with hair_t.stage("hair_to_water"):
                drag = _core.hair_water_drag(tuple(ws.dims), ws.h, tuple(ws.origin), kv, self.tets, hair, self.offsets,
                                             self.radius, float(c.hairs_per_strand), np.ascontiguousarray(node_vel),
                                             float(c.drag_k), self.hint)
            with water_t.stage("solid"):
                solid = body_solid(self.centers, body_v, self.body_tri, self.prev_body, self.fps, 2.5 * ws.h, ws.h)
                scene_solid = ws.solids(frame) if ws.solids else None
                if scene_solid is not None:
                    own = scene_solid.phi < solid.phi
                    solid.phi = np.where(own, scene_solid.phi, solid.phi)
                    solid.velocity[own] = scene_solid.velocity[own]
                self.sim.set_solid(np.ascontiguousarray(solid.phi, np.float64),
                                   np.ascontiguousarray(solid.velocity, np.float64))
                if c.drag_k > 0:
                    self.sim.set_forcing(drag_k=drag["drag_k"], drag_target=drag["drag_target"])
                else:
                    self.sim.set_forcing()
            with water_t.stage("water"):
                if frame == self.first_frame:
                    wst = {"substeps": 0, "pressure_iterations": 0, "max_divergence": 0.0,
                           "water_volume": self.sim.volume(), "particles": self.sim.particle_count}
                else:
                    wst = dict(self.sim.advance(self.frame_dt))
            with water_t.stage("surface"):
                surface = self.sim.surface()
            with hair_t.stage("water_to_hair"):
                phi = self.sim.phi()
                self.phi_hair = _core.sample_cells(tuple(ws.dims), ws.h, tuple(ws.origin), phi, hair, np.inf)
                if frame == self.first_frame and c.start_soaked:
                    self.wetness[self.phi_hair < 0] = 1.0
                self.wetness = _core.wetness_step(self.wetness, self.phi_hair, hair, self.offsets, self.frame_dt,
                                                  c.absorption, c.retention, c.drip, c.dry, c.diffusion)
                self.look.value = _core.wetness_look(self.look.value, self.wetness, self.phi_hair,
                                                     np.array([c.look_speed], np.float64), self.frame_dt)
                cell_v = np.ascontiguousarray(self.sim.cell_velocity(), np.float64)
                if self.uses_mesh:
                    self._mesh_inputs(kv, cell_v)
                if self.hair_cfg is not None:
                    self.touching = self._touching(ws.h)
                    if c.strand_rate() > 0:
                        self.strand_drag = _core.strand_water_drag(tuple(ws.dims), ws.h, tuple(ws.origin), phi, cell_v,
                                                                   hair, c.strand_rate())
            stats.update({
                "water_volume": float(wst["water_volume"]), "water_substeps": int(wst["substeps"]),
                "pressure_iterations": int(wst["pressure_iterations"]),
                "max_divergence": float(wst["max_divergence"]), "water_particles": int(wst["particles"]),
                "drag_cells": int(drag["drag_cells"]), "max_porosity": float(drag["porosity"].max(initial=0.0)),
                "hair_volume": float(drag["hair_volume"].sum()), "surface_triangles": int(len(surface[1])),
                **{k: float(v) for k, v in wst.items() if k.startswith("volume_")},
            })
        else:
            surface = None
            stats.update({"water_volume": 0.0, "drag_cells": 0})
        with hair_t.stage("primvars"):
            primvars = self.look.styles.attributes(look_used, self.groom)
            primvars["wetness"] = self.wetness.astype(np.float32)
        sub = self.phi_hair < 0
        starts = self.offsets[:-1].astype(np.int64)
        stats.update({
            "wet_particles": int((self.wetness > c.wet_threshold).sum()),
            "submerged_particles": int(sub.sum()),
            "wet_strands": int(np.logical_or.reduceat(sub, starts).sum()) if len(starts) else 0,
            "triggered_strands": int(self.touching.sum()),
            "active_strands": active,
            "strand_drag_particles": int((self.strand_drag[0] > 0).sum()),
            "wetness": {"mean": float(self.wetness.mean()), "max": float(self.wetness.max(initial=0.0))},
            "look": {"mean": float(look_used.mean()), "max": float(look_used.max(initial=0.0))},
            "max_length_error": st["max_length_error"], "max_penetration": st["max_penetration"],
            **{k: st[k] for k in ("mesh_substeps", "mesh_cg_iterations", "mesh_max_offset") if k in st},
        })
        self.prev_kdsm = kv.astype(np.float64)
        self.prev_body = np.asarray(body_v, np.float64)
        stats["time_s"] = {"hair": dict(hair_t.times), "water": dict(water_t.times)}
        return {"body": body_v, "hair": hair, "kdsm": kv, "primvars": primvars, "water_surface": surface,
                "stats": stats, "hair_timer": hair_t,
                "free_surface": None if surface is None else (lambda: self._free_surface(surface, solid.phi))}

    def frame(self, frame: int, run_dir: Path) -> dict:
        """The frame solver's frame (kdsm.sequence): `step(frame)`, then its layer, its
        preview when it is one of `picks` and its stats written into `run_dir`."""
        from kdsm.io.usd import write_frame_layer

        r = self.step(frame)
        st = r["stats"]
        if frame in self.picks:
            t1 = time.perf_counter()
            _preview(frame_png_path(run_dir, frame), self.camera, r, self.body.triangles, self.groom.strand_offsets)
            st["time_s"]["preview"] = time.perf_counter() - t1
        with r["hair_timer"].stage("write_usd"):
            write_frame_layer(frame_layer_path(run_dir, frame), frame, body_vertices=r["body"], hair_points=r["hair"],
                              widths=r["primvars"]["widths"], kdsm_vertices=r["kdsm"], primvars=r["primvars"],
                              wetness=r["primvars"]["wetness"], water=r["water_surface"])
        st["time_s"]["hair"] = dict(r["hair_timer"].times)
        st["hair_s"] = float(sum(st["time_s"]["hair"].values()))
        st["water_s"] = float(sum(st["time_s"]["water"].values()))
        write_json(frame_stats_path(run_dir, frame), st)
        return st

    def _free_surface(self, surface, solid_phi: np.ndarray) -> np.ndarray:
        """(T,) bool: the water surface triangles away (by half a cell) from the solids and the
        side and bottom walls: the free surface, for previews (the rest would hide the body)."""
        ws = self.scene.water
        v, t = surface
        centroid = np.ascontiguousarray(np.asarray(v, np.float64)[np.asarray(t, np.int64)].mean(axis=1), np.float32)
        s = _core.sample_cells(tuple(ws.dims), ws.h, tuple(ws.origin), np.ascontiguousarray(solid_phi, np.float64),
                               centroid, np.inf)
        lo = np.asarray(ws.origin) + 0.5 * ws.h
        hi = np.asarray(ws.origin) + ws.h * (np.asarray(ws.dims) - 0.5)
        inside = np.all(centroid > lo, axis=1) & np.all(centroid[:, [0, 2]] < hi[[0, 2]], axis=1)
        return (s > 0.5 * ws.h) & inside

    def _touching(self, band: float) -> np.ndarray:
        """(S,) bool: strands with a particle within `band` m of the water surface, at most
        `max_active` of them (the closest to it), to be activated for individual simulation."""
        starts = self.offsets[:-1].astype(np.int64)
        if not len(starts):
            return np.zeros(0, bool)
        near = np.minimum.reduceat(np.abs(self.phi_hair), starts)
        out = near < band
        cap = self.hair_cfg.get("max_active")
        if cap is not None and out.sum() > cap:
            keep = np.argsort(near, kind="stable")[:int(cap)]
            out = np.zeros_like(out)
            out[keep] = True
        return out

    def _mesh_inputs(self, kdsm_v: np.ndarray, cell_velocity: np.ndarray) -> None:
        """The dynamic KDSM's next-frame water mass (V,) kg, drag (V,) N·s/m and flow (V,3) m/s
        from the water's `cell_velocity` (cells, 3) m/s."""
        ws, c = self.scene.water, self.scene.coupling
        emb = self.embedding
        sub = (self.phi_hair < 0).astype(np.float64)
        retained = self.wetness * (1.0 - sub)
        nv = self.kdsm.vertex_count
        wet_sum, weight = _core.gather_at_vertices(nv, self.tets, emb.tet, emb.bary, retained)
        sub_sum, _ = _core.gather_at_vertices(nv, self.tets, emb.tet, emb.bary, sub)
        share = np.divide(wet_sum, weight, out=np.zeros(nv), where=weight > 0)
        sub_share = np.divide(sub_sum, weight, out=np.zeros(nv), where=weight > 0)
        base = self.mesh.mass
        water_mass = c.water_ratio * base * share
        drag = c.water_drag * (base + water_mass) * sub_share
        flow = _core.sample_cell_vectors(tuple(ws.dims), ws.h, tuple(ws.origin), cell_velocity, kdsm_v)
        self.mesh_inputs = (water_mass, drag, np.ascontiguousarray(flow, np.float64))


def _thickness(body) -> float:
    """Hair-to-skin distance a coupled run's pushout keeps, m."""
    return 1e-3 * body.size()


def _identity(scene: CoupledScene, water: bool, frames: int, previews: int, width: int, height: int) -> dict:
    """What makes two coupled runs the same: the kinematic pipeline's identity of the body,
    groom and settings (kdsm.pipeline) plus the water, coupling, styles and dynamics, and the
    frame count (the previews and their camera are chosen over it)."""
    from kdsm.pipeline import RunOptions, _identity as hair_identity

    spec = scene.spec
    ident = hair_identity(scene.name, spec.body, spec.groom, spec.kdsm_cell_size, _thickness(spec.body),
                          RunOptions(mode=scene.mode, preview=previews > 0, width=width, height=height))
    extras = spec.body.extras or {}
    ident.update({"run": "coupled", "water": water, "frames": frames, "previews": previews,
                  "coupling": checkpoint.describe(scene.coupling), "water_scene": checkpoint.describe(scene.water),
                  "styles": checkpoint.describe(extras.get("styles")),
                  "dynamics": checkpoint.describe(extras.get("dynamics")),
                  "build_kdsm": checkpoint.describe(spec.build_kdsm)})
    return json.loads(json.dumps(ident))


def _preview(path: Path, camera: dict, r: dict, body_triangles: np.ndarray, strand_offsets: np.ndarray) -> None:
    """A preview PNG of one frame: the body, the hair in its (wet) look, the water drawn as
    water (its whole surface: where a view ray enters it sets what is seen through it), over
    the tank it fills."""
    from kdsm import preview

    water = None
    if r["water_surface"] is not None and len(r["water_surface"][1]):
        wv, _ = water = r["water_surface"]
        if preview.GROUND_KEY not in camera:
            camera = {**camera, preview.GROUND_KEY: preview.tank_of_water(wv, camera["eye"])}
    pv = r["primvars"]
    image = preview.render_frame(camera, r["body"], body_triangles, r["hair"], strand_offsets,
                                 colors=pv["colour"], specular=pv["specular"], roughness=pv["roughness"],
                                 water=water)
    preview.write_png(path, image)


def run_coupled(scene: CoupledScene, out_dir, frames: int | None = None, water: bool = True,
                previews: int = 0, width: int = 960, height: int = 540, overwrite: bool = False) -> dict:
    """Runs `scene` for its first `frames` frames (default all) into the run directory
    `out_dir` (see the module doc). A directory holding the same run continues after its
    checkpoint; one holding another run is refused unless `overwrite`. `water=False` runs
    the same hair stages without water (dry, for comparison). `previews` frames, evenly
    spaced, also go to `preview_NNNN.png` (`width` x `height`). Returns the stats."""
    from kdsm.io.usd import write_clip_stage, write_rest_layer
    from kdsm.pipeline import _prepare_run_dir, _progress, _write_velocities

    total = min(scene.water.frames, scene.spec.body.frame_count)
    n = total if frames is None else min(int(frames), total)
    if n < 1:
        raise KdsmError(f"{scene.name}: --frames: expected at least 1 frame")
    run_dir = Path(out_dir)
    _prepare_run_dir(run_dir, _identity(scene, water, n, previews, width, height), overwrite)
    t0 = time.perf_counter()
    run = CoupledRun(scene, water=water)
    body, groom, kdsm = run.body, run.groom, run.kdsm
    rest = run_dir / "rest.usdc"
    if not rest.exists():
        zeros = np.zeros(groom.particle_count, np.float32)
        write_rest_layer(rest, body_vertices=body.rest_vertices, triangles=body.triangles, hair_points=groom.points,
                         strand_offsets=groom.strand_offsets, widths=groom.widths, kdsm_vertices=kdsm.vertices,
                         tets=kdsm.tets, water=water,
                         primvars={**groom.attributes, **run.look.styles.attributes(zeros, groom), "wetness": zeros})
    picks = sorted({int(round(i * (n - 1) / max(previews - 1, 1))) for i in range(previews)}) if previews else []
    camera = None
    if picks:
        from kdsm import preview
        from kdsm.kinematic import skin_body

        boxes = np.array([[skin_body(body, f).min(axis=0), skin_body(body, f).max(axis=0)] for f in (0, n - 1)])
        ws = scene.water
        top = np.asarray(ws.origin) + ws.h * np.asarray(ws.dims)
        lo = np.maximum(boxes[:, 0].min(axis=0) - 0.3, ws.origin)
        hi = np.minimum(boxes[:, 1].max(axis=0) + 0.3, top)
        camera = preview.frame_camera(lo, hi, width, height)
    all_frames = list(range(n))
    run.picks, run.camera = set(picks), camera
    progress = _progress(n, scene.name)
    try:
        run_in_order(run_dir, run, all_frames, run.fps, on_done=lambda st: progress.advance(
            st["frame"] + 1, f"water {st['water_volume']:.4f} m³, {st['wet_particles']:,} wet particles"))
    finally:
        progress.close()
    _write_velocities(run_dir, all_frames, run.fps)
    write_clip_stage(run_dir / "scene.usdc", frame_layers(run_dir, all_frames), fps=run.fps,
                     velocity_layers=frame_layers(run_dir, all_frames, velocity_layer_path))
    for f in picks:
        dst = run_dir / f"preview_{f:04d}.png"
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(frame_png_path(run_dir, f), tmp)
        os.replace(tmp, dst)
    stats = {
        "scene": scene.name,
        "water": water,
        "mode": scene.mode,
        "counts": {"particles": groom.particle_count, "strands": groom.strand_count,
                   "kdsm_vertices": kdsm.vertex_count, "kdsm_tets": kdsm.tet_count},
        "grid": {"dims": list(scene.water.dims), "h": scene.water.h, "origin": list(scene.water.origin)},
        "coupling": asdict(scene.coupling),
        "time_s": {"setup": run.setup_s, "total": time.perf_counter() - t0},
        "frames": [json.loads(frame_stats_path(run_dir, f).read_text()) for f in all_frames],
    }
    write_json(run_dir / "stats.json", stats)
    return stats


def summary(stats: dict, out) -> str:
    """One line about a coupled run."""
    fr = stats["frames"]
    later = fr[1:] or fr
    hair = sum(f["hair_s"] for f in later) / len(later)
    water = sum(f["water_s"] for f in later) / len(later)
    c = stats["counts"]
    return (f"{stats['scene']}: {c['strands']:,} strands / {c['particles']:,} particles, grid "
            f"{'x'.join(map(str, stats['grid']['dims']))} (h {stats['grid']['h']} m), {len(fr)} frames; "
            f"hair {hair:.2f} s/frame, water {water:.2f} s/frame; wet particles {fr[-1]['wet_particles']:,}, "
            f"water volume {fr[0]['water_volume']:.4f} -> {fr[-1]['water_volume']:.4f} m³ -> {out}")
