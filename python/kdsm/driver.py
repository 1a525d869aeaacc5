"""The run driver: a validated scene file (kdsm.scene.SceneFile) turned into the run it
describes, for every mode and section (docs/design.md, "The run driver").

    scene file -> SceneFile (validated) -> Job (what runs: a hair run, a coupled hair-in-water
    run or a hairless water run) -> the run directory

What a scene file asks for decides the frame solver:
    [water], no body               water alone (its duration and fps)  (kdsm.water.run_water)
    [water], no hair (+ [hairless]) water run, the body a moving solid (with hairless KDSM drag)
                                                                       (kdsm.water.run_water)
    [water] (+ [styles], [coupling]) coupled hair-in-water run         (kdsm.coupling.run_coupled)
    otherwise                      hair run: kinematic, styles, dynamic (kdsm.pipeline.run)
A body comes from a file ([body] file, kdsm.inputs), a built-in body ([body] builtin,
kdsm.scenes.bodies, with or without its fur) or a built-in procedural scene ([scene] builtin,
kdsm.scenes); the stage sections are the same for all three. The tank's other solids
([[water.solids]], kdsm.water_solids) and pours ([[water.sources]]) come with [water]; in
a run without hair, [scene] scale multiplies the water grid's resolution.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kdsm.errors import KdsmError
from kdsm.scene import SceneFile

from kdsm.modes import COUPLED_MODES, DYNAMIC_MODES


@dataclass
class Job:
    """A run ready to go: `kind` "hair", "coupled" or "water"; `spec` the SceneSpec (body,
    groom, KDSM cell size and builder); `scene` the CoupledScene or WaterScene; `forcing`
    and `extra_stats` of a water run."""

    kind: str
    name: str
    spec: object
    scene: object | None = None
    forcing: object | None = None
    extra_stats: dict = field(default_factory=dict)


def _spec(sf: SceneFile):
    """The body and groom: a built-in scene, a built-in body or a file body."""
    from kdsm import scenes
    from kdsm.scenes import bodies

    if sf.builtin is not None:
        return scenes.build(sf.builtin, scale=sf.scale, seed=sf.seed)
    from kdsm.inputs import kdsm_builder, load_groom, load_inputs

    if sf.body_builtin is not None:
        # [groom] or [groom.generate] replaces the body's own fur; body.fur = false drops it.
        own_fur = sf.body_fur and sf.groom is None and sf.generate is None
        spec = bodies.build(sf.body_builtin, scale=sf.scale, seed=sf.seed, frames=sf.body_frames,
                            motion=sf.motion, fur=own_fur)
        if sf.groom is not None or sf.generate is not None:
            spec.groom = load_groom(sf, spec.body)
        spec.name = sf.name or sf.path.stem
        if sf.kdsm_box or sf.tet_mesh is not None:
            spec.build_kdsm = kdsm_builder(sf)
        return spec
    return load_inputs(sf)


def _set_dynamics(sf: SceneFile, spec, mode: str) -> None:
    """[hair]'s dynamics as the body's: settings of one mode run in any, so a scene file's
    body can be rerun in another; [hair.blend] and the region selection come with them."""
    from kdsm.dynamics import region_strands

    d = {**sf.dynamics, "mode": mode, "modes": DYNAMIC_MODES, "blend": sf.blend, "colliders": sf.colliders}
    regions = d.pop("simulate_regions")
    if regions:
        try:
            d["simulated_strands"] = region_strands(spec.body, spec.groom, regions)
        except KdsmError as e:
            raise KdsmError(f"{sf.path}: {e}") from None
    spec.body.extras["dynamics"] = d


def _stage_extras(sf: SceneFile, spec) -> None:
    """The scene file's [hair] dynamics and [styles] as the body's stage settings."""
    extras = spec.body.extras
    mode = sf.hair_mode
    if mode in DYNAMIC_MODES and (sf.builtin is None or "dynamics" not in extras):
        _set_dynamics(sf, spec, mode)
    if sf.styles is not None:
        extras["styles"] = {k: v for k, v in sf.styles.items() if k != "from_water"}
        if "regions" in extras["styles"]:
            # The regions on this body, before anything runs (a region matching no joint is an error).
            from kdsm.styles import strand_regions

            r = extras["styles"]["regions"]
            try:
                which = strand_regions(spec.body, spec.groom, list(r["keys"]))
            except KdsmError as e:
                raise KdsmError(f"{sf.path}: {e}") from None
            extras["styles"]["regions"] = {**r, "strand_region": which}


def _water_scene(sf: SceneFile, name: str, frames: int, fps: float, body=None, w: dict | None = None):
    """The kdsm.water.WaterScene of the [water] section `w` (default sf.water): the tank's
    grid, still water up to `fill`, the released `columns`, the [[water.sources]] and, as
    `solids(frame)`, the [[water.solids]] with `body(frame)` (a Solid) among them."""
    from kdsm.water import WaterScene, box_phi, cell_centers
    from kdsm.water_solids import TankSolids, from_section

    w = sf.water if w is None else w
    lo, _ = w["box"]
    c = cell_centers(w["dims"], w["cell_size"], lo)
    phi = np.full(len(c), np.inf)
    if w["fill"] is not None:
        phi = np.minimum(phi, c[:, 1] - w["fill"])
    for box in w["columns"]:
        phi = np.minimum(phi, box_phi(c, *box))
    items = from_section(w["solids"])
    solids = TankSolids(items, c, float(w["cell_size"]), fps, body) if items or body is not None else None
    sources = tuple({k: (list(v) if isinstance(v, tuple) else v) for k, v in src.items()} for src in w["sources"])
    return WaterScene(name=name, dims=tuple(w["dims"]), h=float(w["cell_size"]), origin=tuple(lo),
                      walls=tuple(w["walls"]), phi=phi, frames=frames, fps=fps, solids=solids, sources=sources,
                      params=dict(max_substeps=int(w["max_substeps"]), volume_correction=bool(w["volume_correction"])))


def _hairless_grid(sf: SceneFile) -> dict:
    """[water] of a run without hair at [scene] scale: the grid's resolution multiplied by it."""
    from kdsm.sections import check_grid

    w = sf.water
    if sf.scale == 1.0:
        return w
    dims = check_grid(sf.path, "scene.scale", w["box"], w["cell_size"] / sf.scale)
    return {**regrid(w, w["cell_size"] / sf.scale), "dims": dims}


