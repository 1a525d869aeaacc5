"""One frame of a kinematic run: computed from the run's static context alone, written as
its own files, so frames can run in any order, on any worker, and resume after a crash.

A frame's files in `RUN/frames/`: `NNNN.usdc` (time samples of that frame), `NNNN.png`
(preview, when enabled) and `NNNN.json` (its stats). The JSON is written last, each file
through a temporary name and a rename: a frame is complete exactly when its JSON exists.
A time-dependent run (`run_dynamic_frames`) also writes, after each frame's JSON, the
simulations' state to `RUN/checkpoint.npz` (kdsm.checkpoint), from which a rerun continues.
"""
from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.kinematic import kinematic_step, skin_body
from kdsm.tetmesh import Embedding, Kdsm, skin_kdsm


@dataclass
class FrameContext:
    """Everything a frame needs, sent once to each worker.

    thickness   hair-to-skin distance kept by pushout, m
    kdsm_phi    the body's distance at the reference KDSM vertices (V,) m for the KDSM
                pushout, None for the exact one
    camera      preview camera of each frame, {frame: camera dict} (None: no preview)
    """

    body: Body
    groom: Groom
    kdsm: Kdsm
    embedding: Embedding
    rest_lengths: np.ndarray
    thickness: float
    repair: bool = True
    camera: dict[int, dict] | None = None
    styles: object | None = None  # kdsm.styles.StyleRun: blendshape hair instead of one embedding
    kdsm_phi: np.ndarray | None = None

    def __getstate__(self):
        # The per-process output buffers stay in the process that made them.
        return {k: v for k, v in self.__dict__.items() if k != "_buffers"}

    def buffers(self) -> dict:
        """This process's per-frame output buffers (see `compute_frame`)."""
        return self.__dict__.setdefault("_buffers", {})

    def __setstate__(self, state):
        # Serializers (Dask's among them) may hand arrays back unaligned; the engine reads
        # arrays in place, so realign them once here rather than copying every frame.
        self.__dict__.update({k: _aligned(v) for k, v in state.items()})


def _aligned(obj):
    """`obj` with every numpy array in it (through dataclasses and dicts) C-contiguous and aligned."""
    import dataclasses

    if isinstance(obj, np.ndarray):
        return np.require(obj, requirements=["C", "A"])
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            setattr(obj, f.name, _aligned(getattr(obj, f.name)))
        return obj
    if isinstance(obj, dict):
        return {k: _aligned(v) for k, v in obj.items()}
    return obj


def frame_stem(frame: int) -> str:
    return f"{frame:04d}"


def frame_stats_path(run_dir: Path, frame: int) -> Path:
    return Path(run_dir) / "frames" / f"{frame_stem(frame)}.json"


def frame_layer_path(run_dir: Path, frame: int) -> Path:
    return Path(run_dir) / "frames" / f"{frame_stem(frame)}.usdc"


def velocity_layer_path(run_dir: Path, frame: int) -> Path:
    return Path(run_dir) / "frames" / f"{frame_stem(frame)}.velocities.usdc"


def frame_png_path(run_dir: Path, frame: int) -> Path:
    return Path(run_dir) / "frames" / f"{frame_stem(frame)}.png"


def frame_layers(run_dir: Path, frames, path_of=frame_layer_path) -> list[tuple[int, str]]:
    """(frame, layer path relative to `run_dir`) of `frames`, for `write_clip_stage`; `path_of`
    names each frame's layer (`frame_layer_path`, `velocity_layer_path`)."""
    return [(f, f"frames/{path_of(run_dir, f).name}") for f in frames]


def is_complete(run_dir: Path, frame: int) -> bool:
    """Whether every file of `frame` was written (its stats JSON, written last, exists)."""
    return frame_stats_path(run_dir, frame).exists()


