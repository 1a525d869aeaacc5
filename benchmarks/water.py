"""Water benchmark and validation tables (`make bench`):

1. Zalesak's slotted disk after one rotation: area loss with and without marker particles at
   two resolutions.
2. Dam break: surge front against Martin & Moyce (1952).
3. Seconds per step at 64³ and 128³ with a moving solid sphere in a tank.
"""
import sys
import time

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
    print("(area loss = (A0 - A) / A0; negative = gain)\n")


def dam_break_table(cells_per_a=10):
    a = 0.2
    s = dam_break.build(a=a, cells_per_a=cells_per_a, duration=0.45)
    fronts = []
    water.simulate(s, on_frame=lambda f, sim, solid, st: fronts.append(dam_break.front_position(sim.phi(), s.dims, s.h)))
    T = np.arange(len(fronts)) / s.fps * np.sqrt(2 * 9.81 / a)
    Z = np.array(fronts) / a
    print(f"Dam break, a = {a} m, {cells_per_a} cells per a, grid {'x'.join(map(str, s.dims))}: front Z = x/a at T = t sqrt(2g/a)")
    print(f"{'T':>6} {'Martin & Moyce':>15} {'kdsm':>8}")
    for t_ref, z_ref in zip(dam_break.MARTIN_MOYCE_T, dam_break.MARTIN_MOYCE_Z):
        if t_ref <= T[-1]:
            print(f"{t_ref:>6.2f} {z_ref:>15.2f} {np.interp(t_ref, T, Z):>8.2f}")
    print()


def step_timing(n, steps=3):
    h = 1.0 / n
    dims = (n, n, n)
    c = water.cell_centers(dims, h, (0, 0, 0))
    sim = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), c[:, 1] - 0.5, ["closed"] * 3 + ["open"] + ["closed"] * 2)
    speed = np.array([0.0, -0.5, 0.0])
    times, iters = [], []
    for s in range(steps + 1):
        centre = np.array([0.5, 0.65 - 0.5 * s / 60, 0.5])
        phi = np.linalg.norm(c - centre, axis=1) - 0.15
        sim.set_solid(phi, np.tile(speed, (len(c), 1)))
        t = time.perf_counter()
        r = sim.step(1 / 60)
        if s > 0:
            times.append(time.perf_counter() - t)
            iters.append(r["pressure_iterations"])
    return float(np.mean(times)), int(np.mean(iters)), sim.particle_count


def timing_table(sizes=(64, 128)):
    import os

    print(f"Seconds per step, tank half full, sphere (r = 0.15 of the box) moving down at 0.5 m/s, dt = 1/60 s; "
          f"{os.cpu_count()} CPUs")
    print(f"{'grid':>6} {'s/step':>8} {'PCG iters':>10} {'particles':>10}")
    for n in sizes:
        t, it, p = step_timing(n)
        print(f"{n:>5}³ {t:>8.2f} {it:>10} {p:>10,}")
    print()


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    zalesak_table((25, 50) if quick else (50, 100))
    dam_break_table(6 if quick else 10)
    timing_table((32, 48) if quick else (64, 128))
