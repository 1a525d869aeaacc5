"""Kinematic pipeline benchmark: seconds per frame per stage for mohawk and bear at scales
0.1 and 1.0, and the kinematic step's ratio to a plain memory copy of the same particle
arrays, measured in the same run (absolute seconds drift on a shared machine; ratios hold).
The step writes into a buffer kept from frame to frame (`out=`), as `kdsm run` does.

    python benchmarks/kinematic.py [--scenes mohawk:0.1,mohawk:1,bear:0.1,bear:1] [--frames 3]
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
from kdsm import scenes


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def memory_copy_time(emb, rest_lengths, hair, repeats: int) -> float:
    """Copies every particle array the kinematic step reads or writes (32 bytes a particle)."""
    src = [emb.tet, emb.bary, rest_lengths, hair]
    dst = [np.empty_like(a) for a in src]

    def copy():
        for d, s in zip(dst, src):
            np.copyto(d, s)

    copy()
    return median_time(copy, repeats)


def bench(name: str, scale: float, frames: list[int]) -> dict:
    t0 = time.perf_counter()
    spec = scenes.build(name, scale=scale)
    t_scene = time.perf_counter() - t0
    body, groom = spec.body, spec.groom
    t0 = time.perf_counter()
    km, emb = kdsm.build_kdsm(body, groom, cell_size=spec.kdsm_cell_size)
    t_build = time.perf_counter() - t0
    rest = groom.rest_lengths()
    thickness = 1e-3 * body.size()
    rows = {"skin_body": [], "skin_kdsm": [], "reconstruct": [], "kinematic": [], "copy": []}
    report = None
    out = np.zeros((groom.particle_count, 3), np.float32)
    for f in frames:
        t = time.perf_counter(); bv = kdsm.skin_body(body, f); rows["skin_body"].append(time.perf_counter() - t)
        t = time.perf_counter(); sk = kdsm.skin_kdsm(km, body, f); rows["skin_kdsm"].append(time.perf_counter() - t)
        t = time.perf_counter(); kdsm.reconstruct(sk.vertices, km, emb); rows["reconstruct"].append(time.perf_counter() - t)
        t = time.perf_counter()
        hair, report = kdsm.kinematic_step(sk.vertices, km, emb, groom, bv, body, thickness=thickness, rest_lengths=rest,
                                           out=out)
        rows["kinematic"].append(time.perf_counter() - t)
        rows["copy"].append(memory_copy_time(emb, rest, hair, 3))
    med = {k: statistics.median(v) for k, v in rows.items()}
    return {
        "scene": name, "scale": scale, "particles": groom.particle_count, "strands": groom.strand_count,
        "kdsm_vertices": km.vertex_count, "kdsm_tets": km.tet_count, "scene_s": t_scene, "build_kdsm_s": t_build,
        **{f"{k}_s": v for k, v in med.items()},
        "kinematic_over_copy": med["kinematic"] / med["copy"],
        "max_length_error": report.max_length_error, "max_penetration_m": report.max_penetration,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", default="mohawk:0.1,mohawk:1,bear:0.1,bear:1")
    p.add_argument("--frames", type=int, default=3, help="frames per scene (medians are reported)")
    p.add_argument("--json", default=None, help="also write the rows to this file")
    a = p.parse_args()
    out = []
    print(f"{'scene':8s} {'scale':>5s} {'particles':>11s} {'KDSM V/T':>13s} {'skin_body':>9s} {'skin_kdsm':>9s} "
          f"{'reconstr':>9s} {'kinematic':>9s} {'copy':>8s} {'kin/copy':>8s} {'len err':>8s} {'pen (m)':>8s}")
    for item in a.scenes.split(","):
        name, scale = item.split(":")
        frames = [int(i * 47 / max(a.frames - 1, 1)) for i in range(a.frames)]
        r = bench(name, float(scale), frames)
        out.append(r)
        print(f"{r['scene']:8s} {r['scale']:5.2g} {r['particles']:11,d} {r['kdsm_vertices']:6,d}/{r['kdsm_tets']:<6,d} "
              f"{r['skin_body_s']:9.4f} {r['skin_kdsm_s']:9.4f} {r['reconstruct_s']:9.4f} {r['kinematic_s']:9.4f} "
              f"{r['copy_s']:8.4f} {r['kinematic_over_copy']:8.1f} {r['max_length_error']:8.1e} "
              f"{r['max_penetration_m']:8.1e}", flush=True)
    print(f"(seconds per frame, medians of {a.frames} frames; {os.cpu_count()} cores; 'copy' copies the "
          "step's particle arrays: tet, bary, rest length, positions)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
