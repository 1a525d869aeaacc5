"""Dynamic hair benchmark: seconds per frame of the hair dynamics (after the kinematic
target) for carpet and carpet-adaptive at full scale, beside the paper's Table 1.
Frames run in order (dynamics is sequential in time); the timed frames are those in which
the rod crosses the carpet.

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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", default="12:36")
    args = ap.parse_args()
    a, b = (int(x) for x in args.frames.split(":"))
    rows = {}
    for name in ("carpet", "carpet-adaptive"):
        rows[name] = bench(name, a, b)
    print(f"{'scene':18} {'s/frame':>9} {'max active':>10} {'paper s/frame':>14}  target (2 cores)")
    for name, (t, act) in rows.items():
        print(f"{name:18} {t:9.3f} {act:10d} {PAPER[name]:14.0f}  {TARGET[name]}")
    print(f"carpet / carpet-adaptive speed-up: {rows['carpet'][0] / rows['carpet-adaptive'][0]:.1f}x (paper 5x)")
    print("mohawk-dynamic, mohawk-long: not built yet")


if __name__ == "__main__":
    main()