def has_hair(sf: SceneFile) -> bool:
    """Whether the run has hair: a built-in scene, a groom, or a built-in body's fur (not with
    body.fur = false or [hairless]); a body without hair is a solid in [water]."""
    if sf.hairless is not None:
        return False
    return sf.builtin is not None or sf.groom is not None or sf.generate is not None or (
        sf.body_builtin is not None and sf.body_fur)


def _water_only(sf: SceneFile) -> Job:
    """A scene file without a [body]: water alone, `duration` s at `fps`."""
    w = sf.water
    fps = 24.0 if w["fps"] is None else w["fps"]
    name = sf.name or sf.path.stem
    scene = _water_scene(sf, name, int(round(w["duration"] * fps)) + 1, fps, w=_hairless_grid(sf))
    return Job("water", name, None, scene)


def _coupled(sf: SceneFile, spec) -> Job:
    from kdsm.coupling import CoupledScene, CouplingParams

    c = dict(sf.coupling or {})
    if c.get("hairs_per_strand") is None:
        # A built-in body's fur at `scale` stands for 1/scale hairs a strand.
        c["hairs_per_strand"] = 1.0 / sf.scale if sf.body_builtin or sf.builtin else 1.0
    mode = sf.hair_mode or "kinematic"
    if mode not in COUPLED_MODES:
        raise KdsmError(f"{sf.path}: hair.mode: a hair-in-water run's hair is one of {', '.join(COUPLED_MODES)}, "
                        f"found {mode!r}")
    if mode != "kinematic":
        _set_dynamics(sf, spec, mode)
    name = sf.name or sf.path.stem
    water = _water_scene(sf, name, spec.body.frame_count, spec.body.fps)
    scene = CoupledScene(name=name, spec=spec, water=water, coupling=CouplingParams(**c), mode=mode,
                         description=f"scene file {sf.path.name}")
    return Job("coupled", name, spec, scene)


