"""Styles and blendshape hair (docs/design.md §3.7).

A style is an `Embedding` in the reference KDSM of a groom with the dry groom's strand
topology (same strand count and particles per strand), plus that groom's per-segment rest
lengths and render parameters. Every style plays back through the deformed KDSM; a
per-particle wetness w ∈ [0,1] picks weights along a ramp of styles (default dry at 0,
sagged at 0.5, matted at 1), the blended targets go through the kinematic length
preservation and pushout at the groom's rest lengths (every style keeps them: a style
reshapes the hair, it does not regrow it), and the render parameters blend the same way.

The look lags the water by a per-particle interpolation speed k (1/s), dℓ/dt = k (u − ℓ),
integrated in closed form from the water curve at each frame's time, so frames stay
independent (see `kdsm_core::styles::wetness`).

Arrays: points (P,3) float32 m, strand_offsets (S+1,) uint32, per-particle (P,) float32.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kdsm import _core
from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom
from kdsm.tetmesh import Embedding, Kdsm, embed

log = logging.getLogger(__name__)

#: The default ramp: style name → wetness at which it is fully on.
DEFAULT_RAMP = {"dry": 0.0, "sagged": 0.5, "matted": 1.0}
#: Relative difference of a style groom's segment lengths from the groom's beyond which it is
#: rescaled with a warning: above the f32 rounding of a written and read sculpt.
LENGTH_TOLERANCE = 1e-5
#: Render parameter channels, in the order of `Render.row()`.
RENDER_CHANNELS = ("colour_r", "colour_g", "colour_b", "specular", "roughness", "width_scale")


@dataclass
class Render:
    """A style's render parameters: colour (linear RGB, [0,1]), specular and roughness
    ([0,1]), and a width scale multiplying the groom's per-particle widths."""

    colour: tuple[float, float, float] = (0.36, 0.25, 0.16)
    specular: float = 0.3
    roughness: float = 0.6
    width_scale: float = 1.0

    def row(self) -> list[float]:
        return [*map(float, self.colour), float(self.specular), float(self.roughness), float(self.width_scale)]


@dataclass
class Style:
    """One hairstyle bound into the KDSM.

    name          unique name
    knot          wetness at which this style is fully on (its place on the ramp)
    embedding     tet (P,) uint32 + bary (P,3) float32 in the reference KDSM
    rest_lengths  (P,) float32, m, segment lengths (0 at roots): the groom's (`keep_lengths`)
    render        render parameters
    """

    name: str
    knot: float
    embedding: Embedding
    rest_lengths: np.ndarray
    render: Render = field(default_factory=Render)


def segment_lengths(points: np.ndarray, strand_offsets: np.ndarray) -> np.ndarray:
    """(P,) float32: length of the segment ending at each particle (0 at roots)."""
    seg = np.zeros(len(points), np.float32)
    seg[1:] = np.linalg.norm(np.diff(points.astype(np.float64), axis=0), axis=1)
    seg[strand_offsets[:-1].astype(np.int64)] = 0.0
    return seg


def check_topology(points: np.ndarray, groom: Groom, what: str = "style groom") -> None:
    """Raises KdsmError unless `points` has one row per particle of `groom`."""
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] != groom.particle_count:
        raise KdsmError(f"{what}: expected ({groom.particle_count},3) points (the dry groom's topology), "
                        f"got {points.shape}")


def keep_lengths(points: np.ndarray, groom: Groom, what: str = "style groom") -> np.ndarray:
    """(P,3) float32: a style groom `points` (P,3) with the groom's segment lengths. A style
    reshapes the hair, it does not regrow it: a groom whose segments differ from the groom's
    by more than LENGTH_TOLERANCE (relative; an imported sculpt) is rescaled along each strand
    (every segment keeps its direction, the root stays), with a warning naming it."""
    rest = np.ascontiguousarray(groom.rest_lengths(), np.float32)
    out, before = _core.style_rescale_lengths(np.ascontiguousarray(points, np.float32), groom.strand_offsets, rest)
    if before > LENGTH_TOLERANCE:
        log.warning("%s: segment lengths differ from the groom's by up to %.3g (relative); rescaled along each "
                    "strand to the groom's", what, before)
    return out


