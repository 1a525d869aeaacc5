"""Solids in the tank other than the body (`[[water.solids]]`, docs/scene-files.md): a sphere
whose centre is keyed over time and a ground whose height follows a profile along z, and
the union of several solids (the body's included) that the water sees.

A solid of one frame is a kdsm.water.Solid: signed distance `phi` (N,) m at the cell centres
(negative inside) and `velocity` (N,3) m/s, with a mesh for output when it has one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdsm.water import Solid

#: The band (in cells) outside a moving solid's surface where the water sees its velocity,
#: as kdsm.water.mesh_solid's for a body.
VELOCITY_BAND_CELLS = 2.5


def sphere_mesh(r: float, levels: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A sphere of radius `r` m about the origin: the octahedron subdivided `levels` times,
    (vertices (V,3) f32 m, triangles (T,3) u32), outward."""
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    t = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    verts = list(v)
    for _ in range(levels):
        mid = {}
        nt = []
        for a, b, c in t:
            m = []
            for x, y in ((a, b), (b, c), (c, a)):
                key = (min(x, y), max(x, y))
                if key not in mid:
                    p = 0.5 * (verts[x] + verts[y])
                    verts.append(p / np.linalg.norm(p))
                    mid[key] = len(verts) - 1
                m.append(mid[key])
            nt += [[a, m[0], m[2]], [m[0], b, m[1]], [m[2], m[1], c], [m[0], m[1], m[2]]]
        t = np.array(nt)
    return (np.array(verts) * r).astype(np.float32), t.astype(np.uint32)


@dataclass(frozen=True)
class Sphere:
    """A ball of `radius` m whose centre follows `keys` ((t s, (x, y, z) m), ...), t
    increasing: linear between keys and held outside them. Its velocity at t is the slope of
    the key segment that ends at or after t (the motion over the frame that led to t, as a
    body's velocity is its motion since the last frame), 0 outside the keys."""

    radius: float
    keys: tuple

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(centre (3,) m, velocity (3,) m/s) at time `t` s."""
        times = [k[0] for k in self.keys]
        points = [np.asarray(k[1], float) for k in self.keys]
        if t <= times[0]:
            return points[0], np.zeros(3)
        if t > times[-1]:
            return points[-1], np.zeros(3)
        i = max(j for j in range(len(times) - 1) if times[j] < t)
        slope = (points[i + 1] - points[i]) / (times[i + 1] - times[i])
        if t == times[i + 1]:
            return points[i + 1], slope
        return points[i] + (points[i + 1] - points[i]) * ((t - times[i]) / (times[i + 1] - times[i])), slope

    def solid(self, centers: np.ndarray, t: float, h: float) -> Solid:
        p, v = self.at(t)
        phi = np.linalg.norm(centers - p, axis=1) - self.radius
        vel = np.zeros((len(centers), 3))
        vel[phi < VELOCITY_BAND_CELLS * h] = v
        sv, st = sphere_mesh(self.radius)
        return Solid(phi, vel, sv + p.astype(np.float32), st)


@dataclass(frozen=True)
class Ground:
    """Ground under the water: its height y (m) along z follows `profile` ((z, y), ...), z
    increasing, linear between the points and flat beyond the ends. φ is the height above it
    times the cosine of its slope (the distance to a straight slope, away from its kinks), at
    rest."""

    profile: tuple

    def height(self, z: np.ndarray) -> np.ndarray:
        """The ground's height (m) at `z` (m): a sum of ramps, one per segment."""
        z = np.asarray(z, float)
        (z0, y0), rest = self.profile[0], self.profile[1:]
        y = np.full(z.shape, float(y0))
        for (za, ya), (zb, yb) in zip(self.profile, rest):
            y = y + (yb - ya) * np.clip((z - za) / (zb - za), 0.0, 1.0)
        return y

    def solid(self, centers: np.ndarray) -> Solid:
        z = centers[:, 2]
        cos = np.ones(len(centers))
        for (za, ya), (zb, yb) in zip(self.profile, self.profile[1:]):
            slope = (yb - ya) / (zb - za)
            cos = np.where((z > za) & (z < zb), np.sqrt(1 + slope * slope), cos)
        return Solid((centers[:, 1] - self.height(z)) / cos, np.zeros((len(centers), 3)))


def union(solids: list[Solid]) -> Solid | None:
    """The solids together: φ the smallest, the velocity that of the nearest solid at each
    cell, the meshes concatenated (None: no solid)."""
    solids = [s for s in solids if s is not None]
    if not solids:
        return None
    out = Solid(np.array(solids[0].phi, float), np.array(solids[0].velocity, float), solids[0].vertices,
                solids[0].triangles)
    for s in solids[1:]:
        nearer = s.phi < out.phi
        out.phi = np.where(nearer, s.phi, out.phi)
        out.velocity[nearer] = s.velocity[nearer]
        if s.vertices is not None:
            if out.vertices is None:
                out.vertices, out.triangles = s.vertices, s.triangles
            else:
                out.triangles = np.concatenate([out.triangles, s.triangles + len(out.vertices)]).astype(np.uint32)
                out.vertices = np.concatenate([out.vertices, s.vertices])
    return out


@dataclass
class TankSolids:
    """The `[[water.solids]]` of a scene as a per-frame function: `items` (Sphere, Ground) at
    the cell `centers` (N,3) m of cells of `h` m, frame f at t = f / `fps` s, with `body(f)`
    (a Solid or None: the body, when it is a solid) among them."""

    items: tuple
    centers: np.ndarray
    h: float
    fps: float
    body: object = None

    def __call__(self, f: int) -> Solid | None:
        t = f / self.fps
        own = [s.solid(self.centers, t, self.h) if isinstance(s, Sphere) else s.solid(self.centers)
               for s in self.items]
        return union([self.body(f) if self.body is not None else None, *own])


def from_section(solids: list[dict]) -> tuple:
    """The validated `[[water.solids]]` tables (kdsm.sections.water_section) as Sphere and
    Ground."""
    out = []
    for s in solids:
        if s["kind"] == "sphere":
            out.append(Sphere(s["radius"], tuple((t, tuple(p)) for t, p in s["position"])))
        else:
            out.append(Ground(tuple(map(tuple, s["profile"]))))
    return tuple(out)