def _body_in_water(sf: SceneFile, spec) -> Job:
    """A body without hair in [water]: the body a moving solid, and with [hairless] its KDSM's
    drag on the water."""
    from kdsm.coupling import body_solid
    from kdsm.hairless import DragForcing, DragSettings, HairlessKdsm, Keys
    from kdsm.kinematic import skin_body
    from kdsm.water import cell_centers

    body = spec.body
    w, hl = _hairless_grid(sf), sf.hairless
    name = sf.name or sf.path.stem
    c = cell_centers(w["dims"], w["cell_size"], w["box"][0])
    tri = np.ascontiguousarray(body.triangles, np.uint32)
    h = float(w["cell_size"])

    def body_at(f: int) -> np.ndarray:
        return np.asarray(skin_body(body, int(np.clip(f, 0, body.frame_count - 1))), np.float32)

    def solids(f: int):
        return body_solid(c, body_at(f), tri, body_at(f - 1) if f > 0 else None, body.fps, 2.5 * h, h)

    scene = _water_scene(sf, name, body.frame_count, body.fps, solids if w["body_solid"] else None, w=w)
    if hl is None:
        return Job("water", name, spec, scene)
    settings = DragSettings(Keys(*map(tuple, zip(*hl["strength"]))), Keys(*map(tuple, zip(*hl["enabled"])), True),
                            float(hl["width"]))
    off = all(v == 0 for _, v in hl["strength"]) or all(v < 0.5 for _, v in hl["enabled"])
    kdsm = None if off else HairlessKdsm.build(body, settings.width, hl["cell_size"])
    rest = w["fill"] if w["fill"] is not None else float(w["box"][0][1])
    forcing = DragForcing(kdsm, settings, scene, rest)
    extra = {"rest_level_m": rest, "drag": None if off else settings.describe()}
    if kdsm is not None:
        k = kdsm.kdsm
        extra["kdsm"] = {"vertices": k.vertex_count, "tets": k.tet_count, "cell_size_m": k.cell_size}
    return Job("water", name, spec, scene, forcing, extra)


def job(sf: SceneFile) -> Job:
    """The run `sf` describes (bodies and grooms loaded, sections applied)."""
    if sf.body is None and sf.builtin is None and sf.body_builtin is None:
        return _water_only(sf)
    spec = _spec(sf)
    if sf.hairless is not None or (sf.water is not None and spec.groom is None):
        return _body_in_water(sf, spec)
    _stage_extras(sf, spec)
    if sf.water is not None:
        return _coupled(sf, spec)
    return Job("hair", spec.name if sf.builtin else (sf.name or sf.path.stem), spec)


def frame_count(sf: SceneFile, total: int, frames: tuple[int | None, int | None] | None) -> int:
    """How many frames (from frame 0) a time-dependent water or coupled run computes: the
    scene file's [frames] end or the command line's A:B, which must start at 0."""
    start, stop = (frames if frames is not None else
                   (sf.start, None if sf.end is None else sf.end + 1))
    if start not in (None, 0):
        raise KdsmError(f"{sf.path}: frames.start: a water run is sequential in time from frame 0, found {start}")
    n = total if stop is None else min(stop, total)
    if n < 1:
        raise KdsmError(f"{sf.path}: frames.end: expected at least one frame, found {stop}")
    return n


def regrid(water: dict, cell_size: float) -> dict:
    """A validated [water] section at another `cell_size` (m), its box kept."""
    from kdsm.sections import grid_dims

    return {**water, "cell_size": float(cell_size), "dims": grid_dims(water["box"], cell_size)}