def bind_style(kdsm: Kdsm, groom: Groom, name: str, points: np.ndarray, knot: float,
               render: Render | None = None) -> Style:
    """Binds a rest-pose groom (`points` (P,3), the dry groom's topology) into the KDSM as a
    style with the groom's rest lengths (`keep_lengths`)."""
    check_topology(points, groom)
    points = keep_lengths(points, groom, f"style {name!r}")
    return Style(name=name, knot=float(knot), embedding=embed(kdsm, points),
                 rest_lengths=groom.rest_lengths(), render=render or Render())


class StyleSet:
    """The styles of one groom in one KDSM, ordered along the ramp by their knots."""

    def __init__(self, styles: list[Style] | None = None):
        self._styles: dict[str, Style] = {}
        for s in styles or []:
            self.add(s)

    def add(self, style: Style) -> None:
        """Adds `style`; its name and knot must be new."""
        if style.name in self._styles:
            raise KdsmError(f"styles: a style named {style.name!r} exists already")
        if any(abs(s.knot - style.knot) < 1e-9 for s in self._styles.values()):
            raise KdsmError(f"styles: another style sits at knot {style.knot}")
        if self._styles:
            p = next(iter(self._styles.values())).rest_lengths.shape[0]
            if style.rest_lengths.shape[0] != p:
                raise KdsmError(f"styles: {style.name!r} has {style.rest_lengths.shape[0]} particles, expected {p}")
        self._styles[style.name] = style

    def remove(self, name: str) -> Style:
        """Removes and returns the style `name`."""
        if name not in self._styles:
            raise KdsmError(f"styles: no style named {name!r} (have {', '.join(self.names()) or 'none'})")
        return self._styles.pop(name)

    def names(self) -> list[str]:
        """Style names in ramp order."""
        return [s.name for s in self.ordered()]

    def ordered(self) -> list[Style]:
        return sorted(self._styles.values(), key=lambda s: s.knot)

    def __getitem__(self, name: str) -> Style:
        return self._styles[name]

    def __len__(self) -> int:
        return len(self._styles)

    def knots(self) -> np.ndarray:
        return np.array([s.knot for s in self.ordered()], np.float32)

    def save(self, path: str | Path) -> Path:
        """Writes every style to one .npz (beside the KDSM's files)."""
        path = Path(path)
        data = {"names": np.array(self.names()), "knots": self.knots(),
                "render": np.array([s.render.row() for s in self.ordered()], np.float32)}
        for i, s in enumerate(self.ordered()):
            data[f"tet_{i}"] = s.embedding.tet
            data[f"bary_{i}"] = s.embedding.bary
            data[f"rest_{i}"] = s.rest_lengths
            data[f"outside_{i}"] = np.array(s.embedding.outside)
        tmp = path.with_name(f".{path.name}.tmp.npz")
        np.savez(tmp, **data)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "StyleSet":
        with np.load(path) as z:
            out = cls()
            for i, name in enumerate(z["names"]):
                r = z["render"][i]
                out.add(Style(name=str(name), knot=float(z["knots"][i]),
                              embedding=Embedding(z[f"tet_{i}"], z[f"bary_{i}"], int(z[f"outside_{i}"])),
                              rest_lengths=z[f"rest_{i}"],
                              render=Render((float(r[0]), float(r[1]), float(r[2])), float(r[3]), float(r[4]),
                                            float(r[5]))))
        return out

    # --- per frame ---

    def blend(self, kdsm_vertices: np.ndarray, kdsm: Kdsm, groom: Groom, wetness: np.ndarray,
              body_vertices: np.ndarray, body: Body, *, thickness: float, pushout_iterations: int = 8,
              kdsm_phi: np.ndarray | None = None, out: np.ndarray | None = None):
        """(P,3) hair positions and the report dict: the styles through the deformed KDSM,
        blended by `wetness` (P,) along the ramp, then length preservation and pushout (by the
        KDSM-carried distance `kdsm_phi` (V,) when given, else the exact deformed body).
        `out` (P,3) float32: written into and returned instead of a new array."""
        if not len(self):
            raise KdsmError("styles: the style set is empty")
        st = self.ordered()
        roots = _core.root_positions(body_vertices, body.triangles, groom.root_triangle, groom.root_bary)
        return _core.style_blend_step(
            kdsm_vertices, kdsm.tets, groom.strand_offsets, [s.embedding.tet for s in st],
            [s.embedding.bary for s in st], [s.rest_lengths for s in st], self.knots(),
            np.ascontiguousarray(wetness, np.float32), roots, body_vertices, body.triangles, float(thickness),
            int(pushout_iterations), kdsm_phi=None if kdsm_phi is None else np.ascontiguousarray(kdsm_phi, np.float32),
            root_triangle=np.ascontiguousarray(groom.root_triangle, np.uint32), out=out)

    def attributes(self, wetness: np.ndarray, groom: Groom,
                   out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Per-point render primvars blended by `wetness` (P,): colour (P,3), specular (P,),
        roughness (P,), widths (P,) m. `out`: a dict of those four float32 arrays (e.g. the
        previous frame's) to write into and return instead of new ones."""
        values = np.array([s.render.row() for s in self.ordered()], np.float32)
        colour, specular, roughness, widths = _core.style_primvars(
            self.knots(), values, np.ascontiguousarray(wetness, np.float32),
            np.ascontiguousarray(groom.widths, np.float32),
            out=None if out is None else tuple(out[k] for k in ("colour", "specular", "roughness", "widths")))
        return {"colour": colour, "specular": specular, "roughness": roughness, "widths": widths}


# --- wetness sources and the interpolation speed ---


class _OneCurve:
    """A wetness source with one water curve for every particle (`curve(groom)`: key times s,
    values, scale, per-particle level (P,)); `look` follows it in closed form."""

    def look(self, groom: Groom, speed: np.ndarray, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """(P,) float32 in [0,1]: each particle's look at time `t` (s) at `speed` (P,) float32
        1/s (inf: no lag), into `out` (P,) when given."""
        # The curve and the per-particle levels are the same every frame: built once per groom.
        cache = self.__dict__.get("_curve")
        if cache is None or cache[0] is not groom:
            times, values, scale, level = self.curve(groom)
            cache = self.__dict__["_curve"] = (groom, times, values, float(scale),
                                                np.ascontiguousarray(level, np.float32))
        _, times, values, scale, level = cache
        return _core.lagged_wetness(times, values, scale, level, speed, float(t), out=out)


@dataclass
class WetnessCurve(_OneCurve):
    """Wetness over time, the same for every particle: piecewise linear keys (s, [0,1])."""

    times: list[float]
    values: list[float]

    def curve(self, groom: Groom):
        return list(map(float, self.times)), list(map(float, self.values)), 1.0, np.zeros(groom.particle_count, np.float32)


@dataclass
class WaterLine(_OneCurve):
    """A rising water line: height (m, +y) over time (piecewise linear keys); a particle is
    fully wet `band` m below the line, dry above it (its rest-pose height is used)."""

    times: list[float]
    heights: list[float]
    band: float = 0.1

    def curve(self, groom: Groom):
        if not self.band > 0:
            raise KdsmError(f"water.band: expected a positive length, got {self.band}")
        level = np.ascontiguousarray(groom.points[:, 1], np.float32)
        return list(map(float, self.times)), list(map(float, self.heights)), 1.0 / float(self.band), level


@dataclass
class RegionWetness:
    """Wetness keyed per body region. `keys` maps a joint-name substring to its keys (times
    s, strictly increasing; wetness values in [0,1]; linear between keys, held outside them).
    A region is the strands whose root's dominant joint has a name containing it (as
    `[hair] simulate_regions`, `kdsm.dynamics.region_strands`); every particle of a strand
    takes its root's region's wetness, a strand in several regions the first listed's, and a
    strand in none `default`. `strand_region` (S,) uint32: each strand's index in `keys`
    (len(keys): none), from `bind` when not given."""

    keys: dict[str, tuple[list[float], list[float]]]
    default: float = 0.0
    strand_region: np.ndarray | None = None

    def bind(self, body: Body, groom: Groom) -> np.ndarray:
        """(S,) uint32 `strand_region` of `groom` on `body` (kept); KdsmError naming a region
        that matches no joint."""
        if self.strand_region is None:
            self.strand_region = strand_regions(body, groom, list(self.keys))
        return self.strand_region

    def look(self, groom: Groom, speed: np.ndarray, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """(P,) float32 in [0,1]: each particle's look at time `t` (s) following its region's
        wetness at `speed` (P,) float32 1/s (inf: no lag), into `out` (P,) when given."""
        if self.strand_region is None:
            raise KdsmError("styles.wetness.regions: not bound to a body (RegionWetness.bind)")
        cache = self.__dict__.get("_region")
        if cache is None or cache[0] is not groom:
            counts = np.diff(groom.strand_offsets.astype(np.int64))
            particle = np.ascontiguousarray(np.repeat(np.asarray(self.strand_region, np.uint32), counts))
            cache = self.__dict__["_region"] = (groom, particle)
        times = [list(map(float, k[0])) for k in self.keys.values()] + [[0.0]]
        values = [list(map(float, k[1])) for k in self.keys.values()] + [[float(self.default)]]
        return _core.lagged_wetness_regions(times, values, cache[1], speed, float(t), out=out)


def strand_regions(body: Body, groom: Groom, names: list[str], where: str = "styles.wetness.regions") -> np.ndarray:
    """(S,) uint32: each strand's region, the index in `names` of the first joint-name
    substring its root's dominant joint contains (kdsm.dynamics.region_strands), len(names)
    for none. KdsmError naming `where`.NAME for a name that matches no joint."""
    from kdsm.dynamics import region_strands

    out = np.full(groom.strand_count, len(names), np.uint32)
    for i in reversed(range(len(names))):  # the first listed wins
        out[region_strands(body, groom, [names[i]], what=f"{where}.{names[i]}")] = i
    return out


def lagged_wetness(source, groom: Groom, speed: np.ndarray, t: float) -> np.ndarray:
    """(P,) float32 in [0,1]: each particle's look at time `t` (s), following the water of
    `source` (WetnessCurve, WaterLine or a bound RegionWetness) at `speed` (P,) 1/s (inf: no
    lag), in closed form."""
    return source.look(groom, np.ascontiguousarray(speed, np.float32), t)


def vertex_field_at_particles(kdsm: Kdsm, embedding: Embedding, values: np.ndarray) -> np.ndarray:
    """(P,) float32: a scalar field given at the KDSM vertices (V,), interpolated to the
    particles through `embedding` (continuous and piecewise linear over the tets)."""
    v = np.zeros((kdsm.vertex_count, 3), np.float32)
    v[:, 0] = values
    return np.ascontiguousarray(_core.reconstruct(v, kdsm.tets, embedding.tet, embedding.bary)[:, 0])


def region_speed(kdsm: Kdsm, embedding: Embedding, body: Body, regions: dict[str, float], default: float) -> np.ndarray:
    """(P,) float32 interpolation speed, 1/s, by body region: each joint whose name contains a
    key of `regions` gets that speed (others `default`); the KDSM vertices blend the joint
    speeds by their smoothed skin weights, and the particles interpolate those, so the field
    varies smoothly over the body."""
    if not regions:  # one speed everywhere (inf, no lag, stays exactly inf)
        return np.full(embedding.tet.shape[0], float(default), np.float32)
    names = body.skeleton.names if body.skeleton is not None else []
    # A finite stand-in for inf ("no lag"), so that zero skin weights do not make 0 x inf.
    k = np.full(kdsm.skin_weights.shape[1], min(float(default), 1e30), np.float64)
    for j, n in enumerate(names):
        for key, speed in regions.items():
            if key in n:
                k[j] = float(speed)
    w = kdsm.skin_weights.astype(np.float64)
    per_vertex = (w @ k) / np.maximum(w.sum(axis=1), 1e-12)
    return vertex_field_at_particles(kdsm, embedding, per_vertex.astype(np.float32))


def height_speed(points: np.ndarray, low: float, high: float, speed_low: float, speed_high: float) -> np.ndarray:
    """(P,) float32: a procedural speed field, `speed_low` below height `low` (m), `speed_high`
    above `high`, smoothstep in between."""
    x = np.clip((points[:, 1].astype(np.float64) - low) / max(high - low, 1e-9), 0.0, 1.0)
    s = x * x * (3 - 2 * x)
    return (speed_low + (speed_high - speed_low) * s).astype(np.float32)


# --- style makers: each returns a rest-pose groom (P,3) to bind ---


def _roots(groom: Groom) -> np.ndarray:
    return np.ascontiguousarray(groom.points[groom.strand_offsets[:-1].astype(np.int64)], np.float32)


def clump_points(groom: Groom, *, spacing: float | None = None, count: int | None = None, strength: float = 0.7,
                 profile: float = 1.5, points: np.ndarray | None = None) -> np.ndarray:
    """A clumped groom: cluster-centre strands chosen by root `spacing` (m) or evenly over the
    strand order by `count`; every strand pulled toward its nearest centre, `strength` of the
    way at the tip, growing from the root as t^`profile` (a geometric operation)."""
    pts = np.ascontiguousarray(groom.points if points is None else points, np.float32)
    roots = _roots(groom)
    if (spacing is None) == (count is None):
        raise KdsmError("clump: give exactly one of spacing and count")
    if spacing is not None:
        centres = _core.clump_centres(roots, float(spacing))
    else:
        n = int(np.clip(count, 1, groom.strand_count))
        centres = np.unique(np.linspace(0, groom.strand_count - 1, n).round().astype(np.uint32))
    which = _core.clump_assign(roots, centres)
    centre_of = np.ascontiguousarray(centres[which], np.uint32)
    return _core.clump_strands(pts, groom.strand_offsets, centre_of, float(strength), float(profile))


def matte_points(groom: Groom, body: Body, *, offset: float | None = None, strength: float = 0.85,
                 clump_spacing: float | None = None, clump_strength: float = 0.9, iterations: int = 2) -> np.ndarray:
    """A matted groom: heavier wetting (strong clumping at `clump_spacing` m, default half the
    mean strand length) then the strands laid onto the rest body at `offset` m (default
    2e-3 x body size), `strength` of the way, lengths kept."""
    size = body.size()
    mean_len = float(np.add.reduceat(groom.rest_lengths(), groom.strand_offsets[:-1].astype(np.int64)).mean())
    sp = clump_spacing if clump_spacing is not None else 0.5 * mean_len
    clumped = clump_points(groom, spacing=sp, strength=clump_strength, profile=1.0)
    off = offset if offset is not None else 2e-3 * size
    return _core.matte_strands(clumped, groom.strand_offsets, body.rest_vertices, body.triangles, float(off),
                               float(strength), int(iterations))


def sag_points(kdsm: Kdsm, embedding: Embedding, groom: Groom, body: Body, *, hair_mass: float = 2.0,
               water_ratio: float = 3.0, k_anchor: float = 0.05, frames: int = 48, thickness: float | None = None):
    """A sagged groom and the settle report: the dynamic mesh of the KDSM settled under gravity
    with `hair_mass` kg of fur (spread by the embedding) soaked with `water_ratio` times its
    mass of water, tied to its reference pose by zero-length springs of `k_anchor` N (soft:
    the fur layer, not the body); the dry hair reconstructed through the settled mesh with
    its roots on the skin, dry lengths and pushout against the rest body."""
    m = _core.sag_vertex_mass(kdsm.vertex_count, kdsm.tets, embedding.tet, embedding.bary,
                              float(hair_mass) / max(groom.particle_count, 1))
    base = max(float(m.max()) * 1e-3, 1e-9)
    mass = np.ascontiguousarray(m + base)
    water = np.ascontiguousarray(m * float(water_ratio))
    settled, report = _core.sag_settle(kdsm.vertices, kdsm.tets, mass, water, int(frames), 1.0 / 24.0, float(k_anchor))
    th = thickness if thickness is not None else 1e-3 * body.size()
    roots = _roots(groom)
    pts, _ = _core.kinematic_step(settled, kdsm.tets, groom.strand_offsets, groom.rest_lengths(), embedding.tet,
                                  embedding.bary, roots, body.rest_vertices, body.triangles, float(th), 8)
    return pts, report


def import_points(path: str | Path, groom: Groom) -> np.ndarray:
    """A sculpted groom from a file with the dry groom's strand topology: .npz (`points`,
    optional `strand_offsets`) or USD (the first BasisCurves prim's points at the default time)."""
    path = Path(path)
    if not path.exists():
        raise KdsmError(f"{path}: no such groom file")
    if path.suffix == ".npz":
        with np.load(path) as z:
            if "points" not in z:
                raise KdsmError(f"{path}: field 'points' is missing")
            pts = np.asarray(z["points"], np.float32)
            offs = np.asarray(z["strand_offsets"]) if "strand_offsets" in z else None
    else:
        from pxr import Usd, UsdGeom

        stage = Usd.Stage.Open(str(path))
        prim = next((p for p in stage.Traverse() if p.IsA(UsdGeom.BasisCurves)), None)
        if prim is None:
            raise KdsmError(f"{path}: no BasisCurves prim")
        curves = UsdGeom.BasisCurves(prim)
        pts = np.asarray(curves.GetPointsAttr().Get(), np.float32)
        counts = np.asarray(curves.GetCurveVertexCountsAttr().Get(), np.int64)
        offs = np.concatenate([[0], np.cumsum(counts)])
    if offs is not None and not np.array_equal(np.asarray(offs, np.int64), groom.strand_offsets.astype(np.int64)):
        raise KdsmError(f"{path}: strand topology differs from the groom's (strand counts or particles per strand)")
    check_topology(pts, groom, str(path))
    return pts


# --- a scene's styles: built once per run from body.extras["styles"] ---


@dataclass
class StyleRun:
    """What a frame of a blendshape run needs: the styles, the water and the speed field."""

    styles: StyleSet
    source: object
    speed: np.ndarray
    fps: float
    pushout_iterations: int = 8

    def wetness(self, groom: Groom, frame: int, out: np.ndarray | None = None) -> np.ndarray:
        """(P,) float32: each particle's look at `frame`, into `out` (P,) when given."""
        # The speed as float32, once (no per-frame (P,) copies).
        cache = getattr(self, "_speed_cache", None)
        if cache is None or cache[0] is not self.speed:
            cache = self._speed_cache = (self.speed, np.ascontiguousarray(self.speed, np.float32))
        return self.source.look(groom, cache[1], float(frame / self.fps), out=out)


def _source(cfg: dict):
    if "water_line" in cfg:
        w = cfg["water_line"]
        return WaterLine(list(w["times"]), list(w["heights"]), float(w.get("band", 0.1)))
    if "regions" in cfg:
        r = cfg["regions"]
        return RegionWetness({k: (list(t), list(v)) for k, (t, v) in r["keys"].items()}, float(r.get("default", 0.0)),
                             r.get("strand_region"))
    if "wetness" in cfg:
        w = cfg["wetness"]
        return WetnessCurve(list(w["times"]), list(w["values"]))
    raise KdsmError("styles: give 'water_line', 'regions' or 'wetness'")


def build_style_run(cfg: dict, body: Body, groom: Groom, kdsm: Kdsm, embedding: Embedding, *,
                    thickness: float, bound: StyleSet | None = None) -> StyleRun:
    """The styles of `cfg` (body.extras["styles"]): `makers` maps a style name to its maker
    (`{"maker": "dry" | "clump" | "sag" | "matte" | "import", "knot": w, "render": {...}, ...}`),
    plus the water (`water_line`, `regions` (`keys`: region → (times, values), `default`,
    optional `strand_region` (S,)) or `wetness`) and the speed field (`speed`: `regions`,
    `default`). `bound`: styles made and bound before (e.g. loaded from a run's styles.npz),
    used instead of running the makers when they hold the same style names."""
    if bound is not None and (sorted(bound.names()) != sorted(cfg["makers"]) or not all(
            np.array_equal(s.rest_lengths, groom.rest_lengths()) for s in bound.ordered())):
        # Other styles, or ones bound before styles kept the groom's lengths: make them again.
        bound = None
    ss = bound if bound is not None else _make_styles(cfg, body, groom, kdsm, embedding, thickness)
    sp = cfg.get("speed", {})
    speed = region_speed(kdsm, embedding, body, dict(sp.get("regions", {})), float(sp.get("default", np.inf)))
    source = _source(cfg)
    if isinstance(source, RegionWetness):
        source.bind(body, groom)
    return StyleRun(ss, source, speed, body.fps)


def _make_styles(cfg: dict, body: Body, groom: Groom, kdsm: Kdsm, embedding: Embedding, thickness: float) -> StyleSet:
    ss = StyleSet()
    for name, m in cfg["makers"].items():
        kind = m["maker"]
        render = Render(**m.get("render", {}))
        if kind == "dry":
            ss.add(Style(name, float(m["knot"]), embedding, groom.rest_lengths(), render))
            continue
        if kind == "clump":
            pts = clump_points(groom, spacing=m.get("spacing"), count=m.get("count"),
                               strength=m.get("strength", 0.7), profile=m.get("profile", 1.5))
        elif kind == "sag":
            pts, _ = sag_points(kdsm, embedding, groom, body, hair_mass=m.get("hair_mass", 2.0),
                                water_ratio=m.get("water_ratio", 3.0), k_anchor=m.get("k_anchor", 0.05),
                                thickness=thickness)
        elif kind == "matte":
            pts = matte_points(groom, body, offset=m.get("offset"), strength=m.get("strength", 0.85),
                               clump_spacing=m.get("clump_spacing"))
        elif kind == "import":
            pts = import_points(m["path"], groom)
        else:
            raise KdsmError(f"styles.makers.{name}.maker: unknown maker {kind!r}")
        ss.add(bind_style(kdsm, groom, name, pts, m["knot"], render))
    return ss
