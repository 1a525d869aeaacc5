"""Blendshape hair benchmark: seconds per frame of bear-blendshape with three styles (dry,
sagged, matted), per stage, at dry, mid and wet frames; plus the one-off cost of making and
binding the styles.

    python benchmarks/styles.py [--scale 1.0] [--frames 0,36,71]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

import kdsm
from kdsm import scenes, styles


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--frames", default="0,36,71")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    frames = [int(f) for f in a.frames.split(",")]
    t0 = time.perf_counter()
    spec = scenes.build("bear-blendshape", scale=a.scale)
    body, groom = spec.body, spec.groom
    t_scene = time.perf_counter() - t0
    t0 = time.perf_counter()
    km, emb = kdsm.build_kdsm(body, groom, cell_size=spec.kdsm_cell_size)
    t_build = time.perf_counter() - t0
    th = 1e-3 * body.size()
    t0 = time.perf_counter()
    run = styles.build_style_run(body.extras["styles"], body, groom, km, emb, thickness=th)
    t_styles = time.perf_counter() - t0
    rows = {k: [] for k in ("skin_body", "skin_kdsm", "wetness", "blend", "attributes", "total")}
    reports = []
    for f in frames:
        t = {}
        s = time.perf_counter(); bv = kdsm.skin_body(body, f); t["skin_body"] = time.perf_counter() - s
        s = time.perf_counter(); sk = kdsm.skin_kdsm(km, body, f); t["skin_kdsm"] = time.perf_counter() - s
        s = time.perf_counter(); w = run.wetness(groom, f); t["wetness"] = time.perf_counter() - s
        s = time.perf_counter()
        hair, rep = run.styles.blend(sk.vertices, km, groom, w, bv, body, thickness=th)
        t["blend"] = time.perf_counter() - s
        s = time.perf_counter(); run.styles.attributes(w, groom); t["attributes"] = time.perf_counter() - s
        t["total"] = sum(t.values())
        for k, v in t.items():
            rows[k].append(v)
        reports.append({"frame": f, "mean_wetness": float(w.mean()), **rep})
    out = {
        "scene": "bear-blendshape", "scale": a.scale, "particles": groom.particle_count, "strands": groom.strand_count,
        "styles": run.styles.names(), "cores": os.cpu_count(),
        "setup_s": {"scene": t_scene, "build_kdsm": t_build, "make_and_bind_styles": t_styles},
        "per_frame_s": {k: statistics.median(v) for k, v in rows.items()},
        "frames": reports,
    }
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"bear-blendshape --scale {a.scale}: {groom.particle_count:,} particles, {groom.strand_count:,} strands, "
          f"styles {', '.join(run.styles.names())}, {os.cpu_count()} cores")
    print(f"  setup: scene {t_scene:.1f} s, KDSM {t_build:.1f} s, make + bind styles {t_styles:.1f} s")
    print("  seconds per frame (median over frames " + a.frames + "):")
    for k, v in out["per_frame_s"].items():
        print(f"    {k:<11} {v:8.3f}")
    for r in reports:
        print(f"  frame {r['frame']:>3}: mean wetness {r['mean_wetness']:.2f}, length err {r['max_length_error']:.1e}, "
              f"penetration {r['max_penetration']:.1e} m, pushed {r['pushed']:,}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
