"""The exact-pushout blend of bear-blendshape against another build of the engine, in one
process: the two builds' `style_blend_step` alternate on the same inputs, round after round,
so that a noisy machine's drift hits both alike. Prints per frame the minimum and median
seconds of each and their ratios, and checks that both builds give the same report.

    python benchmarks/compare_blend.py OTHER_CORE [--scale 1.0] [--frames 0,36,71] [--rounds 5]

OTHER_CORE: the `_core*.so` of the other build (same `style_blend_step` signature), e.g.
`git worktree add /tmp/old REV && make -C /tmp/old build`, then
`/tmp/old/python/kdsm/_core.abi3.so`.
"""
from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import kdsm
from kdsm import _core, scenes, styles


def load_other(path: Path):
    # The module's last name must stay `_core`: that is the name of its init function.
    spec = importlib.util.spec_from_file_location("other_build._core", path)
    if spec is None or spec.loader is None:
        sys.exit(f"compare_blend: {path} is not a loadable extension module")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("other", type=Path, help="the other build's _core shared library")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--frames", default="0,36,71")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    if not a.other.is_file():
        sys.exit(f"compare_blend: {a.other}: no such file")
    other = load_other(a.other)
    frames = [int(f) for f in a.frames.split(",")]
    spec = scenes.build("bear-blendshape", scale=a.scale)
    body, groom = spec.body, spec.groom
    km, emb = kdsm.build_kdsm(body, groom, cell_size=spec.kdsm_cell_size)
    th = 1e-3 * body.size()
    run = styles.build_style_run(body.extras["styles"], body, groom, km, emb, thickness=th)
    st = run.styles.ordered()
    out = np.empty((groom.particle_count, 3), np.float32)
    inputs = {}
    for f in frames:
        bv = kdsm.skin_body(body, f)
        roots = _core.root_positions(bv, body.triangles, groom.root_triangle, groom.root_bary)
        inputs[f] = (bv, kdsm.skin_kdsm(km, body, f).vertices, run.wetness(groom, f).copy(), roots)

    def blend(mod, f):
        bv, kv, w, roots = inputs[f]
        s = time.perf_counter()
        _, rep = mod.style_blend_step(
            kv, km.tets, groom.strand_offsets, [x.embedding.tet for x in st], [x.embedding.bary for x in st],
            [x.rest_lengths for x in st], run.styles.knots(), w, roots, bv, body.triangles, float(th), 8,
            root_triangle=groom.root_triangle, out=out)
        return time.perf_counter() - s, rep

    times = {(b, f): [] for b in ("this", "other") for f in frames}
    for r in range(a.rounds):
        for f in frames:
            order = (("this", _core), ("other", other)) if r % 2 == 0 else (("other", other), ("this", _core))
            reps = {}
            for name, mod in order:
                t, reps[name] = blend(mod, f)
                times[(name, f)].append(t)
            if reps["this"] != reps["other"]:
                print(f"  frame {f}: the reports differ: this {reps['this']}, other {reps['other']}")
    print(f"bear-blendshape --scale {a.scale}: exact blend, this build against {a.other}, {a.rounds} rounds")
    for f in frames:
        n, o = times[("this", f)], times[("other", f)]
        print(f"  frame {f:>3}: this min {min(n):.3f} median {statistics.median(n):.3f} s | other min {min(o):.3f} "
              f"median {statistics.median(o):.3f} s | other/this: mins {min(o) / min(n):.2f}, "
              f"medians {statistics.median(o) / statistics.median(n):.2f}")


if __name__ == "__main__":
    main()
