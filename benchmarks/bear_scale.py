"""Bear-scale benchmark (issue: 20.9 M hair particles per frame on one machine): the
kinematic step against a memory copy and a numpy baseline, skinning + repair, embedding,
writing a frame, and the whole run's peak memory, measured in one run.

    python benchmarks/bear_scale.py [--scale 1.0] [--frames 3] [--skip-numpy] [--skip-run]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import kdsm
from kdsm import scenes
from kdsm.io.usd import write_frame_layer

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy_baseline  # noqa: E402
from kinematic import memory_copy_time, median_time  # noqa: E402


def tree_rss_bytes(pid: int) -> int:
    """Resident memory of a process and all its descendants, bytes (Linux /proc)."""
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        try:
            for line in open(f"/proc/{p}/status"):
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1]) * 1024
            for t in os.listdir(f"/proc/{p}/task"):
                stack.extend(int(c) for c in open(f"/proc/{p}/task/{t}/children").read().split())
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            pass
    return total


def peak_run_memory(scale: float, frames: int, out: Path) -> tuple[float, float]:
    """(seconds, peak bytes of the whole process tree) of `kdsm demo bear` as a user runs it."""
    cmd = [sys.executable, "-m", "kdsm", "demo", "bear", "--scale", str(scale), "--frames", str(frames),
           "--out", str(out), "--overwrite"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = [0]

    def sample():
        while proc.poll() is None:
            peak[0] = max(peak[0], tree_rss_bytes(proc.pid))
            time.sleep(0.05)

    th = threading.Thread(target=sample)
    th.start()
    rc = proc.wait()
    th.join()
    if rc != 0:
        raise SystemExit(f"kdsm demo failed with exit code {rc}")
    return time.perf_counter() - t0, peak[0]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scale", type=float, default=1.0)
    p.add_argument("--frames", type=int, default=3)
    p.add_argument("--skip-numpy", action="store_true", help="skip the (slow) numpy baseline")
    p.add_argument("--skip-run", action="store_true", help="skip the whole-run peak-memory measurement")
    a = p.parse_args()

    spec = scenes.build("bear", scale=a.scale)
    body, groom = spec.body, spec.groom
    t0 = time.perf_counter()
    km, emb = kdsm.build_kdsm(body, groom, cell_size=spec.kdsm_cell_size)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    emb2 = kdsm.embed(km, groom.points)
    t_embed = time.perf_counter() - t0
    assert emb2.outside == 0
    rest = groom.rest_lengths()
    thickness = 1e-3 * body.size()
    frames = [int(i * 47 / max(a.frames - 1, 1)) for i in range(a.frames)]
    t_kin, t_skin, t_copy, t_write, t_raw = [], [], [], [], []
    tmp = Path(tempfile.mkdtemp(prefix="kdsm-bench-"))
    for f in frames:
        bv = kdsm.skin_body(body, f)
        t = time.perf_counter(); sk = kdsm.skin_kdsm(km, body, f); t_skin.append(time.perf_counter() - t)
        t = time.perf_counter()
        hair, report = kdsm.kinematic_step(sk.vertices, km, emb, groom, bv, body, thickness=thickness,
                                           rest_lengths=rest)
        t_kin.append(time.perf_counter() - t)
        t_copy.append(memory_copy_time(emb, rest, hair, 3))
        t = time.perf_counter()
        write_frame_layer(tmp / "frame.usdc", f, body_vertices=bv, hair_points=hair, widths=groom.widths,
                          kdsm_vertices=sk.vertices)
        t_write.append(time.perf_counter() - t)

        def raw():
            with open(tmp / "raw.bin", "wb") as fh:
                fh.write(memoryview(np.ascontiguousarray(hair)).cast("B"))
                fh.write(memoryview(bv).cast("B"))
                fh.write(memoryview(sk.vertices).cast("B"))
        t_raw.append(median_time(raw, 3))
    kin, copy = statistics.median(t_kin), statistics.median(t_copy)
    t_numpy = None
    if not a.skip_numpy:
        f = frames[len(frames) // 2]
        bv = kdsm.skin_body(body, f)
        sk = kdsm.skin_kdsm(km, body, f)
        roots = kdsm.root_positions(bv, body, groom)
        t = time.perf_counter()
        numpy_baseline.kinematic_step(sk.vertices, km.tets, emb.tet, emb.bary, groom.strand_offsets, rest, roots, bv,
                                      body.triangles, thickness)
        t_numpy = time.perf_counter() - t
    run_s = peak = None
    if not a.skip_run:
        run_s, peak = peak_run_memory(a.scale, a.frames, tmp / "run")

    n = groom.particle_count
    print(f"bear --scale {a.scale:g}: {n:,} particles, {groom.strand_count:,} strands, KDSM {km.vertex_count:,} "
          f"vertices / {km.tet_count:,} tets; {os.cpu_count()} cores; medians of {len(frames)} frames")
    print(f"{'step':44s} {'seconds':>9s} {'vs copy':>8s} {'vs numpy':>9s}  target")
    print(f"{'kinematic frame (reconstruct+length+pushout)':44s} {kin:9.3f} {kin / copy:7.1f}x "
          f"{(t_numpy / kin if t_numpy else float('nan')):8.1f}x  <= 0.5 s, <= 3x copy, >= 20x numpy")
    print(f"{'  memory copy of the same particle arrays':44s} {copy:9.3f}")
    if t_numpy:
        print(f"{'  numpy baseline, same step':44s} {t_numpy:9.3f}")
    print(f"{'KDSM skinning + inversion repair':44s} {statistics.median(t_skin):9.3f} {'':8s} {'':9s}  <= 1 s")
    print(f"{'KDSM build with embedding (once)':44s} {t_build:9.3f} {'':8s} {'':9s}  (embedding <= 10 s)")
    print(f"{'embedding alone, grid locator (once)':44s} {t_embed:9.3f} {'':8s} {'':9s}  <= 10 s")
    w, r = statistics.median(t_write), statistics.median(t_raw)
    print(f"{'writing one frame (USD layer)':44s} {w:9.3f} {w / r:7.2f}x {'':9s}  <= 1.5x raw write")
    if peak is not None:
        print(f"{'whole run, kdsm demo (%d frames), peak RSS' % a.frames:44s} {run_s:9.1f} {'':8s} {'':9s}  "
              f"{peak / 2**30:.2f} GB (<= 6 GB)")
    print(f"max length error {report.max_length_error:.1e}, max penetration {report.max_penetration:.1e} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
