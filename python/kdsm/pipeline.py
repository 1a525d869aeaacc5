"""The kinematic pipeline as named stages: build, embed, then per frame skin, repair,
kinematic step, write. A run directory appears only when it is complete."""
from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.kinematic import kinematic_step, skin_body
from kdsm.tetmesh import build_kdsm, skin_kdsm

log = logging.getLogger("kdsm")


@dataclass
class RunOptions:
    """How a run is carried out.

    frames         frame indices to compute (default: the whole animation)
    cell_size      KDSM lattice cube edge, m (default from the body and hair)
    thickness      hair-to-skin distance kept by pushout, m (default 1e-3 x body size)
    repair         run inversion repair on the skinned KDSM
    preview        write preview.mp4 and preview_NNNN.png
    preview_pngs   how many frames also go to PNG
    width, height  preview size, pixels
    """

    frames: list[int] | None = None
    cell_size: float | None = None
    thickness: float | None = None
    repair: bool = True
    preview: bool = True
    preview_pngs: int = 4
    width: int = 1280
    height: int = 720
    extra: dict = field(default_factory=dict)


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


def _progress(total: int, description: str):
    """A rich progress bar on a terminal, plain log lines elsewhere."""
    if sys.stderr.isatty():
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.fields[rate]}"), TimeRemainingColumn(), transient=False)
        return _RichProgress(progress, total, description)
    return _LogProgress(total, description)


class _RichProgress:
    def __init__(self, progress, total, description):
        self.p, self.total, self.t0 = progress, total, time.perf_counter()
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


@contextmanager
def atomic_directory(out_dir: Path):
    """Yields a fresh staging directory beside `out_dir`; on success it replaces `out_dir`
    in one rename, on failure it is removed and `out_dir` is left as it was."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = out_dir.parent / f".{out_dir.name}.partial-{os.getpid()}"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    old = None
    if out_dir.exists():
        old = out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"
        os.replace(out_dir, old)
    os.replace(staging, out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write_json(path: Path, data) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


def run(name: str, body: Body, groom: Groom, out_dir: str | os.PathLike, options: RunOptions | None = None,
        *, kdsm_cell_size: float | None = None) -> dict:
    """Runs the kinematic pipeline on `body` and `groom` into `out_dir` and returns the stats.

    Writes scene.usdc, stats.json and (with options.preview) preview.mp4 and preview_NNNN.png.
    """
    if options.preview:
        from kdsm import preview as pv
    from kdsm.io.usd import StageWriter

    options = options or RunOptions()
    frames = options.frames if options.frames is not None else list(range(body.frame_count))
    if not frames:
        raise KdsmError("frames: the frame range is empty")
    bad = [f for f in frames if not 0 <= f < body.frame_count]
    if bad:
        raise KdsmError(f"frames: frame {bad[0]} is outside the animation (0..{body.frame_count - 1})")
    size = body.size()
    thickness = options.thickness if options.thickness is not None else 1e-3 * size
    cell = options.cell_size if options.cell_size is not None else kdsm_cell_size

    timer = _Timer()
    with timer.stage("build_kdsm"):
        builder = options.extra.get("build_kdsm") or build_kdsm  # a user tet mesh replaces the lattice
        kdsm, embedding = builder(body, groom, cell_size=cell)
    rest_lengths = groom.rest_lengths()
    log.info("KDSM: %d vertices, %d tets (cell %.4g m); %d strands, %d particles",
             kdsm.vertex_count, kdsm.tet_count, kdsm.cell_size, groom.strand_count, groom.particle_count)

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
        "settings": {"thickness": thickness, "fps": body.fps, "repair": options.repair},
        "time_s": {"build_kdsm": timer.times["build_kdsm"]},
        "frames": [],
    }

    with atomic_directory(Path(out_dir)) as staging:
        writer = StageWriter(
            staging / "scene.usdc", body_vertices=body.rest_vertices, triangles=body.triangles,
            hair_points=groom.points, strand_offsets=groom.strand_offsets, widths=groom.widths,
            kdsm_vertices=kdsm.vertices, tets=kdsm.tets, fps=body.fps, start=frames[0], end=frames[-1],
            primvars=groom.attributes)
        mp4 = None
        camera = None
        png_frames = set()
        if options.preview:
            bodies = np.stack([skin_body(body, f) for f in frames])
            strand_lengths = np.add.reduceat(rest_lengths, groom.strand_offsets[:-1].astype(np.int64))
            hair_reach = float(strand_lengths.max()) if groom.strand_count else 0.0
            lo = bodies.reshape(-1, 3).min(axis=0) - hair_reach
            hi = bodies.reshape(-1, 3).max(axis=0) + hair_reach
            camera = pv.frame_camera(lo, hi, options.width, options.height)
            mp4 = pv.Mp4Writer(staging / "preview.mp4", body.fps, options.width, options.height)
            k = max(1, min(options.preview_pngs, len(frames)))
            png_frames = {frames[int(round(i * (len(frames) - 1) / max(k - 1, 1)))] for i in range(k)}
        progress = _progress(len(frames), name)
        try:
            for i, f in enumerate(frames):
                t = _Timer()
                with t.stage("skin_body"):
                    body_vertices = skin_body(body, f)
                with t.stage("skin_kdsm"):
                    sk = skin_kdsm(kdsm, body, f, repair=options.repair)
                with t.stage("kinematic"):
                    hair, report = kinematic_step(sk.vertices, kdsm, embedding, groom, body_vertices, body,
                                                  thickness=thickness, rest_lengths=rest_lengths)
                if not np.isfinite(hair).all():
                    raise KdsmError(f"frame {f}: the kinematic step produced non-finite positions")
                with t.stage("write_usd"):
                    writer.add_frame(f, body_vertices, hair, sk.vertices)
                if mp4 is not None:
                    with t.stage("preview"):
                        image = pv.render_frame(camera, body_vertices, body.triangles, hair, groom.strand_offsets)
                        mp4.append(image)
                        if f in png_frames:
                            pv.write_png(staging / f"preview_{f:04d}.png", image)
                stats["frames"].append({
                    "frame": f,
                    "time_s": t.times,
                    "max_length_error": report.max_length_error,
                    "max_penetration": report.max_penetration,
                    "pushed_particles": report.pushed,
                    "outside_kdsm": int(embedding.outside),
                    "inverted_tets_skinned": sk.inverted_skinned,
                    "inverted_tets_repaired": sk.inverted_repaired,
                })
                progress.advance(i + 1, f"length err {report.max_length_error:.1e}")
        except BaseException:
            writer.abort()
            if mp4 is not None:
                mp4.__exit__(*sys.exc_info())  # discards the partial file
            raise
        finally:
            progress.close()
        writer.close()
        if mp4 is not None:
            mp4.close()
        _write_json(staging / "stats.json", stats)
    return stats