def write_json(path: Path, data) -> None:
    """Writes JSON through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=float))  # default: numpy scalars
    os.replace(tmp, path)


class _Timer:
    def __init__(self):
        self.times: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - t0


def _buffer(buffers: dict | None, name: str, shape: tuple[int, ...]) -> np.ndarray | None:
    """The float32 output buffer `name` of `shape` from `buffers` (made on first use), or None."""
    if buffers is None:
        return None
    b = buffers.get(name)
    if b is None or b.shape != shape:
        b = buffers[name] = np.empty(shape, np.float32)
    return b


def compute_frame(ctx: FrameContext, frame: int, timer: _Timer | None = None, deform=None, buffers: dict | None = None):
    """(body_vertices, hair, kdsm_vertices, stats) of `frame`: skinning, repair, kinematic step.

    `deform(frame, skinned (V,3)) -> (vertices (V,3), stats dict)`, when given, replaces the
    skinned KDSM the hair is reconstructed through (the dynamic KDSM); its stats join the frame's.
    `buffers` (`ctx.buffers()`): the hair and wetness are written into arrays kept there from
    frame to frame (hundreds of MB at production scale, which the kernel would otherwise zero
    afresh every frame), so they are valid until the next call with the same buffers.
    """
    t = timer or _Timer()
    with t.stage("skin_body"):
        body_vertices = skin_body(ctx.body, frame)
    with t.stage("skin_kdsm"):
        sk = skin_kdsm(ctx.kdsm, ctx.body, frame, repair=ctx.repair)
    kdsm_vertices, extra = sk.vertices, {}
    if deform is not None:
        with t.stage("dynamic_mesh"):
            kdsm_vertices, extra = deform(frame, sk.vertices)
    p = ctx.groom.particle_count
    if ctx.styles is not None:
        from kdsm.kinematic import KinematicReport

        with t.stage("wetness"):
            wet = ctx.styles.wetness(ctx.groom, frame, out=_buffer(buffers, "wetness", (p,)))
        with t.stage("styles"):
            hair, rep = ctx.styles.styles.blend(kdsm_vertices, ctx.kdsm, ctx.groom, wet, body_vertices, ctx.body,
                                                thickness=ctx.thickness,
                                                pushout_iterations=ctx.styles.pushout_iterations,
                                                kdsm_phi=ctx.kdsm_phi, out=_buffer(buffers, "hair", (p, 3)))
        report = KinematicReport.of(rep)
    else:
        with t.stage("kinematic"):
            hair, report = kinematic_step(kdsm_vertices, ctx.kdsm, ctx.embedding, ctx.groom, body_vertices, ctx.body,
                                          thickness=ctx.thickness, rest_lengths=ctx.rest_lengths,
                                          kdsm_phi=ctx.kdsm_phi,
                                          out=_buffer(buffers, "hair", (p, 3)))
    if not np.isfinite(hair).all():
        raise KdsmError(f"frame {frame}: the kinematic step produced non-finite positions")
    stats = {
        "frame": frame,
        "time_s": t.times,
        "max_length_error": report.max_length_error,
        "max_penetration": report.max_penetration,
        "pushed_particles": report.pushed,
        "stuck_particles": report.stuck,
        "buried_roots": report.buried_roots,
        "buried_particles": report.buried_particles,
        "buried_triangles": report.buried_triangles,
        "outside_kdsm": int(ctx.embedding.outside),
        "inverted_tets_skinned": sk.inverted_skinned,
        "inverted_tets_repaired": sk.inverted_repaired,
        "inverted_tets_left": sk.inverted_left,
        **extra,
    }
    if ctx.styles is not None:
        stats["wetness"] = {"mean": float(wet.mean()), "max": float(wet.max())}
        ctx.styles.last = (frame, wet)  # the frame's look, for its primvars
    return body_vertices, hair, kdsm_vertices, stats


def write_frame(ctx: FrameContext, run_dir: Path, frame: int, body_vertices, hair, kdsm_vertices, stats: dict,
                timer: _Timer, buffers: dict | None = None) -> dict:
    """Writes a computed frame's layer, preview and (last) stats into `run_dir/frames`; the
    style primvars go through `buffers` as in `compute_frame`."""
    from kdsm.io.usd import write_frame_layer

    primvars = None
    if ctx.styles is not None:
        last = getattr(ctx.styles, "last", None)
        wet = last[1] if last is not None and last[0] == frame else ctx.styles.wetness(ctx.groom, frame)
        p = ctx.groom.particle_count
        out = None if buffers is None else {"colour": _buffer(buffers, "colour", (p, 3)),
                                            **{k: _buffer(buffers, k, (p,)) for k in ("specular", "roughness", "widths")}}
        primvars = ctx.styles.styles.attributes(wet, ctx.groom, out=out)
    with timer.stage("write_usd"):
        write_frame_layer(frame_layer_path(run_dir, frame), frame, body_vertices=body_vertices, hair_points=hair,
                          widths=ctx.groom.widths if primvars is None else primvars["widths"],
                          kdsm_vertices=kdsm_vertices, primvars=primvars,
                          wetness=None if primvars is None else wet)
    if ctx.camera is not None:
        from kdsm import preview

        with timer.stage("preview"):
            look = {} if primvars is None else dict(colors=primvars["colour"], specular=primvars["specular"],
                                                    roughness=primvars["roughness"])
            image = preview.render_frame(ctx.camera[frame], body_vertices, ctx.body.triangles, hair,
                                         ctx.groom.strand_offsets, **look)
            preview.write_png(frame_png_path(run_dir, frame), image)
    stats["time_s"] = timer.times
    write_json(frame_stats_path(run_dir, frame), stats)
    return stats


def run_frame(ctx: FrameContext, run_dir: str | os.PathLike, frame: int) -> dict:
    """Computes `frame` and writes its files into `run_dir/frames`; returns its stats.
    The unit of work of every executor (serial, local pool, Dask)."""
    t = _Timer()
    buffers = ctx.buffers()
    body_vertices, hair, kdsm_vertices, stats = compute_frame(ctx, frame, t, buffers=buffers)
    return write_frame(ctx, Path(run_dir), frame, body_vertices, hair, kdsm_vertices, stats, t, buffers)


class DynamicState:
    """The simulations of a time-dependent run between frames: the dynamic KDSM
    (kdsm.dynamics.DynamicKdsm) and the individual hairs (kdsm.dynamics.DynamicHair), None
    until the run's first frame starts them at rest."""

    def __init__(self):
        self.mesh = None
        self.hair = None

    def export(self) -> dict:
        """The checkpoint parts (see kdsm.checkpoint): the engine handles' `state()`."""
        return {"mesh": None if self.mesh is None else self.mesh.mesh.state(),
                "hair": None if self.hair is None else self.hair.sim.state()}

    def restore(self, ck, ctx: FrameContext, cfg: dict) -> None:
        """Restarts the simulations of `cfg` from checkpoint `ck`: each is made as at the run's
        start (its preroll skipped: the state replaces it) and given the saved state."""
        from kdsm.checkpoint import restored_hair, restored_mesh

        if ck.part("mesh") is not None:
            self.mesh = restored_mesh(ctx.kdsm, cfg["mesh"], 1.0 / ctx.body.fps, ck.part("mesh"))
        if ck.part("hair") is not None:
            self.hair = restored_hair(ctx.groom, cfg, ck.part("hair"))


