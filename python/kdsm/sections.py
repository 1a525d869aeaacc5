"""The scene-file sections that configure the stages: [hair] dynamics, [hair.mesh],
[hair.blend], [[colliders]], [groom.generate] region, [styles], [water], [coupling] and
[hairless] (docs/scene-files.md).

Each section is a table of `Field`s: its type, default, unit, range and one line of doc. The
defaults are the engine's own (kdsm.dynamics.DEFAULTS / MESH_DEFAULTS, kdsm.coupling.
CouplingParams, kdsm.hairless.DragSettings.of), referenced rather than repeated.
`validate(path, where, table, fields)` checks a parsed TOML table against its fields and
returns a dict with every default filled in, or raises KdsmError naming the file, the field,
what was expected and what was found.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from kdsm.errors import KdsmError


@dataclass(frozen=True)
class Field:
    """One scene-file field.

    kind     "number", "int", "bool", "str", "vec3", "box" ([[x0,y0,z0],[x1,y1,z1]] m),
             "keys" (a number, or [[x, value], ...] with x increasing), "curve" (keys over
             the normalised arclength, x in [0, 1]), "strs" (a list of strings), "file"
             (a path relative to the scene file), "table" (a sub-table, checked elsewhere),
             "tables" (an array of tables, [[NAME]], each checked elsewhere), "point_keys"
             (a point [x, y, z], or [[t, [x, y, z]], ...] with t increasing), "profile"
             ([[z, y], ...] with z increasing)
    default  the value when the field is absent (None: absent stays None)
    lo, hi   inclusive bounds of a number (and of every value of keys); `open_lo` makes lo
             exclusive
    choices  the allowed strings of a "str"
    unit     SI unit, for docs
    doc      one line
    """

    kind: str
    default: object = None
    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    choices: tuple[str, ...] | None = None
    unit: str = ""
    doc: str = ""


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _expected(f: Field) -> str:
    if f.kind == "number" or f.kind == "int":
        what = "an integer" if f.kind == "int" else "a number"
        if f.lo is not None and f.hi is not None:
            return f"{what} in {'(' if f.open_lo else '['}{f.lo:g}, {f.hi:g}]"
        if f.lo is not None:
            return f"{what} {'>' if f.open_lo else '>='} {f.lo:g}"
        return what
    return {
        "bool": "true or false",
        "str": "one of " + ", ".join(repr(c) for c in f.choices) if f.choices else "a string",
        "vec3": "an array of 3 numbers",
        "box": "[[x0, y0, z0], [x1, y1, z1]] with x1 > x0, y1 > y0, z1 > z0",
        "keys": "a number or a list of [frame, value] pairs with increasing frames",
        "curve": "a number or a list of [s, value] pairs, s increasing in [0, 1]",
        "strs": "a list of strings",
        "numbers": "a non-empty list of numbers",
        "file": "the path of an existing file",
        "table": "a table",
        "boxes": "a list of boxes [[x0, y0, z0], [x1, y1, z1]]",
        "tables": "an array of tables",
        "point_keys": "[x, y, z], or a list of [t, [x, y, z]] pairs with increasing t",
        "profile": "a list of [z, y] pairs with increasing z",
        "segment_keys": "a list of [t, [ax, ay, az], [bx, by, bz]] with increasing times t",
        "corner": "an array of 3 numbers (inf and -inf allowed)",
        "lengths3": "a number >= 0 or an array of 3 numbers >= 0",
    }[f.kind]


def _in_range(f: Field, x: float) -> bool:
    if not math.isfinite(x):
        return False
    if f.lo is not None and (x <= f.lo if f.open_lo else x < f.lo):
        return False
    return f.hi is None or x <= f.hi


def _is_box(v) -> bool:
    return (isinstance(v, list) and len(v) == 2 and all(isinstance(c, list) and len(c) == 3 for c in v)
            and all(_num(x) and math.isfinite(x) for c in v for x in c) and all(v[1][a] > v[0][a] for a in range(3)))


def _pairs(v) -> list[tuple[float, float]] | None:
    if _num(v):
        return [(0.0, float(v))]
    if not isinstance(v, list) or not v:
        return None
    out = []
    for p in v:
        if not (isinstance(p, list) and len(p) == 2 and _num(p[0]) and _num(p[1])):
            return None
        out.append((float(p[0]), float(p[1])))
    if any(b[0] <= a[0] for a, b in zip(out, out[1:])) or not all(math.isfinite(x) for p in out for x in p):
        return None
    return out


def _segment_key(k) -> bool:
    """[t, [x, y, z], [x, y, z]], every number finite."""
    return (isinstance(k, list) and len(k) == 3 and _num(k[0]) and math.isfinite(k[0])
            and all(isinstance(p, list) and len(p) == 3 and all(_num(x) and math.isfinite(x) for x in p)
                    for p in k[1:]))


def check(path: Path, where: str, f: Field, v):
    """`v` converted to its Python value (a float, a tuple, a Path, ...) or KdsmError."""
    bad = KdsmError(f"{path}: {where}: expected {_expected(f)}, found {v!r}")
    if f.kind in ("number", "int"):
        if not _num(v) or (f.kind == "int" and not isinstance(v, int)) or not _in_range(f, float(v)):
            raise bad
        return int(v) if f.kind == "int" else float(v)
    if f.kind == "bool":
        if not isinstance(v, bool):
            raise bad
        return v
    if f.kind == "str":
        if not isinstance(v, str) or (f.choices and v not in f.choices):
            raise bad
        return v
    if f.kind == "strs":
        if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
            raise bad
        return tuple(v)
    if f.kind == "vec3":
        if not (isinstance(v, list) and len(v) == 3 and all(_num(x) and math.isfinite(x) for x in v)):
            raise bad
        return tuple(float(x) for x in v)
    if f.kind == "box":
        if not _is_box(v):
            raise bad
        return (tuple(float(x) for x in v[0]), tuple(float(x) for x in v[1]))
    if f.kind == "boxes":
        if not (isinstance(v, list) and all(_is_box(b) for b in v)):
            raise bad
        return tuple((tuple(map(float, b[0])), tuple(map(float, b[1]))) for b in v)
    if f.kind == "numbers":
        if not (isinstance(v, list) and v and all(_num(x) and math.isfinite(x) for x in v)):
            raise bad
        return [float(x) for x in v]
    if f.kind in ("keys", "curve"):
        p = _pairs(v)
        if p is None or not all(_in_range(f, y) for _, y in p):
            raise bad
        if f.kind == "curve" and not all(0.0 <= x <= 1.0 for x, _ in p):
            raise bad
        return p
    if f.kind == "segment_keys":
        if not (isinstance(v, list) and v and all(_segment_key(k) for k in v)) or any(
                b[0] <= a[0] for a, b in zip(v, v[1:])):
            raise bad
        return tuple((float(k[0]), tuple(map(float, k[1])), tuple(map(float, k[2]))) for k in v)
    if f.kind == "corner":
        if not (isinstance(v, list) and len(v) == 3 and all(_num(x) and not math.isnan(x) for x in v)):
            raise bad
        return tuple(float(x) for x in v)
    if f.kind == "lengths3":
        v3 = [v] * 3 if _num(v) else v
        if not (isinstance(v3, list) and len(v3) == 3 and all(_num(x) and _in_range(f, float(x)) for x in v3)):
            raise bad
        return tuple(float(x) for x in v3)
    if f.kind == "file":
        if not isinstance(v, str):
            raise bad
        p = path.parent / v
        if not p.is_file():
            raise KdsmError(f"{path}: {where}: expected an existing file, found no file at {p}")
        return p
    if f.kind == "table":
        if not isinstance(v, dict):
            raise bad
        return v
    if f.kind == "tables":
        if not (isinstance(v, list) and all(isinstance(x, dict) for x in v)):
            raise bad
        return v
    if f.kind == "point_keys":
        if isinstance(v, list) and len(v) == 3 and all(_num(x) for x in v):
            v = [[0.0, v]]
        ok = isinstance(v, list) and v and all(
            isinstance(k, list) and len(k) == 2 and _num(k[0]) and isinstance(k[1], list) and len(k[1]) == 3
            and all(_num(x) and math.isfinite(x) for x in (k[0], *k[1])) for k in v)
        if not ok or any(b[0] <= a[0] for a, b in zip(v, v[1:])):
            raise bad
        return [(float(t), tuple(float(x) for x in p)) for t, p in v]
    if f.kind == "profile":
        p = None if _num(v) else _pairs(v)
        if p is None:
            raise bad
        return p
    raise AssertionError(f.kind)


def validate(path: Path, where: str, table: dict, fields: dict[str, Field], *,
             required: tuple[str, ...] = ()) -> dict:
    """`table` checked against `fields` (unknown fields, types, ranges), with every absent
    field at its default; `required` fields must be present."""
    if not isinstance(table, dict):
        raise KdsmError(f"{path}: {where}: expected a table, found {table!r}")
    for key in table:
        if key not in fields:
            raise KdsmError(f"{path}: {where}.{key}: unknown field (expected one of: {', '.join(fields)})")
    for key in required:
        if key not in table:
            raise KdsmError(f"{path}: {where}.{key}: required field is missing")
    return {k: (check(path, f"{where}.{k}", f, table[k]) if k in table else f.default) for k, f in fields.items()}


# --- [hair]: the dynamics of "strands" and "dynamic-mesh" modes -------------------------------

def _hair_fields() -> dict[str, Field]:
    from kdsm.dynamics import DEFAULTS as D

    return {
        "mass": Field("number", D["mass"], 0.0, open_lo=True, unit="kg", doc="mass of a simulated hair particle"),
        "max_active": Field("int", D["max_active"], 0, unit="strands",
                            doc="most strands simulated at once (adaptive activation; absent: every strand, always)"),
        "contact_margin": Field("number", D["contact_margin"], 0.0, unit="m",
                                doc="activation: a strand nearer the body (or a brushing object) than this wakes"),
        "deviation": Field("number", D["deviation"], 0.0, unit="m",
                           doc="activation: a strand stays active while it is further than this from its target"),
        "settle_time": Field("number", D["settle_time"], 0.0, unit="s", doc="time below `deviation` before a strand "
                                                                           "starts returning to its target"),
        "return_time": Field("number", D["return_time"], 0.0, open_lo=True, unit="s",
                             doc="time a settled strand takes to blend back to the kinematic result"),
        "guide_fraction": Field("number", D["guide_fraction"], 0.0, 1.0, unit="", doc="fraction of strands that are "
                                "guides, alternately hardbound and shape preserving; the rest are simulated"),
        "clump_fraction": Field("number", D["clump_fraction"], 0.0, 1.0, unit="",
                                doc="fraction of strands that are cluster centres simulated strands are pulled to"),
        "guide_k": Field("number", D["guide_k"], 0.0, unit="N", doc="stiffness of a simulated strand's soft tie to "
                                                                    "its guide"),
        "clump_k": Field("number", D["clump_k"], 0.0, unit="N", doc="stiffness of the pull toward the cluster centre"),
        "gravity": Field("number", D["gravity"], unit="m/s²", doc="gravity along +y on simulated hairs"),
        "max_substeps": Field("int", D["max_substeps"], 1, 256, doc="most implicit substeps per frame"),
        "simulate_regions": Field("strs", None, doc="only strands rooted where these joint-name substrings "
                                                    "dominate the skin weights are simulated; the rest are "
                                                    "hardbound (absent: every strand)"),
        "active_from": Field("number", D["active_from"], 0.0, unit="s",
                             doc="activation window: no strand is simulated on frames before this scene time "
                                 "(frame k at k / fps; absent: from the first frame)"),
        "active_until": Field("number", D["active_until"], 0.0, unit="s",
                              doc="activation window: none after it; strands active then return to their "
                                  "targets over `return_time` (absent: to the last frame)"),
        "active_region": Field("box", D["active_region"], unit="m",
                               doc="activation (with `max_active`): a strand whose target has a particle inside "
                                   "this box of the world wakes"),
    }


def _mesh_fields() -> dict[str, Field]:
    from kdsm.dynamics import MESH_DEFAULTS as M

    return {
        "density": Field("number", M["density"], 0.0, open_lo=True, unit="kg/m³",
                         doc="mass density over the KDSM tets (the coat's weight)"),
        "k_edge": Field("number", M["k_edge"], 0.0, open_lo=True, unit="N", doc="edge spring stiffness"),
        "k_altitude": Field("number", M["k_altitude"], 0.0, unit="N", doc="altitude (volume) spring stiffness"),
        "k_anchor": Field("number", M["k_anchor"], 0.0, open_lo=True, unit="N",
                          doc="zero-length spring to the skinned twin"),
        "zeta": Field("number", M["zeta"], 0.0, unit="", doc="damping ratio (1: critically damped)"),
        "gravity": Field("number", M["gravity"], unit="m/s²", doc="gravity along +y"),
        "drag": Field("number", M["drag"], 0.0, unit="N·s/m", doc="per-vertex drag toward still air"),
        "preroll": Field("int", M["preroll"], 0, 1000, unit="frames", doc="frames settled on the first pose"),
        "max_substeps": Field("int", M["max_substeps"], 1, 256, doc="most implicit substeps per frame"),
    }


#: [hair.blend]: the root-to-tip blend of a dynamic run, curves over the normalised arclength.
BLEND_FIELDS = {
    "kinematic": Field("curve", None, 0.0, 1.0, doc="weight of the KDSM target along the strand"),
    "mesh": Field("curve", None, 0.0, 1.0, doc="weight of the simulated-mesh target (dynamic-mesh modes)"),
}


# --- [[colliders]]: moving objects the simulated hairs collide with ---------------------------

COLLIDER_KINDS = ("capsule",)
COLLIDER_FIELDS = {
    "kind": Field("str", "capsule", choices=COLLIDER_KINDS, doc="the collider's shape: a capsule (a segment a-b "
                                                               "swept by a sphere)"),
    "radius": Field("number", None, 0.0, open_lo=True, unit="m", doc="the capsule's radius"),
    "keys": Field("segment_keys", None, unit="s, m", doc="[t, a, b]: the end points a and b at scene time t, "
                                                         "linear between keys, held outside them"),
}


def colliders_section(path: Path, tables) -> tuple[dict, ...]:
    """The [[colliders]] array: each a capsule {kind, radius m, keys ((t s, a (3,) m, b (3,) m),
    ...) with t increasing}."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise KdsmError(f"{path}: colliders: expected [[colliders]] tables, found {tables!r}")
    return tuple(validate(path, f"colliders[{i}]", t, COLLIDER_FIELDS, required=("radius", "keys"))
                 for i, t in enumerate(tables))


