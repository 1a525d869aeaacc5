"""Water benchmark and validation tables (`make bench`):

1. Zalesak's slotted disk after one rotation: area loss with and without marker particles at
   two resolutions, beside the published particle level set figures where they could be checked.
2. Dam break: surge front against Martin & Moyce (1952).
3. Seconds per step at 64³ and 128³ with a moving solid sphere in a tank (MGPCG, and MIC(0) at
   the same grid for comparison), with the split over the phases of a step.
4. Water volume of every water scene at its default resolution over its whole shot: start and
   end, drift, and the change by cause summed over the frames (the volume correction's
   source, outflow, the unexplained remainder) and by phase of a step.

    python benchmarks/water.py [--quick] [--volume-only] [--scenes pool,bear-pour,...]
"""
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from kdsm import _core, water
from kdsm.scenes import dam_break, zalesak


def zalesak_table(resolutions=(50, 100)):
    print("Zalesak slotted disk, one rotation (semi-Lagrangian advection, fast sweeping reinit)")
    print(f"{'grid':>8} {'level set only':>16} {'particle level set':>20} {'PLS s':>7}")
    for n in resolutions:
        a = zalesak.area_loss(n, False)
        t = time.perf_counter()
        b = zalesak.area_loss(n, True)
        print(f"{n:>5}²x3 {100 * a:>15.2f}% {100 * b:>19.2f}% {time.perf_counter() - t:>7.1f}")
    print("(area loss = (A0 - A) / A0; negative = gain)")
    # The published counterpart: Enright, Fedkiw, Ferziger & Mitchell (2002), J. Comput. Phys.
    # 183, 83-116, §5 (rigid body rotation of Zalesak's disk: radius 15, slot 5 x 25, centre
    # (50, 75) rotating about (50, 50) once in 628 s, on 100² cells; level set only vs. the
    # particle level set, HJ-WENO5 / TVD-RK3 there, semi-Lagrangian here). Their area-loss
    # figures could not be read from the sources reachable here, so none are printed rather
    # than typed from memory.
    print("Published (Enright et al. 2002, same disk and rotation on 100²): area loss figures not")
    print("verified here (paper text unavailable to this benchmark's sources); not printed.\n")


def dam_break_table(cells_per_a=10):
    s = dam_break.build(cells_per_a=cells_per_a, duration=0.45)
    a = s.h * cells_per_a  # the column width, m
    fronts = []
    water.simulate(s, on_frame=lambda f, sim, solid, st: fronts.append(dam_break.front_position(sim.phi(), s.dims, s.h)))
    T = np.arange(len(fronts)) / s.fps * np.sqrt(2 * 9.81 / a)
    Z = np.array(fronts) / a
    print(f"Dam break, a = {a} m, {cells_per_a} cells per a, grid {'x'.join(map(str, s.dims))}: front Z = x/a at T = t sqrt(2g/a)")
    print(f"{'T':>6} {'Martin & Moyce':>15} {'kdsm':>8} {'ahead %':>8}")
    for t_ref, z_ref in zip(dam_break.MARTIN_MOYCE_T, dam_break.MARTIN_MOYCE_Z):
        if t_ref <= T[-1]:
            z = np.interp(t_ref, T, Z)
            print(f"{t_ref:>6.2f} {z_ref:>15.2f} {z:>8.2f} {100 * (z - z_ref) / z_ref:>+8.1f}")
    # Measured: at 20 cells per a the front runs further ahead (+15.9 % at T = 1.19 against
    # +10.5 % at 10), and taking the furthest crossing over all rows instead of the bottom row
    # changes nothing: the gap is the inviscid, free-slip model against the experiment, not
    # the resolution or the front's definition.
    print()


PHASES = ("particles", "phi_advection", "reinit", "velocity_advection", "projection_setup", "pressure_solve",
          "projection_update")


def step_timing(n, steps=3, preconditioner="multigrid"):
    """Mean seconds per step, PCG iterations, particles and mean seconds per phase of `steps`
    steps of dt = 1/60 s (after one warm-up step) of the benchmark tank at n³."""
    h = 1.0 / n
    dims = (n, n, n)
    c = water.cell_centers(dims, h, (0, 0, 0))
    sim = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), c[:, 1] - 0.5, ["closed"] * 3 + ["open"] + ["closed"] * 2,
                         preconditioner=preconditioner)
    speed = np.array([0.0, -0.5, 0.0])
    times, iters, phases = [], [], []
    for s in range(steps + 1):
        centre = np.array([0.5, 0.65 - 0.5 * s / 60, 0.5])
        phi = np.linalg.norm(c - centre, axis=1) - 0.15
        sim.set_solid(phi, np.tile(speed, (len(c), 1)))
        t = time.perf_counter()
        r = sim.step(1 / 60)
        if s > 0:
            times.append(time.perf_counter() - t)
            iters.append(r["pressure_iterations"])
            phases.append([r["phase_seconds"][k] for k in PHASES])
            assert r["converged"], r
    return float(np.mean(times)), int(round(np.mean(iters))), sim.particle_count, np.mean(phases, axis=0)


