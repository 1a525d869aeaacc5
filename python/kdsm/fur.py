"""Fur on any body: roots scattered by area x density, strands grown in kdsm._core; the
density can come from a box region of the rest pose (`region_density`)."""
from __future__ import annotations

import numpy as np

from kdsm import _core
from kdsm.body import Body
from kdsm.groom import Groom


def generate_fur(
    body: Body,
    strands: int,
    particles: int,
    *,
    length: float | None = None,
    length_jitter: float = 0.2,
    density: np.ndarray | None = None,
    bend: float = 0.6,
    comb: tuple[float, float, float] = (0.0, -1.0, 0.0),
    curl: float = 0.0,
    curl_turns: float = 2.0,
    noise: float | None = None,
    root_width: float | None = None,
    tip_ratio: float = 0.15,
    seed: int = 0,
) -> Groom:
    """Grows `strands` strands with exactly `particles` particles in total over the body's rest mesh.

    length        mean strand length, metres (default 4% of body.size())
    length_jitter relative length variation (lengths uniform in length * (1 +- jitter))
    density       (N,) per-vertex weight in [0,1] multiplying the area, or None for uniform
    bend          radians the strand turns from the surface normal toward `comb`, root to tip
    comb          world direction the strands lean toward (projected onto the tangent plane)
    curl          helix radius, metres; curl_turns turns per strand
    noise         smooth random wander, metres (default 3% of length)
    root_width    render width at the root, metres (default 0.05% of body.size()); tapers to
                  tip_ratio * root_width at the tip
    Particles are split over strands in proportion to strand length (each strand >= 2).
    """
    if strands < 1:
        raise ValueError("strands must be >= 1")
    if particles < 2 * strands:
        raise ValueError(f"particles ({particles}) must be at least 2 per strand ({2 * strands})")
    size = body.size()
    length = 0.04 * size if length is None else float(length)
    noise = 0.03 * length if noise is None else float(noise)
    root_width = 5e-4 * size if root_width is None else float(root_width)
    vertices = np.ascontiguousarray(body.rest_vertices, dtype=np.float32)
    triangles = np.ascontiguousarray(body.triangles, dtype=np.uint32)
    if density is not None:
        density = np.ascontiguousarray(density, dtype=np.float32)

    root_triangle, root_bary = _core.scatter_roots(vertices, triangles, int(strands), int(seed), density)
    lengths = _core.jittered_lengths(int(strands), length, float(length_jitter), int(seed))
    counts = _core.distribute_particles(lengths, int(particles), 2)
    points, offsets = _core.grow_strands(
        vertices, triangles, root_triangle, root_bary, counts,
        length, float(length_jitter), float(bend), tuple(map(float, comb)),
        float(curl), float(curl_turns), noise, int(seed), lengths=lengths,
    )
    widths = _core.taper_widths(offsets, root_width, root_width * tip_ratio)
    return Groom(
        points=points,
        strand_offsets=offsets,
        root_triangle=root_triangle,
        root_bary=root_bary,
        widths=widths,
        attributes={"strand_length": lengths},
    )


def region_density(vertices: np.ndarray, lo, hi, falloff) -> np.ndarray:
    """(N,) float32 density in [0, 1] of the box `lo`..`hi` (3,) m over the rest `vertices`
    (N,3): per axis, 0 outside and on the faces, ramping to 1 `falloff[axis]` m inside (a hard,
    open box where the falloff is 0); the product over the three axes. Infinite bounds leave
    an axis open. Computed in the vertices' float32, as the built-in bodies' fur was."""
    v = np.asarray(vertices)
    out = None
    for k in range(3):
        x, a, b, f = v[:, k], float(lo[k]), float(hi[k]), float(falloff[k])
        if f > 0:
            d = np.clip((x - a) / f, 0.0, 1.0) * np.clip((b - x) / f, 0.0, 1.0)  # an open side: inf -> 1
        else:
            d = ((x > a) & (x < b)).astype(v.dtype)
        out = d if out is None else out * d
    return np.ascontiguousarray(out, np.float32)