# --- [groom.generate] region: where fur grows ------------------------------------------------

REGION_FIELDS = {
    "min": Field("corner", (-math.inf,) * 3, unit="m", doc="the box's low corner in the rest pose (-inf: unbounded)"),
    "max": Field("corner", (math.inf,) * 3, unit="m", doc="the box's high corner in the rest pose (inf: unbounded)"),
    "falloff": Field("lengths3", (0.0,) * 3, 0.0, unit="m",
                     doc="the density ramps from 0 on each face to 1 this far inside (per axis; 0: a hard edge)"),
}


def region_section(path: Path, where: str, table) -> dict:
    """A box region {min, max (3,) m with max > min per axis, falloff (3,) m >= 0}."""
    r = validate(path, where, table, REGION_FIELDS)
    if not all(hi > lo for lo, hi in zip(r["min"], r["max"])):
        raise KdsmError(f"{path}: {where}.max: expected each coordinate above {where}.min {list(r['min'])}, "
                        f"found {list(r['max'])}")
    return r


# --- [styles] ---------------------------------------------------------------------------------

MAKERS = ("dry", "clump", "sag", "matte", "import")
RENDER_FIELDS = {
    "colour": Field("vec3", None, doc="linear RGB in [0, 1]"),
    "specular": Field("number", None, 0.0, 1.0, doc="specular weight"),
    "roughness": Field("number", None, 0.0, 1.0, doc="roughness"),
    "width_scale": Field("number", None, 0.0, open_lo=True, doc="multiplies the groom's widths"),
}
MAKER_FIELDS = {
    "maker": Field("str", None, choices=MAKERS, doc="how the style's rest groom is made"),
    "knot": Field("number", None, 0.0, 1.0, doc="wetness at which the style is fully on"),
    "render": Field("table", None, doc="render parameters ([styles.makers.NAME.render])"),
    # clump
    "spacing": Field("number", None, 0.0, open_lo=True, unit="m", doc="clump: cluster spacing over the roots"),
    "count": Field("int", None, 1, doc="clump: number of clusters (instead of spacing)"),
    "strength": Field("number", None, 0.0, 1.0, doc="clump / matte: how far toward the centre / the skin"),
    "profile": Field("number", None, 0.0, open_lo=True, doc="clump: the pull grows from the root as s^profile"),
    # sag
    "hair_mass": Field("number", None, 0.0, open_lo=True, unit="kg", doc="sag: mass of the whole coat"),
    "water_ratio": Field("number", None, 0.0, doc="sag: water carried per unit of hair mass"),
    "k_anchor": Field("number", None, 0.0, open_lo=True, unit="N", doc="sag: tie of the fur layer to the body"),
    # matte
    "offset": Field("number", None, 0.0, open_lo=True, unit="m", doc="matte: distance the hair lies off the skin"),
    "clump_spacing": Field("number", None, 0.0, open_lo=True, unit="m", doc="matte: clumping before matting"),
    # import
    "path": Field("file", None, doc="import: a .npz or USD groom with the dry groom's topology"),
}
_MAKER_OPTIONS = {"dry": (), "clump": ("spacing", "count", "strength", "profile"),
                  "sag": ("hair_mass", "water_ratio", "k_anchor"),
                  "matte": ("offset", "strength", "clump_spacing"), "import": ("path",)}
