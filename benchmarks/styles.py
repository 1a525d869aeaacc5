"""Blendshape hair benchmark: seconds per frame of bear-blendshape with three styles (dry,
sagged, matted), per stage, at dry, mid and wet frames, with the exact pushout (against the
deformed body mesh) and the paper's KDSM pushout (the body's distance at the KDSM vertices),
the latter's penetration of the exact body measured on every 7th particle; plus the one-off
cost of making and binding the styles. Every stage writes into buffers kept from frame to
frame (`out=`), as `kdsm run` does, their pages faulted in before the first timed frame (as
they are after a run's first frame); `--fresh` allocates new outputs every frame instead.

The frames are every `--every`-th of the shot (default 6) and its last, so that the walk's
heavier poses count as often as they come (the pushes double from one pose to the next); or
`--frames` names them. The headline is the mean over them, the shot's seconds per frame.
Each frame is run `--repeat` times (default 1) and each stage's seconds are the median of
those runs. The exact pushout's invariants are checked on every frame run: a segment off its
rest length by more than 1e-3 of it, or a particle inside the body, fails the benchmark (exit
status 1), since a faster blend that breaks them is no result.

    python benchmarks/styles.py [--scale 1.0] [--every 6 | --frames 0,36,71] [--repeat 1] [--fresh]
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
from kdsm import _core, scenes, styles


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--frames", default=None, help="comma-separated frames (default: every --every-th and the last)")
    ap.add_argument("--every", type=int, default=6, help="frame step over the shot when --frames is not given")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--fresh", action="store_true", help="new output arrays every frame (no out= buffers)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per frame; each stage's median is reported")
    a = ap.parse_args()
    if a.repeat < 1 or a.every < 1:
        sys.exit("styles.py: --repeat and --every must be at least 1")
    t0 = time.perf_counter()
    spec = scenes.build("bear-blendshape", scale=a.scale)
    if a.frames is None:
        frames = sorted(set(range(0, spec.frames, a.every)) | {spec.frames - 1})
    else:
        try:
            frames = [int(f) for f in a.frames.split(",")]
        except ValueError:
            sys.exit(f"styles.py: --frames: expected comma-separated frame numbers, got {a.frames!r}")
    body, groom = spec.body, spec.groom
    t_scene = time.perf_counter() - t0
    t0 = time.perf_counter()
    km, emb = kdsm.build_kdsm(body, groom, cell_size=spec.kdsm_cell_size)
    t_build = time.perf_counter() - t0
    th = 1e-3 * body.size()
    t0 = time.perf_counter()
    run = styles.build_style_run(body.extras["styles"], body, groom, km, emb, thickness=th)
    t_styles = time.perf_counter() - t0
    phi = kdsm.kdsm_phi(km, body)
    rows = {k: [] for k in ("skin_body", "skin_kdsm", "wetness", "blend", "blend_kdsm_pushout", "attributes",
                            "total", "total_kdsm_pushout")}
    reports = []
    sample = np.arange(0, groom.particle_count, 7)
    p = groom.particle_count
    # np.full writes every page now (np.zeros would leave them to fault in during frame 0): a
    # run's buffers are warm after its first frame, and each frame timed here stands for any.
    def warm(shape):
        return np.full(shape, 0.0, np.float32)

    buf = None if a.fresh else {
        "wetness": warm(p), "hair": warm((p, 3)), "hair_k": warm((p, 3)),
        "primvars": {"colour": warm((p, 3)), **{k: warm(p) for k in ("specular", "roughness", "widths")}}}
    get = (lambda k: None) if buf is None else buf.get
    def run_frame(f):
        t = {}
        s = time.perf_counter(); bv = kdsm.skin_body(body, f); t["skin_body"] = time.perf_counter() - s
        s = time.perf_counter(); sk = kdsm.skin_kdsm(km, body, f); t["skin_kdsm"] = time.perf_counter() - s
        s = time.perf_counter(); w = run.wetness(groom, f, out=get("wetness")); t["wetness"] = time.perf_counter() - s
        s = time.perf_counter()
        hair, rep = run.styles.blend(sk.vertices, km, groom, w, bv, body, thickness=th, out=get("hair"))
        t["blend"] = time.perf_counter() - s
        s = time.perf_counter()
        hair_k, rep_k = run.styles.blend(sk.vertices, km, groom, w, bv, body, thickness=th, kdsm_phi=phi,
                                         out=get("hair_k"))
        t["blend_kdsm_pushout"] = time.perf_counter() - s
        s = time.perf_counter(); run.styles.attributes(w, groom, out=get("primvars")); t["attributes"] = time.perf_counter() - s
        return t, bv, w, hair, rep, hair_k

    broken = []
    for f in frames:
        times = []
        for _ in range(a.repeat):
            # Only the last run's outputs are kept (with --fresh each run's are new arrays).
            ti, bv, w, hair, rep, hair_k = run_frame(f)
            times.append(ti)
            if rep["max_penetration"] > 1e-6 or rep["max_length_error"] > 1e-3:
                broken.append(f"frame {f}: penetration {rep['max_penetration']:.2e} m, length error {rep['max_length_error']:.2e}")
        t = {k: statistics.median(x[k] for x in times) for k in times[0]}
        common = t["skin_body"] + t["skin_kdsm"] + t["wetness"] + t["attributes"]
        t["total"] = common + t["blend"]
        t["total_kdsm_pushout"] = common + t["blend_kdsm_pushout"]
        depth = -_core.signed_distance(bv, body.triangles, np.ascontiguousarray(hair_k[sample])).min()
        rep["kdsm_pushout_exact_depth"] = float(max(depth, 0.0))
        for k, v in t.items():
            rows[k].append(v)
        reports.append({"frame": f, "mean_wetness": float(w.mean()), "seconds": dict(t), **rep})
    out = {
        "scene": "bear-blendshape", "scale": a.scale, "buffers": not a.fresh, "repeat": a.repeat, "particles": groom.particle_count, "strands": groom.strand_count,
        "styles": run.styles.names(), "cores": os.cpu_count(),
        "setup_s": {"scene": t_scene, "build_kdsm": t_build, "make_and_bind_styles": t_styles},
        "per_frame_s": {k: statistics.median(v) for k, v in rows.items()},
        "frames": reports,
    }
    if a.json:
        print(json.dumps({**out, "broken": broken}, indent=2))
        if broken:
            sys.exit(1)
        return
    print(f"bear-blendshape --scale {a.scale}: {groom.particle_count:,} particles, {groom.strand_count:,} strands, "
          f"styles {', '.join(run.styles.names())}, {os.cpu_count()} cores, "
          f"{'new outputs every frame' if a.fresh else 'outputs into per-frame buffers'}, each frame run {a.repeat} times")
    print(f"  setup: scene {t_scene:.1f} s, KDSM {t_build:.1f} s, make + bind styles {t_styles:.1f} s")
    print(f"  seconds per frame (median over frames {','.join(map(str, frames))} of each stage's median over the runs):")
    for k, v in out["per_frame_s"].items():
        print(f"    {k:<19} {v:8.3f}")
    pf = out["per_frame_s"]
    worst = max(reports, key=lambda r: r["seconds"]["total"])
    print(f"  exact pushout {statistics.mean(rows['total']):.2f} s/frame over the {len(frames)} frames (median "
          f"{pf['total']:.2f}, slowest {worst['seconds']['total']:.2f} at frame {worst['frame']}), KDSM pushout "
          f"{statistics.mean(rows['total_kdsm_pushout']):.2f} s/frame ({pf['blend'] / pf['blend_kdsm_pushout']:.1f}x "
          f"faster blend); target <= 1 s")
    for r in reports:
        print(f"  frame {r['frame']:>3}: {r['seconds']['total']:.2f} s (blend {r['seconds']['blend']:.2f}), "
              f"mean wetness {r['mean_wetness']:.2f}, length err {r['max_length_error']:.1e}, "
              f"penetration {r['max_penetration']:.1e} m, pushed {r['pushed']:,}; KDSM pushout leaves "
              f"{1e3 * r['kdsm_pushout_exact_depth']:.1f} mm inside the exact body")
    sys.stdout.flush()
    if broken:
        sys.exit("styles.py: the exact pushout broke its invariants: " + "; ".join(broken))


if __name__ == "__main__":
    main()
