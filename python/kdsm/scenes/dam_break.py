"""Dam break (validation): a water column a wide and 2a high collapses in a closed tank
(Martin & Moyce 1952, n² = 2), in a 3D slab a few cells thick. The scene is the scene file
`files/dam-break.toml` (water alone); this module holds the measured surge front it is
checked against and the scene at other resolutions."""
from __future__ import annotations

import numpy as np

# Surge front of Martin & Moyce (1952), Phil. Trans. R. Soc. A 244, 312-324, column of width a
# and height 2a (n² = 2): T = t sqrt(2 g / a), Z = x / a. Checked against two public
# reproductions of the paper's data: the same 15 points, "Table 2 and 6", in Ocellaris'
# scripts/plot_dam_break.py (which uses n² = 2 and T = t sqrt(g/a) n), and the digitized
# Figure 3 curves for n² = 2 in PySPH's examples/db_exp_data.py (a = 1.125 in and 2.25 in),
# which agree with these points within about 0.1 in Z at the same T.
MARTIN_MOYCE_T = np.array([0.41, 0.84, 1.19, 1.43, 1.63, 1.83, 1.98, 2.20, 2.32, 2.51, 2.65, 2.83, 2.98, 3.11, 3.33])
MARTIN_MOYCE_Z = np.array([1.11, 1.22, 1.44, 1.67, 1.89, 2.11, 2.33, 2.56, 2.78, 3.00, 3.22, 3.44, 3.67, 3.89, 4.11])


def column_width(water: dict) -> float:
    """a, m: the width of the file's water column (its +x face; it starts past x = 0)."""
    (lo, hi), = water["columns"]
    return hi[0] - water["box"][0][0]


def build(cells_per_a: int = 10, duration: float | None = None):
    """The scene file's WaterScene with `cells_per_a` cells across the column (the slab kept
    3 cells thick) and run for `duration` s (default the file's)."""
    from kdsm import driver
    from kdsm.scenes import scene_file

    sf = scene_file("dam-break")
    w = sf.water
    h = column_width(w) / cells_per_a
    (x0, y0, z0), (x1, y1, _) = w["box"]
    sf.water = driver.regrid({**w, "box": ((x0, y0, z0), (x1, y1, z0 + 3 * h))}, h)
    if duration is not None:
        sf.water["duration"] = float(duration)
    return driver.job(sf).scene


def front_position(phi: np.ndarray, dims, h: float) -> float:
    """x of the surge front, m: the furthest zero crossing of φ along the bottom cell row
    (mid-depth in z)."""
    nx, ny, nz = dims
    row = phi.reshape(nz, ny, nx)[nz // 2, 0, :]
    wet = np.nonzero(row < 0)[0]
    if len(wet) == 0:
        return 0.0
    i = wet.max()
    if i + 1 >= nx:
        return nx * h
    t = row[i] / (row[i] - row[i + 1])
    return (i + 0.5 + t) * h
