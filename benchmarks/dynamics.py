"""Dynamic hair benchmark at full scale, beside the paper's Table 1: seconds per frame of
  - mohawk-dynamic, mohawk-long: the whole frame but file writing (skinning, repair, the
    dynamic KDSM, the kinematic step through it, the hair simulation), as `kdsm run` does it;
  - carpet, carpet-adaptive: the hair dynamics alone (the pad is static, so the kinematic
    target is the rest groom); the timed frames are those in which the rod crosses the carpet.
Frames run in order (dynamics is sequential in time); frames before the window are run, not timed.

    python benchmarks/dynamics.py [--frames 12:36]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from kdsm import dynamics, scenes

PAPER = {"carpet": 50.0, "carpet-adaptive": 10.0, "mohawk-dynamic": 165.0, "mohawk-long": 669.0}
TARGET = {"carpet": "<= 2 s", "carpet-adaptive": ">= 5x faster than carpet", "mohawk-dynamic": "<= 1 s",
          "mohawk-long": "<= 3 s"}


def bench(name: str, a: int, b: int) -> tuple[float, int]:
    spec = scenes.build(name, scale=1.0)
    cfg = dynamics.config(spec.body.extras)
    targets = np.ascontiguousarray(spec.groom.points, np.float32)
    sim = dynamics.DynamicHair(spec.groom, cfg, targets)
    ev, et = np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    times, active = [], 0
    for f in range(1, b):
        t0 = time.perf_counter()
        _, rep = sim.step(f, targets, 1.0 / spec.body.fps, ev, et, 0.0)
        if f >= a:
            times.append(time.perf_counter() - t0)
            active = max(active, rep["active_strands"])
    return float(np.mean(times)), active


def bench_frames(name: str, a: int, b: int) -> tuple[float, int]:
    """Mean seconds per frame over frames a..b-1 of the full dynamic frame, and the most active strands."""
    from kdsm.frames import FrameContext, dynamic_frames
    from kdsm.tetmesh import build_kdsm

    spec = scenes.build(name, scale=1.0)
    cfg = dynamics.config(spec.body.extras)
    kdsm, emb = build_kdsm(spec.body, spec.groom, cell_size=spec.kdsm_cell_size)
    ctx = FrameContext(body=spec.body, groom=spec.groom, kdsm=kdsm, embedding=emb,
                       rest_lengths=spec.groom.rest_lengths(), thickness=1e-3 * spec.body.size())
    times, active = [], 0
    t0 = time.perf_counter()
    for f, *_, stats, _ in dynamic_frames(ctx, list(range(b)), cfg):
        t1 = time.perf_counter()
        if f >= a:
            times.append(t1 - t0)
            active = max(active, stats["active_strands"])
        t0 = t1
    return float(np.mean(times)), active


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", default="12:36")
    args = ap.parse_args()
    a, b = (int(x) for x in args.frames.split(":"))
    rows = {}
    for name in ("mohawk-dynamic", "mohawk-long"):
        rows[name] = bench_frames(name, a, b)
    for name in ("carpet", "carpet-adaptive"):
        rows[name] = bench(name, a, b)
    print(f"{'scene':18} {'s/frame':>9} {'max active':>10} {'paper s/frame':>14}  target (2 cores)")
    for name, (t, act) in rows.items():
        print(f"{name:18} {t:9.3f} {act:10d} {PAPER[name]:14.0f}  {TARGET[name]}")
    print(f"carpet / carpet-adaptive speed-up: {rows['carpet'][0] / rows['carpet-adaptive'][0]:.1f}x (paper 5x)")


if __name__ == "__main__":
    main()