WETNESS_SOURCES = ("water_line", "keys", "regions", "water")
WETNESS_FIELDS = {
    "source": Field("str", None, choices=WETNESS_SOURCES,
                    doc="water_line: a keyed water height; keys: one keyed value; regions: a keyed value per "
                        "body region; water: the [water] simulation"),
    "times": Field("numbers", None, unit="s", doc="water_line, keys: key times, increasing"),
    "heights": Field("numbers", None, unit="m", doc="water_line: the water height (+y) at each time"),
    "values": Field("numbers", None, doc="keys: the wetness in [0, 1] at each time"),
    "band": Field("number", 0.1, 0.0, open_lo=True, unit="m", doc="water_line: fully wet this far below the line"),
    "regions": Field("table", None, doc="regions: joint-name substring -> [[time s, wetness], ...], times "
                                        "increasing, wetness in [0, 1], linear between keys"),
    "default": Field("number", 0.0, 0.0, 1.0, doc="regions: the wetness of strands in no listed region"),
}
SPEED_FIELDS = {
    "default": Field("number", math.inf, 0.0, open_lo=True, unit="1/s",
                     doc="the look's interpolation speed toward the wetness (inf: no lag)"),
    "regions": Field("table", None, doc="joint-name substring -> speed in 1/s"),
}


