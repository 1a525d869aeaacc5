"""What a pour emits: a nozzle (kdsm-core water/sources.rs) pouring 0.05 m³/s straight down
into a closed 0.5 x 0.6 x 0.5 m tank for 0.3 s, at 2 and 4 cells of nozzle radius, with the
volume correction on. Prints the volume the sources added against rate × time plus the
nozzle's own water, the water gained and the budget's unexplained remainder.

    python benchmarks/water_sources.py
"""
from __future__ import annotations

import numpy as np

from kdsm import _core
from kdsm.water import cell_centers

RATE, START, END, RADIUS, Y = 0.05, 0.1, 0.4, 0.1, 0.45
BOX = (0.5, 0.6, 0.5)


def nozzle_volume(c: np.ndarray, p: np.ndarray, h: float) -> float:
    """The nozzle's region on the grid, m³: within RADIUS of the vertical axis and h of its
    plane, and the half ball on its upstream (upper) face."""
    q = c - p
    dr, da = np.hypot(q[:, 0], q[:, 2]) - RADIUS, np.abs(q[:, 1]) - h
    d = np.minimum(np.maximum(dr, da), 0) + np.hypot(np.maximum(dr, 0), np.maximum(da, 0))
    d = np.minimum(d, np.linalg.norm(q - [0.0, h, 0.0], axis=1) - RADIUS)
    return float(np.clip(0.5 - d / h, 0, 1).sum() * h ** 3)


def pour(h: float) -> dict:
    dims = tuple(int(round(b / h)) for b in BOX)
    c = cell_centers(dims, h, (0.0, 0.0, 0.0))
    sim = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), c[:, 1] - 0.15, ["closed"] * 6, volume_correction=True,
                         max_substeps=16)
    p = np.array([BOX[0] / 2, Y, BOX[2] / 2])
    sim.add_source(list(p), RADIUS, [0.0, -1.0, 0.0], RATE, START, END)
    v0, sources, unexplained = sim.volume(), 0.0, 0.0
    for _ in range(12):
        st = sim.advance(1 / 24)
        sources += st["volume_sources"]
        unexplained += st["volume_unexplained"]
    return {"h": h, "nominal": RATE * (END - START), "nozzle": nozzle_volume(c, p, h), "sources": sources,
            "gained": sim.volume() - v0, "unexplained": unexplained}


if __name__ == "__main__":
    print("nozzle radius 0.1 m, 0.05 m³/s for 0.3 s; volumes m³, % of rate × time")
    print(f"{'cells/r':>7} {'rate×t':>8} {'nozzle':>8} {'sources':>8} {'excess %':>8} {'gained':>8} {'unexpl. %':>9}")
    for h in (0.05, 0.025):
        r = pour(h)
        excess = 100 * (r["sources"] - r["nominal"] - r["nozzle"]) / r["nominal"]
        print(f"{RADIUS / h:>7.0f} {r['nominal']:>8.5f} {r['nozzle']:>8.5f} {r['sources']:>8.5f} {excess:>+8.1f} "
              f"{r['gained']:>8.5f} {100 * r['unexplained'] / r['nominal']:>+9.1f}")
