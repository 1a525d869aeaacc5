"""Time-dependent runs: a frame solver advanced in order over a run directory (docs/design.md,
"Frame solvers").

A dynamic hair run (kdsm.frames.DynamicHairSolver), a coupled hair-in-water run
(kdsm.coupling.CoupledRun) and a water or hairless run (kdsm.water.WaterRun) each compute a
frame from the one before. `run_in_order` is the loop they share: it continues after the run
directory's checkpoint when there is one, and after each frame has the solver write the
frame's files, then writes the stage of the frames done so far (so `scene.usdc` opens while
the run goes on) and the checkpoint (kdsm.checkpoint), in that order, so a checkpoint never
names a frame whose files are missing.

A frame solver is any object with

    frame(frame, run_dir) -> dict   computes `frame` (the next in order), writes its layer,
                                    preview and stats (kdsm.frames' paths) and returns the stats
    export() -> dict                the checkpoint parts: the state the next frame needs
    restore(checkpoint)             continues from a kdsm.checkpoint.Checkpoint's state

Adding a time-dependent stage is writing such an object; the run directory, resume and
output come with the loop.
"""
from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

log = logging.getLogger("kdsm")


class FrameSolver(Protocol):
    """What `run_in_order` needs of a time-dependent frame solver (see the module doc)."""

    def frame(self, frame: int, run_dir: Path) -> dict: ...

    def export(self) -> dict: ...

    def restore(self, ck) -> None: ...


def run_in_order(run_dir, solver: FrameSolver, frames: list[int], fps: float,
                 on_done: Callable[[dict], None] | None = None) -> list[dict]:
    """Advances `solver` over consecutive `frames` in `run_dir` (its rest layer written),
    after the directory's checkpoint when it holds one of these frames; `fps` is the stage's
    frame rate. Calls `on_done(stats)` after each frame. Returns the stats of the frames
    computed here."""
    from kdsm import checkpoint
    from kdsm.frames import frame_layers
    from kdsm.io.usd import write_clip_stage

    run_dir = Path(run_dir)
    todo = list(frames)
    ck = checkpoint.resume_point(run_dir, todo)
    if ck is not None:
        solver.restore(ck)
        todo = [f for f in todo if f > ck.frame]
        log.warning("%s: resuming after frame %d (its checkpoint), %d of %d frames left",
                    run_dir, ck.frame, len(todo), len(frames))
    out = []
    for f in todo:
        out.append(solver.frame(f, run_dir))
        write_clip_stage(run_dir / "scene.usdc", frame_layers(run_dir, [g for g in frames if g <= f]), fps=fps)
        checkpoint.save(run_dir, f, frames[0], solver.export())
        if on_done is not None:
            on_done(out[-1])
    return out