def _times(path: Path, where: str, v, *, values_in: tuple[float, float] | None = None) -> list[float]:
    v = check(path, where, Field("numbers"), v)
    if values_in is None and any(b <= a for a, b in zip(v, v[1:])):
        raise KdsmError(f"{path}: {where}: expected increasing times in seconds, found {v!r}")
    if values_in is not None and not all(values_in[0] <= x <= values_in[1] for x in v):
        raise KdsmError(f"{path}: {where}: expected values in [{values_in[0]:g}, {values_in[1]:g}], found {v!r}")
    return [float(x) for x in v]


def _wetness_regions(path: Path, w: dict) -> dict:
    """[styles.wetness] source "regions": {"keys": region -> (times, values), "default": w}."""
    if "regions" not in w:
        raise KdsmError(f"{path}: styles.wetness.regions: required field is missing")
    table = check(path, "styles.wetness.regions", WETNESS_FIELDS["regions"], w["regions"])
    if not table:
        raise KdsmError(f"{path}: styles.wetness.regions: expected at least one region, found none")
    keys = {}
    for name, v in table.items():
        where = f"styles.wetness.regions.{name}"
        if not name:
            raise KdsmError(f"{path}: styles.wetness.regions: expected joint-name substrings, found an empty name")
        if not (isinstance(v, list) and v and all(isinstance(p, list) and len(p) == 2 and _num(p[0]) and _num(p[1])
                                                  and math.isfinite(p[0]) and math.isfinite(p[1]) for p in v)):
            raise KdsmError(f"{path}: {where}: expected a list of [time s, wetness] pairs, found {v!r}")
        times, values = [float(p[0]) for p in v], [float(p[1]) for p in v]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise KdsmError(f"{path}: {where}: expected increasing times in seconds, found {times!r}")
        if not all(0.0 <= x <= 1.0 for x in values):
            raise KdsmError(f"{path}: {where}: expected wetness values in [0, 1], found {values!r}")
        keys[name] = (times, values)
    default = check(path, "styles.wetness.default", WETNESS_FIELDS["default"], w.get("default", 0.0))
    return {"keys": keys, "default": default}