def timing_table(sizes=(64, 128), compare_at=None):
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"Seconds per step, tank half full, sphere (r = 0.15 of the box) moving down at 0.5 m/s, dt = 1/60 s; "
          f"{os.cpu_count()} CPUs, load average {load:.1f} at the start")
    short = ("partcl", "φ adv", "reinit", "u adv", "p setup", "p solve", "p updt")
    print(f"{'grid':>6} {'precond':>9} {'s/step':>7} {'PCG its':>8} {'particles':>10} | " + " ".join(f"{x:>7}" for x in short))
    rows = [(n, "multigrid") for n in sizes]
    if compare_at:
        rows.append((compare_at, "mic0"))
    for n, pre in rows:
        t, it, p, ph = step_timing(n, preconditioner=pre)
        print(f"{n:>5}³ {pre:>9} {t:>7.2f} {it:>8} {p:>10,} | " + " ".join(f"{x:>7.3f}" for x in ph))
    print("(phase columns: seconds per step in marker particles, φ advection, reinitialization, velocity advection +"
          " forces, projection set-up, pressure solve, pressure update + extrapolation)\n")


CAUSES = ("correction", "outflow", "unexplained")
STEP_PHASES = ("solid", "advection", "particles", "reinit")
# (label, scene, volume correction on?, frames or None for the scene's own). bear-pour runs twice:
# its targets are with the correction off and on.
VOLUME_RUNS = (("pool", "pool", None, None), ("bear-pour", "bear-pour", False, None), ("bear-pour", "bear-pour", True, None),
               ("bear-water", "bear-water", None, None), ("whale-breach", "whale-breach", None, None),
               ("dam-break", "dam-break", None, None))


def volume_run(name: str, correction: bool | None, frames: int | None) -> tuple[dict, list[dict]]:
    """Runs scene `name` at its default resolution (hair-in-water scenes coupled, at the hair
    scale 0.01) with the volume correction as the scene has it (None) or forced; returns
    (the water scene's grid and params, per-frame stats)."""
    from kdsm import coupling, scenes

    if name in scenes.coupled_names():
        scene = scenes.build_coupled(name)
        if correction is not None:
            scene.water.params["volume_correction"] = correction
        with tempfile.TemporaryDirectory() as tmp:
            st = coupling.run_coupled(scene, Path(tmp) / name, frames=frames)
        return {"dims": scene.water.dims, "params": scene.water.params}, st["frames"]
    scene = scenes.build_water(name)
    if correction is not None:
        scene.params["volume_correction"] = correction
    opts = scenes.water_run_options(scene)
    return {"dims": scene.dims, "params": scene.params}, water.simulate(scene, frames, forcing=opts.get("forcing"))


def volume_table(runs=VOLUME_RUNS, only=None):
    print("Water volume over each scene's shot at its default resolution (m³; changes summed over the frames;"
          " drift = (end - start) / start)")
    head = f"{'scene':>13} {'grid':>10} {'frames':>6} {'corr':>4} {'start':>8} {'end':>8} {'drift %':>8} | " + \
        " ".join(f"{c:>11}" for c in CAUSES) + " | " + " ".join(f"{p:>9}" for p in STEP_PHASES)
    print(head)
    rows = []
    for label, name, corr, frames in runs:
        if only and label not in only:
            continue
        t = time.perf_counter()
        info, fr = volume_run(name, corr, frames)
        v0, v1 = fr[0]["water_volume"], fr[-1]["water_volume"]
        on = bool(info["params"].get("volume_correction", False))
        tot = {k: sum(f.get(f"volume_{k}", 0.0) for f in fr[1:]) for k in CAUSES + STEP_PHASES}
        rows.append({"scene": label, "correction": on, "start": v0, "end": v1, "drift": (v1 - v0) / v0, **tot})
        print(f"{label:>13} {'x'.join(map(str, info['dims'])):>10} {len(fr):>6} {'on' if on else 'off':>4} {v0:>8.4f} {v1:>8.4f} "
              f"{100 * (v1 - v0) / v0:>+8.2f} | " + " ".join(f"{tot[c]:>+11.5f}" for c in CAUSES) + " | " +
              " ".join(f"{tot[p]:>+9.5f}" for p in STEP_PHASES) + f"   ({time.perf_counter() - t:.0f} s)", flush=True)
    print("(correction: water the volume correction's divergence source added; outflow: left through open walls;"
          " unexplained: change - correction + outflow, what the numerics lost or gained. Phases: the same change"
          " split over setting the solids, φ advection, the marker particles' corrections, reinitialization)\n")
    return rows


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    only = None
    if "--scenes" in sys.argv:
        only = set(sys.argv[sys.argv.index("--scenes") + 1].split(","))
    if "--volume-only" not in sys.argv:
        zalesak_table((25, 50) if quick else (50, 100))
        dam_break_table(6 if quick else 10)
        timing_table((32, 48) if quick else (64, 128), compare_at=48 if quick else 128)
    volume_table(only=only)