def _kinematic_target(ctx: FrameContext, target: np.ndarray, skinned: np.ndarray | None, blend,
                      body_vertices: np.ndarray) -> np.ndarray:
    """The KDSM target of the root-to-tip blend: the hair of the skinned KDSM. Without a
    dynamic KDSM (`skinned` None) that is the strands' target; with one it takes a kinematic
    step through the skinned KDSM, skipped when no particle weighs it."""
    if skinned is None or not blend.needs_kinematic:
        return target
    hair, _ = kinematic_step(skinned, ctx.kdsm, ctx.embedding, ctx.groom, body_vertices, ctx.body,
                             thickness=ctx.thickness, rest_lengths=ctx.rest_lengths, kdsm_phi=ctx.kdsm_phi)
    return hair


class DynamicHairSolver:
    """The frame solver of a time-dependent hair run (kdsm.sequence): in the dynamic-mesh
    modes the skinned KDSM drives the dynamic KDSM, through which the hair is reconstructed
    (and, written out as the frame's KDSM); in the strand modes that hair is the target of the
    hair simulation. Both simulations start at rest on the first frame (unless restored from a
    checkpoint) and carry their state to the next, in `state` (a DynamicState)."""

    def __init__(self, ctx: FrameContext, cfg: dict, state: DynamicState | None = None):
        self.ctx, self.cfg = ctx, cfg
        self.state = state if state is not None else DynamicState()
        self.dt = 1.0 / ctx.body.fps
        self.blend = None
        if cfg.get("blend"):
            from kdsm.blend import RootTipBlend

            self.blend = RootTipBlend(ctx.groom, ctx.rest_lengths, cfg["blend"])

    def export(self) -> dict:
        return self.state.export()

    def restore(self, ck) -> None:
        self.state.restore(ck, self.ctx, self.cfg)

    def compute(self, f: int):
        """Frame `f` (the next in order): (body_vertices, hair, kdsm_vertices, stats, timer)."""
        from kdsm import dynamics

        ctx, cfg, state, dt = self.ctx, self.cfg, self.state, self.dt
        skinned_kdsm = {}

        def deform(frame, skinned):
            skinned_kdsm[frame] = skinned  # the KDSM target of the root-to-tip blend
            state.mesh, x, stats = dynamics.follow(state.mesh, ctx.kdsm, cfg["mesh"], frame, skinned, dt)
            return x, stats

        t = _Timer()
        body_vertices, hair, kdsm_vertices, stats = compute_frame(ctx, f, t, deform if dynamics.uses_mesh(cfg) else None)
        target = hair  # the hair the KDSM (dynamic in the mesh modes) carries: the strands' target
        report = {"active_strands": 0, "substeps": 0, "max_penetration": 0.0}
        if dynamics.uses_strands(cfg):
            with t.stage("dynamics"):
                if state.hair is None:
                    state.hair = dynamics.DynamicHair(ctx.groom, cfg, hair)
                else:
                    hair, report = state.hair.step(f, hair, dt, body_vertices, ctx.body.triangles, ctx.thickness)
            if not np.isfinite(hair).all():
                raise KdsmError(f"frame {f}: the hair simulation produced non-finite positions")
        stats.update({
            "active_strands": int(report["active_strands"]),
            "substeps": int(report["substeps"]),
            "collision_depth_corrected": float(report["max_penetration"]),
        })
        if self.blend is not None:
            with t.stage("root_tip_blend"):
                hair = self.blend.apply(_kinematic_target(ctx, target, skinned_kdsm.pop(f, None), self.blend,
                                                          body_vertices), target, hair)
        return body_vertices, hair, kdsm_vertices, stats, t

    def frame(self, f: int, run_dir: Path) -> dict:
        """Computes frame `f` and writes its layer, preview and stats into `run_dir`."""
        return write_frame(self.ctx, run_dir, f, *self.compute(f))


def dynamic_frames(ctx: FrameContext, frames: list[int], cfg: dict, state: DynamicState | None = None):
    """A time-dependent run's frames (DynamicHairSolver), in order in this process, nothing
    written: yields (frame, body_vertices, hair, kdsm_vertices, stats, timer) per frame."""
    solver = DynamicHairSolver(ctx, cfg, state)
    for f in frames:
        yield (f, *solver.compute(f))


def run_dynamic_frames(ctx: FrameContext, run_dir: str | os.PathLike, frames: list[int], cfg: dict,
                       on_done=None) -> list[dict]:
    """A time-dependent hair run over consecutive `frames` in `run_dir` (kdsm.sequence): each
    frame written as it is computed, then `scene.usdc` of the frames so far and a checkpoint;
    a run directory holding a checkpoint of the same run continues after its frame. Returns
    the stats of the frames computed here."""
    from kdsm.sequence import run_in_order

    return run_in_order(run_dir, DynamicHairSolver(ctx, cfg), frames, ctx.body.fps, on_done)