def _included(path: Path, table: dict) -> dict:
    """[styles] with `file = "other.toml"`: that file's [styles] with this table's own
    makers, wetness and speed over it (styles shared by the shots of one character)."""
    if not isinstance(table, dict) or "file" not in table:
        return table
    import tomllib

    other = check(path, "styles.file", Field("file"), table["file"])
    try:
        data = tomllib.loads(other.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise KdsmError(f"{path}: styles.file: cannot read {other} ({e})") from None
    base = data.get("styles")
    if not isinstance(base, dict) or "file" in base:
        raise KdsmError(f"{path}: styles.file: expected a scene file with a [styles] table (and no styles.file "
                        f"of its own), found {'none' if base is None else 'a nested styles.file'} in {other}")
    return {**base, **{k: v for k, v in table.items() if k != "file"}}


def styles_section(path: Path, table: dict) -> dict:
    """The [styles] section as the engine's style config (kdsm.styles.build_style_run):
    {"makers": {...}, "water_line" | "wetness" | "from_water": ..., "speed": {...}}."""
    table = _included(path, table)
    t = validate(path, "styles", table, {"makers": Field("table"), "wetness": Field("table"),
                                         "speed": Field("table")}, required=("makers",))
    makers = {}
    if not t["makers"]:
        raise KdsmError(f"{path}: styles.makers: expected at least one [styles.makers.NAME] table, found none")
    for name, m in t["makers"].items():
        where = f"styles.makers.{name}"
        m = validate(path, where, m, MAKER_FIELDS, required=("maker", "knot"))
        extra = [k for k in MAKER_FIELDS if m[k] is not None and k not in ("maker", "knot", "render")
                 and k not in _MAKER_OPTIONS[m["maker"]]]
        if extra:
            raise KdsmError(f"{path}: {where}.{extra[0]}: not an option of maker {m['maker']!r} "
                            f"(its options: {', '.join(_MAKER_OPTIONS[m['maker']]) or 'none'})")
        if m["maker"] == "clump" and (m["spacing"] is None) == (m["count"] is None):
            raise KdsmError(f"{path}: {where}: a clump maker needs exactly one of spacing and count")
        if m["maker"] == "import" and m["path"] is None:
            raise KdsmError(f"{path}: {where}.path: required field is missing")
        out = {k: v for k, v in m.items() if v is not None and k != "render"}
        out["render"] = {k: v for k, v in validate(path, f"{where}.render", m["render"] or {}, RENDER_FIELDS).items()
                         if v is not None}
        makers[name] = out
    knots = sorted(m["knot"] for m in makers.values())
    if any(b - a < 1e-9 for a, b in zip(knots, knots[1:])):
        raise KdsmError(f"{path}: styles.makers: two styles sit at the same knot ({knots})")
    cfg: dict = {"makers": makers}
    w = t["wetness"] or {"source": "keys", "times": [0.0], "values": [0.0]}
    w = dict(w)
    source = check(path, "styles.wetness.source", WETNESS_FIELDS["source"], w.pop("source", None))
    allowed = {"water_line": ("times", "heights", "band"), "keys": ("times", "values"),
               "regions": ("regions", "default"), "water": ()}[source]
    for key in w:
        if key not in allowed:
            raise KdsmError(f"{path}: styles.wetness.{key}: not a field of source {source!r} "
                            f"(its fields: {', '.join(allowed) or 'none'})")
    if source == "water_line":
        for key in ("times", "heights"):
            if key not in w:
                raise KdsmError(f"{path}: styles.wetness.{key}: required field is missing")
        times = _times(path, "styles.wetness.times", w["times"])
        heights = _times(path, "styles.wetness.heights", w["heights"], values_in=(-math.inf, math.inf))
        if len(heights) != len(times):
            raise KdsmError(f"{path}: styles.wetness.heights: expected {len(times)} heights (one per time), "
                            f"found {len(heights)}")
        band = check(path, "styles.wetness.band", WETNESS_FIELDS["band"], w.get("band", 0.1))
        cfg["water_line"] = {"times": times, "heights": heights, "band": band}
    elif source == "keys":
        for key in ("times", "values"):
            if key not in w:
                raise KdsmError(f"{path}: styles.wetness.{key}: required field is missing")
        times = _times(path, "styles.wetness.times", w["times"])
        values = _times(path, "styles.wetness.values", w["values"], values_in=(0.0, 1.0))
        if len(values) != len(times):
            raise KdsmError(f"{path}: styles.wetness.values: expected {len(times)} values (one per time), "
                            f"found {len(values)}")
        cfg["wetness"] = {"times": times, "values": values}
    elif source == "regions":
        cfg["regions"] = _wetness_regions(path, w)
    else:
        cfg["from_water"] = True
    sp = validate(path, "styles.speed", t["speed"] or {}, SPEED_FIELDS)
    regions = {}
    for key, v in (sp["regions"] or {}).items():
        regions[key] = check(path, f"styles.speed.regions.{key}", SPEED_FIELDS["default"], v)
    cfg["speed"] = {"regions": regions, "default": sp["default"]}
    return cfg


# --- [water] ----------------------------------------------------------------------------------

WALLS = ("closed", "open")
WATER_FIELDS = {
    "box": Field("box", None, unit="m", doc="the tank: the water grid's extent"),
    "cell_size": Field("number", None, 0.0, open_lo=True, unit="m", doc="water grid cell edge"),
    "fill": Field("number", None, unit="m", doc="height of the still water surface at the first frame (+y)"),
    "columns": Field("boxes", (), unit="m", doc="boxes of water released at the first frame"),
    "walls": Field("strs", ("closed", "closed", "closed", "open", "closed", "closed"),
                   doc="-x, +x, -y, +y, -z, +z: each 'closed' or 'open'"),
    "body_solid": Field("bool", True, doc="the body is a moving solid in the water"),
    "max_substeps": Field("int", 16, 1, 1000, doc="most solver substeps per frame (CFL)"),
    "volume_correction": Field("bool", True, doc="return the water the level set loses by a divergence source "
                                                 "(reported per frame as volume_correction)"),
    "sources": Field("tables", (), doc="pours ([[water.sources]])"),
    "solids": Field("tables", (), doc="solids in the tank besides the body ([[water.solids]])"),
    "fps": Field("number", None, 0.0, open_lo=True, unit="1/s",
                 doc="without a [body]: frames per second (default 24; with a body, the body's)"),
    "duration": Field("number", None, 0.0, open_lo=True, unit="s",
                      doc="without a [body]: the run's length, frames 0 .. round(duration × fps) (required there)"),
}
#: [[water.sources]]: a pour, a nozzle emitting water over a time window
#: (kdsm-core water/sources.rs): rate = speed × π radius².
SOURCE_FIELDS = {
    "position": Field("vec3", None, unit="m", doc="centre of the nozzle, a disc facing along `velocity`"),
    "radius": Field("number", None, 0.0, open_lo=True, unit="m", doc="radius of the nozzle's disc"),
    "velocity": Field("vec3", None, unit="m/s", doc="velocity of the water leaving it (non-zero); with `rate`, "
                                                    "only its direction counts"),
    "rate": Field("number", None, 0.0, open_lo=True, unit="m³/s",
                  doc="volume emitted per second; the speed is then rate / (π radius²) (default: the speed × π radius²)"),
    "start": Field("number", 0.0, 0.0, unit="s", doc="time the nozzle opens"),
    "end": Field("number", math.inf, 0.0, unit="s", doc="time it closes (after `start`; default: never)"),
}
SOLID_KINDS = ("sphere", "ground")
#: [[water.solids]]: a sphere with a keyed centre, or a ground height profile (kdsm.water_solids).
SOLID_FIELDS = {
    "kind": Field("str", None, choices=SOLID_KINDS, doc="sphere: a ball moving along keys; ground: a height profile"),
    "radius": Field("number", None, 0.0, open_lo=True, unit="m", doc="sphere: its radius"),
    "position": Field("point_keys", None, unit="m", doc="sphere: its centre, or keys [[t, [x, y, z]], ...] (t in s), "
                                                        "linear between keys and held outside them; its velocity is "
                                                        "the keys' slope"),
    "profile": Field("profile", None, unit="m", doc="ground: the height y along z, [[z, y], ...], linear between the "
                                                    "points and flat beyond the ends"),
}
_SOLID_OPTIONS = {"sphere": ("radius", "position"), "ground": ("profile",)}


def grid_dims(box, cell_size: float) -> tuple[int, int, int]:
    """Cells along x, y, z of a water grid over `box` ((lo, hi) m) with cells of `cell_size` m."""
    lo, hi = box
    return tuple(max(1, int(round((hi[a] - lo[a]) / cell_size))) for a in range(3))


def check_grid(path: Path, where: str, box, cell_size: float) -> tuple[int, int, int]:
    """The grid's dims, or KdsmError: at least 2 cells along each axis (the solver's
    stencils) and at most 20 M cells."""
    dims = grid_dims(box, cell_size)
    if min(dims) < 2 or math.prod(dims) > 20_000_000:
        raise KdsmError(f"{path}: {where}: {cell_size:g} m makes a {'x'.join(map(str, dims))} grid; "
                        "expected at least 2 cells along each axis and at most 20,000,000 cells in all")
    return dims


def _source(path: Path, where: str, table: dict, box) -> dict:
    s = validate(path, where, table, SOURCE_FIELDS, required=("position", "radius", "velocity"))
    if not any(s["velocity"]):
        raise KdsmError(f"{path}: {where}.velocity: expected a non-zero velocity in m/s (the pour's direction), "
                        f"found {list(s['velocity'])}")
    if not s["end"] > s["start"]:
        raise KdsmError(f"{path}: {where}.end: expected a time after start ({s['start']:g} s), found {s['end']:g}")
    if not all(box[0][a] <= s["position"][a] <= box[1][a] for a in range(3)):
        raise KdsmError(f"{path}: {where}.position: expected a point inside water.box {[list(c) for c in box]}, "
                        f"found {list(s['position'])}")
    return s


def _solid(path: Path, where: str, table: dict) -> dict:
    s = validate(path, where, table, SOLID_FIELDS, required=("kind",))
    need = _SOLID_OPTIONS[s["kind"]]
    for key in SOLID_FIELDS:
        if key != "kind" and (s[key] is None) == (key in need):
            what = "required field is missing" if key in need else (
                f"not a field of kind {s['kind']!r} (its fields: {', '.join(need)})")
            raise KdsmError(f"{path}: {where}.{key}: {what}")
    return s


def water_section(path: Path, table: dict) -> dict:
    """The [water] section: box, cell_size, fill, columns (boxes), walls, body_solid, sources
    and solids (lists of validated tables), ...; the grid must have at least 2 cells along
    each axis and at most 20 M cells."""
    w = validate(path, "water", table, WATER_FIELDS, required=("box", "cell_size"))
    if len(w["walls"]) != 6 or any(x not in WALLS for x in w["walls"]):
        raise KdsmError(f"{path}: water.walls: expected 6 of 'closed'/'open' (-x, +x, -y, +y, -z, +z), "
                        f"found {list(w['walls'])}")
    w["dims"] = check_grid(path, "water.cell_size", w["box"], w["cell_size"])
    w["sources"] = [_source(path, f"water.sources[{i}]", s, w["box"]) for i, s in enumerate(w["sources"])]
    w["solids"] = [_solid(path, f"water.solids[{i}]", s) for i, s in enumerate(w["solids"])]
    if w["fill"] is None and not w["columns"] and not w["sources"]:
        raise KdsmError(f"{path}: water: expected water.fill (a height in m), water.columns (boxes) or "
                        "[[water.sources]], found none")
    return w


# --- [coupling] and [hairless] ----------------------------------------------------------------

def _coupling_fields() -> dict[str, Field]:
    from kdsm.coupling import CouplingParams

    d = CouplingParams()
    return {
        "drag_k": Field("number", d.drag_k, 0.0, unit="1/s", doc="porosity drag of the hair on the water"),
        "hair_radius": Field("number", d.hair_radius, 0.0, open_lo=True, unit="m",
                             doc="hair radius for the porosity (default: half the groom's widths)"),
        "hairs_per_strand": Field("number", None, 0.0, open_lo=True,
                                  doc="real hairs per simulated strand (default 1 / scene.scale)"),
        "absorption": Field("number", d.absorption, 0.0, unit="1/s", doc="wetting rate while submerged"),
        "retention": Field("number", d.retention, 0.0, 1.0, doc="wetness kept by capillarity after dripping"),
        "drip": Field("number", d.drip, 0.0, unit="1/s", doc="rate the water above the retention level drips off"),
        "dry": Field("number", d.dry, 0.0, unit="1/s", doc="drying rate"),
        "diffusion": Field("number", d.diffusion, 0.0, unit="m²/s", doc="spreading of wetness along the strand"),
        "look_speed": Field("number", d.look_speed, 0.0, unit="1/s",
                            doc="interpolation speed of the style look toward the wetness"),
        "water_ratio": Field("number", d.water_ratio, 0.0, doc="water a fully wet coat carries per unit of the "
                                                                "dynamic KDSM's mass"),
        "water_drag": Field("number", d.water_drag, 0.0, unit="1/s",
                            doc="drag of submerged hair's dynamic KDSM toward the water velocity"),
        "strand_drag": Field("number", d.strand_drag, 0.0, unit="1/s",
                             doc="drag of the water on individually simulated strands' submerged particles "
                                 "(force: rate × particle mass × relative velocity; default: water_drag; 0: off)"),
        "wet_threshold": Field("number", d.wet_threshold, 0.0, 1.0, doc="wetness above which a particle counts as wet"),
        "start_soaked": Field("bool", d.start_soaked, doc="hair under water at the first frame starts fully wet"),
    }


HAIRLESS_FIELDS = {
    "strength": Field("keys", [(0.0, 20.0)], 0.0, unit="1/s", doc="drag rate on the skin, keyed over frames"),
    "enabled": Field("keys", [(0.0, 1.0)], 0.0, 1.0, doc="on (1) / off (0), held between keys"),
    "width": Field("number", 0.2, 0.0, open_lo=True, unit="m", doc="the shell outside the skin over which the drag "
                                                                 "falls to 0"),
    "cell_size": Field("number", None, 0.0, open_lo=True, unit="m", doc="the hairless KDSM's cube edge "
                                                                       "(default: from the body)"),
}


def hair_dynamics(path: Path, hair: dict) -> dict:
    """The dynamics fields of [hair] (and [hair.mesh]) as kdsm.dynamics settings (the
    keys of kdsm.dynamics.DEFAULTS plus "mesh")."""
    fields = _hair_fields()
    own = {k: v for k, v in hair.items() if k in fields}
    d = validate(path, "hair", own, fields)
    if d["active_from"] is not None and d["active_until"] is not None and d["active_until"] < d["active_from"]:
        raise KdsmError(f"{path}: hair.active_until: expected a time at or after hair.active_from "
                        f"({d['active_from']:g} s), found {d['active_until']:g}")
    if d["active_region"] is not None and d["max_active"] is None:
        raise KdsmError(f"{path}: hair.active_region: a trigger of adaptive activation: expected hair.max_active "
                        "with it (without, every strand is always simulated), found none")
    d["mesh"] = validate(path, "hair.mesh", hair.get("mesh", {}), _mesh_fields())
    return d


def coupling_section(path: Path, table: dict) -> dict:
    """The [coupling] section as kdsm.coupling.CouplingParams keywords (hairs_per_strand None:
    the caller's default)."""
    return validate(path, "coupling", table, _coupling_fields())


def hairless_section(path: Path, table: dict) -> dict:
    """The [hairless] section: strength and enabled keys (frame, value), width and cell size, m."""
    return validate(path, "hairless", table, HAIRLESS_FIELDS)


def field_tables() -> dict[str, dict[str, Field]]:
    """Every section's fields, for docs and tests."""
    return {"hair": _hair_fields(), "hair.mesh": _mesh_fields(), "hair.blend": BLEND_FIELDS,
            "colliders": COLLIDER_FIELDS, "groom.generate.region": REGION_FIELDS,
            "styles.makers.NAME": MAKER_FIELDS, "styles.makers.NAME.render": RENDER_FIELDS,
            "styles.wetness": WETNESS_FIELDS, "styles.speed": SPEED_FIELDS, "water": WATER_FIELDS,
            "water.sources": SOURCE_FIELDS, "water.solids": SOLID_FIELDS,
            "coupling": _coupling_fields(), "hairless": HAIRLESS_FIELDS}


def _default_text(f: Field) -> str:
    d = f.default
    if d is None:
        return "—"
    if f.kind in ("keys", "curve") and isinstance(d, list):
        return str(d[0][1]) if len(d) == 1 else str([list(p) for p in d])
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, float) and math.isinf(d):
        return "inf"
    if isinstance(d, tuple) and d and isinstance(d[0], float) and all(x == d[0] for x in d):
        return "-inf" if d[0] == -math.inf else _default_text(Field(f.kind, d[0]))  # the same along x, y, z
    if isinstance(d, tuple):
        return "[" + ", ".join(f'"{x}"' if isinstance(x, str) else f"{x:g}" for x in d) + "]" if d else "[]"
    return f"{d:g}" if isinstance(d, float) else str(d)


def markdown_table(fields: dict[str, Field]) -> str:
    """The fields as a docs/scene-files.md table: field, type, default, unit, meaning."""
    rows = ["| field | type | default | unit | meaning |", "| --- | --- | --- | --- | --- |"]
    for name, f in fields.items():
        kind = _expected(f).replace("|", "\\|")
        rows.append(f"| `{name}` | {kind} | {_default_text(f)} | {f.unit or '—'} | {f.doc} |")
    return "\n".join(rows)


if __name__ == "__main__":  # python -m kdsm.sections: every table, for docs/scene-files.md
    for section, table in field_tables().items():
        print(f"### `[{section}]`\n\n{markdown_table(table)}\n")
