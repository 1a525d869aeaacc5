"""The kinematic pipeline as named stages: build the KDSM and embedding once, then per
frame skin, repair, run the kinematic step and write the frame's own files; finally
assemble the stage, the stats and the preview movie.

Run directory:
    run.json              what the run is (a rerun with the same identity resumes)
    rest.usdc             the rest pose (topology, widths, defaults)
    styles.npz            a blendshape run's styles bound into the KDSM (reused on resume)
    frames/NNNN.usdc      one frame's time samples; NNNN.png its preview; NNNN.json its stats
    scene.usdc            the top-level stage: rest.usdc + the frames as value clips
    stats.json            counts, KDSM quality and every frame's stats
    preview.mp4, preview_NNNN.png
Every file is written through a temporary name and a rename; a frame is complete when its
JSON exists, so a run killed at any moment resumes from its complete frames.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.frames import (FrameContext, frame_layer_path, frame_png_path, frame_stats_path, is_complete,
                         run_dynamic_frames, velocity_layer_path, write_json)
from kdsm.groom import Groom
from kdsm.modes import PUSHOUTS
from kdsm.kinematic import skin_body
from kdsm.tetmesh import build_kdsm, kdsm_phi

log = logging.getLogger("kdsm")

RUN_FORMAT = 1
#: Pushout variants (RunOptions.pushout).


@dataclass
class RunOptions:
    """How a run is carried out.

    frames         frame indices to compute (default: the whole animation)
    cell_size      KDSM lattice cube edge, m (default from the body and hair)
    thickness      hair-to-skin distance kept by pushout, m (default 1e-3 x body size)
    repair         run inversion repair on the skinned KDSM
    preview        write preview.mp4 and preview_NNNN.png
    preview_pngs   how many frames also go to preview_NNNN.png
    width, height  preview size, pixels
    workers        local worker processes (None: one per core for big runs, else one)
    scheduler      address of a Dask distributed scheduler to run the frames on
    overwrite      replace a run directory that holds a different run
    mode           hair mode (kdsm.dynamics.MODES; None: the scene's own); time-dependent
                   modes refuse frame parallelism
    pushout        "exact": against the deformed body mesh, nothing left inside it (default);
                   "kdsm": by the body's distance stored at the KDSM vertices (the paper's,
                   faster; as accurate as the KDSM near the skin)
    """

    frames: list[int] | None = None
    cell_size: float | None = None
    thickness: float | None = None
    repair: bool = True
    preview: bool = True
    preview_pngs: int = 4
    width: int = 1280
    height: int = 720
    workers: int | None = None
    scheduler: str | None = None
    overwrite: bool = False
    mode: str | None = None
    pushout: str = "exact"
    velocities: bool = True
    extra: dict = field(default_factory=dict)


def _progress(total: int, description: str):
    """A rich progress bar on a terminal, plain log lines elsewhere."""
    if sys.stderr.isatty():
        return _RichProgress(total, description)
    return _LogProgress(total, description)


class _RichProgress:
    def __init__(self, total, description):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.p = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TextColumn("{task.fields[rate]}"), TimeRemainingColumn())
        self.t0 = time.perf_counter()
        self.p.start()
        self.task = self.p.add_task(description, total=total, rate="")

    def advance(self, done: int, message: str = ""):
        rate = done / max(time.perf_counter() - self.t0, 1e-9)
        self.p.update(self.task, completed=done, rate=f"{rate:.2f} frames/s")

    def close(self):
        self.p.stop()


class _LogProgress:
    def __init__(self, total, description):
        self.total, self.description, self.t0 = total, description, time.perf_counter()

    def advance(self, done: int, message: str = ""):
        el = time.perf_counter() - self.t0
        eta = el / done * (self.total - done) if done else 0.0
        print(f"{self.description}: frame {done}/{self.total} {message} ({done / max(el, 1e-9):.2f} frames/s, "
              f"eta {eta:.0f} s)", file=sys.stderr, flush=True)

    def close(self):
        pass


def _digest(*arrays) -> str:
    h = hashlib.blake2b(digest_size=16)
    for a in arrays:
        if a is None:
            h.update(b"-")
            continue
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(memoryview(a).cast("B"))
    return h.hexdigest()


def _identity(name: str, body: Body, groom: Groom, kdsm_cell: float, thickness: float, options: RunOptions) -> dict:
    """What makes two runs the same: inputs, settings and the output format."""
    return {
        "format": RUN_FORMAT,
        "scene": name,
        "mode": options.mode,
        "inputs": _digest(body.rest_vertices, body.triangles, body.skin_weights, body.joint_world, body.point_cache,
                          groom.points, groom.strand_offsets, groom.root_triangle, groom.root_bary, groom.widths),
        "cell_size": kdsm_cell,
        "thickness": thickness,
        "repair": options.repair,
        "pushout": options.pushout,
        "preview": [options.preview, options.width, options.height],
        "velocities": options.velocities,
    }


def _style_run(run_dir: Path, identity: dict, body: Body, groom: Groom, kdsm, embedding, thickness: float):
    """The run's styles: made and bound once and kept in `styles.npz` beside the KDSM
    (rest.usdc); loaded from there when the same run resumes."""
    from kdsm.styles import StyleSet, build_style_run

    t0 = time.perf_counter()
    path = run_dir / "styles.npz"
    bound = None
    if path.exists() and _read_identity(run_dir) == identity:
        try:
            bound = StyleSet.load(path)
        except (OSError, ValueError, KeyError) as e:
            log.warning("%s: unreadable (%s); making the styles again", path, e)
            path.unlink()
    run = build_style_run(body.extras["styles"], body, groom, kdsm, embedding, thickness=thickness, bound=bound)
    log.info("styles: %s (%.1f s to %s)", ", ".join(run.styles.names()), time.perf_counter() - t0,
             "make and bind" if bound is None else f"load {path.name}")
    return run


def _read_identity(run_dir: Path) -> dict | None:
    try:
        return json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        return None


def _remove_partial_files(run_dir: Path) -> None:
    """Removes the temporary files (`.NAME...tmp...`, every atomic write's) that a run killed
    mid-write left in `run_dir` and its `frames/`: the rerun writes those files again."""
    stale = [p for d in (run_dir, run_dir / "frames") if d.is_dir() for p in d.glob(".*tmp*") if p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    if stale:
        log.info("%s: removed %d partial file(s) of the interrupted run", run_dir, len(stale))


def _prepare_run_dir(run_dir: Path, identity: dict, overwrite: bool) -> None:
    marker = run_dir / "run.json"
    if run_dir.exists():
        if marker.exists():
            old = _read_identity(run_dir)
            if old == identity:
                _remove_partial_files(run_dir)
                return
            if not overwrite:
                raise KdsmError(f"{run_dir}: holds a different run (scene {old.get('scene') if old else '?'}, other "
                                "inputs or settings); pass --overwrite to replace it, or choose another --out")
        elif any(run_dir.iterdir()) and not overwrite:
            raise KdsmError(f"{run_dir}: exists and is not a kdsm run directory; pass --overwrite or choose another --out")
        shutil.rmtree(run_dir)
    (run_dir / "frames").mkdir(parents=True)
    write_json(marker, identity)


def _check_mode(options: RunOptions, workers: int) -> None:
    if options.mode != "kinematic" and (workers > 1 or options.scheduler):
        raise KdsmError(f"hair.mode: '{options.mode}' is time-dependent (each frame needs the one before), so its "
                        "frames cannot run in parallel: drop --scheduler/--workers")


def run(name: str, body: Body, groom: Groom, out_dir: str | os.PathLike, options: RunOptions | None = None,
        *, kdsm_cell_size: float | None = None) -> dict:
    """Runs the kinematic pipeline on `body` and `groom` into `out_dir` and returns the stats.

    Frames already complete in `out_dir` from the same run are kept, so an interrupted run
    resumes where it stopped. Writes the files listed in this module's docstring.
    """
    from kdsm.distributed import default_workers, run_frames
    from kdsm.io.usd import write_clip_stage, write_rest_layer

    options = options or RunOptions()
    frames = options.frames if options.frames is not None else list(range(body.frame_count))
    if not frames:
        raise KdsmError("frames: the frame range is empty")
    bad = [f for f in frames if not 0 <= f < body.frame_count]
    if bad:
        raise KdsmError(f"frames: frame {bad[0]} is outside the animation (0..{body.frame_count - 1})")
    frames = sorted(set(frames))
    if options.pushout not in PUSHOUTS:
        raise KdsmError(f"hair.pushout: expected one of {', '.join(PUSHOUTS)}, got {options.pushout!r}")
    from kdsm import dynamics

    dyn_cfg = dynamics.config(body.extras, options.mode)  # KdsmError when the scene lacks the mode
    options.mode = "kinematic" if dyn_cfg is None else str(dyn_cfg["mode"])
    if dyn_cfg is not None:
        if any(b != a + 1 for a, b in zip(frames, frames[1:])):
            raise KdsmError("frames: a dynamic run is sequential in time and needs consecutive frames")
    size = body.size()
    thickness = options.thickness if options.thickness is not None else 1e-3 * size
    cell = options.cell_size if options.cell_size is not None else kdsm_cell_size

    t0 = time.perf_counter()
    builder = options.extra.get("build_kdsm") or build_kdsm  # a user tet mesh replaces the lattice
    kdsm, embedding = builder(body, groom, cell_size=cell)
    build_s = time.perf_counter() - t0
    log.info("KDSM: %d vertices, %d tets (cell %.4g m); %d strands, %d particles",
             kdsm.vertex_count, kdsm.tet_count, kdsm.cell_size, groom.strand_count, groom.particle_count)
    rest_lengths = groom.rest_lengths()
    camera = _camera(body, groom, rest_lengths, frames, options) if options.preview else None
    workers = options.workers if options.workers is not None else default_workers(groom.particle_count, len(frames))
    if dyn_cfg is not None and options.workers is None:
        workers = 1
    _check_mode(options, workers)
    run_dir = Path(out_dir)
    identity = _identity(name, body, groom, kdsm.cell_size, thickness, options)
    has_styles = bool(body.extras) and body.extras.get("styles") is not None
    if has_styles:
        identity["styles"] = json.loads(json.dumps(body.extras["styles"], default=str))
    if dyn_cfg is not None:  # a checkpoint continues only the same simulations
        from kdsm.checkpoint import describe

        identity["dynamics"] = json.loads(json.dumps(describe(dyn_cfg)))
    style_run = _style_run(run_dir, identity, body, groom, kdsm, embedding, thickness) if has_styles else None
    _prepare_run_dir(run_dir, identity, options.overwrite)
    if style_run is not None and not (run_dir / "styles.npz").exists():
        style_run.styles.save(run_dir / "styles.npz")
    ctx = FrameContext(body=body, groom=groom, kdsm=kdsm, embedding=embedding, rest_lengths=rest_lengths,
                       thickness=thickness, repair=options.repair, camera=camera, styles=style_run,
                       kdsm_phi=kdsm_phi(kdsm, body) if options.pushout == "kdsm" else None)

    rest_path = run_dir / "rest.usdc"
    if not rest_path.exists():
        write_rest_layer(rest_path, body_vertices=body.rest_vertices, triangles=body.triangles,
                         hair_points=groom.points, strand_offsets=groom.strand_offsets, widths=groom.widths,
                         kdsm_vertices=kdsm.vertices, tets=kdsm.tets,
                         primvars={**groom.attributes, **({} if style_run is None else {
                             **style_run.styles.attributes(np.zeros(groom.particle_count, np.float32), groom),
                             "wetness": np.zeros(groom.particle_count, np.float32)})})
    # A time-dependent run continues after its checkpoint (kdsm.frames.run_dynamic_frames).
    todo = frames if dyn_cfg is not None else [f for f in frames if not is_complete(run_dir, f)]
    if len(todo) < len(frames):
        log.warning("%s: resuming, %d of %d frames already complete", run_dir, len(frames) - len(todo), len(frames))
    progress = _progress(len(frames), name)
    count = [len(frames) - len(todo)]

    def on_done(stats: dict) -> None:
        count[0] += 1
        progress.advance(count[0], f"length err {stats['max_length_error']:.1e}")

    try:
        if dyn_cfg is not None:
            run_dynamic_frames(ctx, run_dir, todo, dyn_cfg, on_done)
        else:
            run_frames(ctx, run_dir, todo, workers=min(workers, max(len(todo), 1)), scheduler=options.scheduler,
                       on_done=on_done)
    finally:
        progress.close()

    per_frame = [json.loads(frame_stats_path(run_dir, f).read_text()) for f in frames]
    if options.velocities:
        _write_velocities(run_dir, frames, body.fps)
    write_clip_stage(run_dir / "scene.usdc", [(f, f"frames/{frame_layer_path(run_dir, f).name}") for f in frames],
                     fps=body.fps,
                     velocity_layers=[(f, f"frames/{velocity_layer_path(run_dir, f).name}") for f in frames]
                     if options.velocities else None)
    if options.preview:
        _assemble_preview(run_dir, frames, body.fps, options)
    stats = {
        "scene": name,
        "counts": {
            "particles": groom.particle_count,
            "strands": groom.strand_count,
            "kdsm_vertices": kdsm.vertex_count,
            "kdsm_tets": kdsm.tet_count,
            "body_vertices": int(body.rest_vertices.shape[0]),
            "body_triangles": int(body.triangles.shape[0]),
        },
        "kdsm": {"cell_size": kdsm.cell_size, "quality": kdsm.quality, "held_vertices": int(kdsm.fixed.sum())},
        "settings": {"thickness": thickness, "fps": body.fps, "repair": options.repair, "workers": workers,
                     "scheduler": options.scheduler, "pushout": options.pushout,
                     "hair_mode": "kinematic" if dyn_cfg is None else f"{options.mode} (sequential in time)"},
        "time_s": {"build_kdsm": build_s},
        "frames": per_frame,
    }
    write_json(run_dir / "stats.json", stats)
    return stats


def _write_velocities(run_dir: Path, frames: list[int], fps: float) -> None:
    """Velocities (m/s) for motion blur, from each frame and the one before it (the first
    frame takes the second's); skips frames whose velocity layer is already written."""
    from kdsm.io.usd import read_frame_points, write_velocity_layer

    cache: dict[int, list[np.ndarray]] = {}

    def points(f: int):
        if f not in cache:
            if len(cache) >= 2:  # consecutive pairs: two frames are all that is ever reused
                cache.pop(next(iter(cache)))
            cache[f] = read_frame_points(frame_layer_path(run_dir, f), f)
        return cache[f]

    for i, f in enumerate(frames):
        if velocity_layer_path(run_dir, f).exists():
            continue
        if len(frames) == 1:
            a = b = points(f)
            dt = 1.0
        else:
            f0, f1 = (frames[0], frames[1]) if i == 0 else (frames[i - 1], f)
            a, b = points(f0), points(f1)
            dt = (f1 - f0) / fps
        write_velocity_layer(velocity_layer_path(run_dir, f), f,
                             [(y.astype(np.float64) - x) / dt for x, y in zip(a, b)])


def _camera(body: Body, groom: Groom, rest_lengths: np.ndarray, frames: list[int], options: RunOptions) -> dict:
    """The preview camera: it frames the body's vertices over the shot, each grown by the
    longest strand, as seen about their frame's (smoothed) centre, and follows that centre,
    so a walking character stays large in frame; it carries the ground under the shot.
    Returns {frame: camera dict}."""
    from kdsm import preview

    skinned = {f: skin_body(body, f) for f in frames}
    reach = 0.0
    if groom.strand_count:
        reach = float(np.add.reduceat(rest_lengths, groom.strand_offsets[:-1].astype(np.int64)).max())
    centres = np.array([(v.min(axis=0) + v.max(axis=0)) / 2 for v in skinned.values()])
    # Follow the centre smoothly: a moving average over about half a second of frames.
    k = max(1, int(round(body.fps / 2)))
    kernel = np.ones(k) / k
    padded = np.pad(centres, ((k // 2, k - 1 - k // 2), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, a], kernel, mode="valid") for a in range(3)], axis=1)
    shift = dict(zip(frames, smooth - smooth[0]))
    # Every pose of about 24 through the shot, a few thousand vertices each, seen from where
    # the following camera sees it: relative to frame 0's centre.
    poses = sorted(set(frames[:: max(1, len(frames) // 24)]) | {frames[-1]})
    step = max(1, len(body.rest_vertices) // 4000)
    points = np.concatenate([skinned[f][::step] - shift[f] for f in poses])
    base = preview.frame_points(points, reach, options.width, options.height)
    everything = np.concatenate(list(skinned.values()))
    ground = preview.ground_plane(everything.min(axis=0), everything.max(axis=0))
    cameras = {}
    for f in frames:
        cam = dict(base)
        cam["eye"] = tuple(float(x) for x in np.asarray(base["eye"]) + shift[f])
        cam["target"] = tuple(float(x) for x in np.asarray(base["target"]) + shift[f])
        cam[preview.GROUND_KEY] = ground
        cameras[f] = cam
    return cameras


def _assemble_preview(run_dir: Path, frames: list[int], fps: float, options: RunOptions) -> None:
    """preview.mp4 from every frame's PNG, and a few of them as preview_NNNN.png."""
    from PIL import Image

    from kdsm import preview

    with preview.Mp4Writer(run_dir / "preview.mp4", fps, options.width, options.height) as mp4:
        for f in frames:
            with Image.open(frame_png_path(run_dir, f)) as im:
                mp4.append(np.asarray(im.convert("RGB")))
    k = max(1, min(options.preview_pngs, len(frames)))
    picks = sorted({frames[int(round(i * (len(frames) - 1) / max(k - 1, 1)))] for i in range(k)})
    for f in picks:
        dst = run_dir / f"preview_{f:04d}.png"
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(frame_png_path(run_dir, f), tmp)
        os.replace(tmp, dst)
