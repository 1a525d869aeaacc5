"""Scene files (TOML): what to run and how, validated field by field.

    [scene]
    builtin = "mohawk"     # a built-in procedural scene (see `kdsm scenes`)
    scale = 1.0            # hair count scale
    seed = 0

    [frames]
    start = 0              # first frame (inclusive)
    end = 47               # last frame (inclusive)

    [body]                 # instead of scene.builtin: a character from a file
    file = "hero.glb"      # .glb/.gltf, .usd/.usda/.usdc, .obj (relative to the scene file)
    animation = "walk"     # glTF animation name (default: the first)
    fps = 24.0             # frames per second the animation is sampled at
    time_start = 0.0       # seconds (default: the animation's first key)
    time_end = 2.0         # seconds (default: its last key)
    static = false         # accept a body without animation as one still frame
    prim = "/Root/Body"    # USD prim to read (default: the SkelRoot, or the first Mesh)
    scale = 1.0            # metres per file unit on top of the file's own units

    [groom]
    file = "hero_groom.usd"   # BasisCurves; or a [groom.generate] table instead
    prim = "/Groom"
    time = 1001.0             # time code of the reference pose
    max_root_distance = 0.003 # m (default: 1e-2 x body size)
    [groom.generate]          # fur grown by kdsm.generate_fur (also over a built-in body)
    strands = 2000
    particles = 20000
    region = { min = [-0.1, 1.5, -inf], max = [0.1, inf, inf], falloff = 0.01 }  # m, rest pose

    [kdsm]
    cell_size = 0.03       # lattice cube edge, m (default: from the body and hair)
    tet_mesh = "cage.vtk"  # a user tet mesh (any format meshio reads) instead of the lattice
    box = true             # or one box of 5 tets around the body and hair

    [hair]
    mode = "kinematic"     # or strands, dynamic-mesh, dynamic-mesh+strands (default: the scene's)
    thickness = 0.0003     # hair-to-skin distance, m (default: 1e-3 x body size)
    pushout = "exact"      # or "kdsm": the body's distance carried by the KDSM (faster)
    active_from = 1.0      # s: strands simulated only from here ...
    active_until = 2.0     # ... to here (and the other kdsm.sections [hair] fields)

    [[colliders]]          # a capsule pushing the simulated hairs, keyed over time
    radius = 0.01
    keys = [[0.0, [0, 1, 0], [0.2, 1, 0]], [1.0, [0, 1, 0.5], [0.2, 1, 0.5]]]  # [t s, a m, b m]

    [output]
    dir = "out/mohawk"     # relative to the scene file
    preview = true
    preview_pngs = 4
    width = 1280
    height = 720
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from kdsm.errors import KdsmError
from kdsm.modes import HAIR_MODES, PUSHOUTS, STRAND_MODES

# field -> (type, required); sections not listed here are rejected.
_SCHEMA: dict[str, dict[str, tuple[type | tuple, bool]]] = {
    "scene": {"builtin": (str, True), "scale": ((int, float), False), "seed": (int, False)},
    "frames": {"start": (int, False), "end": (int, False)},
    "kdsm": {"cell_size": ((int, float), False), "repair": (bool, False)},
    "hair": {"mode": (str, False), "thickness": ((int, float), False), "pushout": (str, False)},
    "output": {"dir": (str, False), "preview": (bool, False), "preview_pngs": (int, False),
               "width": (int, False), "height": (int, False), "velocities": (bool, False)},
}
# Sections whose fields kdsm.sections validates (with their defaults and ranges).
_STAGE_SECTIONS = ("styles", "water", "coupling", "hairless")
_SCHEMA.update({section: {} for section in _STAGE_SECTIONS})
_NUMBER = (int, float)
_VEC3 = "vec3"
_SCHEMA["scene"]["builtin"] = (str, False)
_SCHEMA["scene"]["name"] = (str, False)
_SCHEMA["body"] = {"file": (str, False), "builtin": (str, False), "motion": (str, False), "frames": (int, False),
                   "fur": (bool, False),
                   "animation": (str, False), "fps": (_NUMBER, False),
                   "time_start": (_NUMBER, False), "time_end": (_NUMBER, False), "static": (bool, False),
                   "prim": (str, False), "scale": (_NUMBER, False)}
_SCHEMA["groom"] = {"file": (str, False), "prim": (str, False), "time": (_NUMBER, False),
                    "max_root_distance": (_NUMBER, False), "generate": (dict, False)}
_SCHEMA["kdsm"]["tet_mesh"] = (str, False)
_SCHEMA["kdsm"]["box"] = (bool, False)
_SCHEMA["colliders"] = {}  # [[colliders]]: an array of tables (kdsm.sections.colliders_section)
_GENERATE: dict[str, tuple] = {
    "strands": (int, True), "particles": (int, False), "length": (_NUMBER, False),
    "length_jitter": (_NUMBER, False), "bend": (_NUMBER, False), "comb": (_VEC3, False), "curl": (_NUMBER, False),
    "curl_turns": (_NUMBER, False), "noise": (_NUMBER, False), "root_width": (_NUMBER, False),
    "tip_ratio": (_NUMBER, False), "seed": (int, False), "region": (dict, False),
}


@dataclass
class SceneFile:
    """A validated scene file."""

    path: Path
    builtin: str | None
    scale: float = 1.0
    seed: int = 0
    start: int | None = None
    end: int | None = None
    cell_size: float | None = None
    repair: bool = True
    hair_mode: str | None = None  # None: the scene's own mode
    thickness: float | None = None
    pushout: str = "exact"
    out_dir: Path | None = None
    preview: bool = True
    preview_pngs: int = 4
    width: int = 1280
    height: int = 720
    name: str | None = None
    body: dict | None = None          # validated [body] fields, "file" resolved to a Path
    groom: dict | None = None         # validated [groom] fields (no "generate"), "file" resolved
    generate: dict | None = None      # validated [groom.generate] fields
    tet_mesh: Path | None = None
    kdsm_box: bool = False            # [kdsm] box: one box of 5 tets instead of the lattice
    colliders: tuple = ()             # [[colliders]] (kdsm.sections.colliders_section)
    velocities: bool = True
    body_builtin: str | None = None   # [body] builtin: a built-in body and its fur
    motion: str | None = None         # [body] motion of a built-in body
    body_frames: int | None = None    # [body] frames: a built-in body's animation length
    body_fur: bool = True             # [body] fur: a built-in body with its fur (false: the body alone)
    dynamics: dict | None = None      # [hair] dynamics fields and [hair.mesh] (kdsm.sections.hair_dynamics)
    blend: dict | None = None         # [hair.blend] curves, or None
    styles: dict | None = None        # [styles] as a style config (kdsm.sections.styles_section)
    water: dict | None = None         # [water] (kdsm.sections.water_section)
    coupling: dict | None = None      # [coupling] (kdsm.sections.coupling_section)
    hairless: dict | None = None      # [hairless] (kdsm.sections.hairless_section)


def _type_name(t) -> str:
    if isinstance(t, tuple):
        return "a number"
    if t == _VEC3:
        return "an array of 3 numbers"
    return {str: "a string", int: "an integer", bool: "true or false", float: "a number", dict: "a table"}[t]


def _type_ok(t, v) -> bool:
    if t == _VEC3:
        return (isinstance(v, list) and len(v) == 3
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))
    return isinstance(v, t) and not (t in (int, (int, float)) and isinstance(v, bool))


def _check_fields(path: Path, where: str, table: dict, schema: dict) -> None:
    for key, v in table.items():
        if key not in schema:
            raise KdsmError(f"{path}: {where}.{key}: unknown field (expected one of: {', '.join(schema)})")
        t, _ = schema[key]
        if not _type_ok(t, v):
            raise KdsmError(f"{path}: {where}.{key}: expected {_type_name(t)}, found {v!r}")
    for key, (_, required) in schema.items():
        if required and key not in table:
            raise KdsmError(f"{path}: {where}.{key}: required field is missing")


def _file_field(path: Path, where: str, value: str) -> Path:
    f = path.parent / value
    if not f.is_file():
        raise KdsmError(f"{path}: {where}: expected an existing file, found no file at {f}")
    return f


def _positive(path: Path, where: str, v, *, allow_zero: bool = False) -> None:
    import math

    if v is not None and not (math.isfinite(v) and (v >= 0 if allow_zero else v > 0)):
        raise KdsmError(f"{path}: {where}: expected a {'non-negative' if allow_zero else 'positive'} number, found {v}")


def _inputs(path: Path, data: dict, scene: "SceneFile") -> None:
    """Validates [body], [groom], [groom.generate] and kdsm.tet_mesh into `scene`."""
    body, groom = data.get("body"), data.get("groom")
    if body is not None and scene.builtin is not None:
        raise KdsmError(f"{path}: scene.builtin: give either a built-in scene or a [body], not both")
    if body is None:
        if groom is not None:
            raise KdsmError(f"{path}: groom: a [groom] needs a [body] (built-in scenes bring their own groom)")
        return
    if ("file" in body) == ("builtin" in body):
        raise KdsmError(f"{path}: body: expected exactly one of body.file or body.builtin, found "
                        f"{'both' if 'file' in body else 'neither'}")
    if "builtin" in body:
        _builtin_body(path, body, scene)
        if groom is not None:  # the user's hair instead of the body's own fur
            _groom(path, groom, scene)
        return
    for key in ("motion", "frames", "fur"):
        if key in body:
            raise KdsmError(f"{path}: body.{key}: only for a built-in body (body.builtin)")
    b = dict(body)
    b["file"] = _file_field(path, "body.file", body["file"])
    for key in ("fps", "scale"):
        _positive(path, f"body.{key}", b.get(key))
    if b.get("time_start") is not None and b.get("time_end") is not None and b["time_end"] < b["time_start"]:
        raise KdsmError(f"{path}: body.time_end: {b['time_end']} is before body.time_start {b['time_start']}")
    scene.body = b
    if groom is None and ("hairless" in data or "water" in data):
        return  # a body without hair in water: no groom
    if groom is None:
        raise KdsmError(f"{path}: groom: a [groom] with a file or a [groom.generate] table is required with [body]")
    _groom(path, groom, scene)


def _groom(path: Path, groom: dict, scene: "SceneFile") -> None:
    """Validates [groom] and [groom.generate] (with its region) into `scene`."""
    g = {k: v for k, v in groom.items() if k != "generate"}
    gen = groom.get("generate")
    if ("file" in g) == (gen is not None):
        raise KdsmError(f"{path}: groom: expected exactly one of groom.file or [groom.generate], found "
                        f"{'both' if gen is not None else 'neither'}")
    if "file" in g:
        g["file"] = _file_field(path, "groom.file", g["file"])
    _positive(path, "groom.max_root_distance", g.get("max_root_distance"))
    scene.groom = g
    if gen is not None:
        _check_fields(path, "groom.generate", gen, _GENERATE)
        if gen["strands"] < 1 or gen["strands"] > 50_000_000:
            raise KdsmError(f"{path}: groom.generate.strands: expected 1..50000000, found {gen['strands']}")
        particles = gen.get("particles", 10 * gen["strands"])
        if particles < 2 * gen["strands"] or particles > 500_000_000:
            raise KdsmError(f"{path}: groom.generate.particles: expected at least 2 per strand "
                            f"({2 * gen['strands']}) and at most 500000000, found {particles}")
        for key in ("length", "root_width", "curl_turns"):
            _positive(path, f"groom.generate.{key}", gen.get(key))
        for key in ("length_jitter", "noise", "curl", "tip_ratio"):
            _positive(path, f"groom.generate.{key}", gen.get(key), allow_zero=True)
        if gen.get("length_jitter", 0) >= 1:
            raise KdsmError(f"{path}: groom.generate.length_jitter: expected a fraction below 1, found "
                            f"{gen['length_jitter']}")
        scene.generate = dict(gen)
        if "region" in gen:
            from kdsm.sections import region_section

            scene.generate["region"] = region_section(path, "groom.generate.region", gen["region"])


def _builtin_body(path: Path, body: dict, scene: "SceneFile") -> None:
    """[body] builtin (and motion): a built-in body with its own fur (replaced by a [groom])."""
    from kdsm.scenes import bodies

    extra = [k for k in body if k not in ("builtin", "motion", "frames", "fur")]
    if extra:
        raise KdsmError(f"{path}: body.{extra[0]}: not used with body.builtin (only body.motion, body.frames and "
                        "body.fur are)")
    scene.body_fur = body.get("fur", True)
    if "frames" in body and not 1 <= body["frames"] <= 100_000:
        raise KdsmError(f"{path}: body.frames: expected 1..100000 frames, found {body['frames']}")
    scene.body_frames = body.get("frames")
    name = body["builtin"]
    if name not in bodies.names():
        raise KdsmError(f"{path}: body.builtin: expected one of {', '.join(bodies.names())}, found {name!r}")
    motion = body.get("motion")
    if motion is not None and motion not in bodies.motions(name):
        raise KdsmError(f"{path}: body.motion: expected one of {', '.join(bodies.motions(name))} for body "
                        f"{name!r}, found {motion!r}")
    scene.body_builtin, scene.motion = name, motion


def _stage_sections(path: Path, data: dict, scene: "SceneFile") -> None:
    """[hair] dynamics, [hair.mesh], [hair.blend], [styles], [water], [coupling], [hairless]."""
    from kdsm import sections

    hair = data.get("hair", {})
    scene.dynamics = sections.hair_dynamics(path, hair)
    if "blend" in hair:
        scene.blend = sections.validate(path, "hair.blend", hair["blend"], sections.BLEND_FIELDS)
    if "styles" in data:
        scene.styles = sections.styles_section(path, data["styles"])
    if "water" in data:
        scene.water = sections.water_section(path, data["water"])
    if "coupling" in data:
        if "water" not in data:
            raise KdsmError(f"{path}: coupling: a [coupling] needs a [water] to couple the hair to")
        scene.coupling = sections.coupling_section(path, data["coupling"])
    if "hairless" in data:
        if "water" not in data:
            raise KdsmError(f"{path}: hairless: a [hairless] body drags water: it needs a [water]")
        if data.get("groom") is not None or scene.builtin is not None:
            raise KdsmError(f"{path}: hairless: a hairless body has no groom; give a [body] and no [groom]")
        scene.hairless = sections.hairless_section(path, data["hairless"])
    scene.colliders = sections.colliders_section(path, data.get("colliders", []))
    if scene.colliders and scene.hair_mode not in STRAND_MODES:
        raise KdsmError(f"{path}: colliders: colliders push simulated strands: expected hair.mode "
                        f"{' or '.join(map(repr, STRAND_MODES))}, found {scene.hair_mode or 'kinematic'!r}")
    if scene.styles is not None and scene.styles.get("from_water") and scene.water is None:
        raise KdsmError(f"{path}: styles.wetness.source: 'water' needs a [water] section")
    _water_alone(path, data, scene)
    hair = scene.builtin is not None or scene.groom is not None or scene.generate is not None or (
        scene.body_builtin is not None and scene.hairless is None and scene.body_fur)
    if scene.water is not None and hair and scene.hairless is None and scene.styles is None:
        raise KdsmError(f"{path}: styles: hair in [water] needs [styles] (at least a dry style) for its wet look")


def _water_alone(path: Path, data: dict, scene: "SceneFile") -> None:
    """A file without a body is water alone: [water] with its `duration` (and `fps`), and no
    section about a body or hair; a file with a body takes its frame rate and length from
    the body's animation instead."""
    if scene.water is None:
        return
    bodiless = scene.builtin is None and scene.body is None and scene.body_builtin is None
    if not bodiless:
        for key in ("fps", "duration"):
            if scene.water[key] is not None:
                raise KdsmError(f"{path}: water.{key}: only for water without a [body] (the body's animation sets "
                                "the frames)")
        return
    for section in ("hair", "styles", "coupling", "hairless", "kdsm", "groom"):
        if section in data:
            raise KdsmError(f"{path}: {section}: a scene without a [body] is water alone; [{section}] needs a [body]")
    if scene.water["duration"] is None:
        raise KdsmError(f"{path}: water.duration: required field is missing (water without a [body] runs this many "
                        "seconds)")


def load_scene_file(path: str | Path) -> SceneFile:
    """Reads and validates a scene file; raises KdsmError naming the file and field."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise KdsmError(f"{path}: scene file not found") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as e:
        raise KdsmError(f"{path}: cannot read the scene file ({e.__class__.__name__})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise KdsmError(f"{path}: malformed TOML: {e}") from None
    for section, value in data.items():
        if section not in _SCHEMA:
            raise KdsmError(f"{path}: unknown section [{section}] (expected one of: {', '.join(_SCHEMA)})")
        if section == "colliders":
            continue  # an array of tables, checked with the stage sections
        if not isinstance(value, dict):
            raise KdsmError(f"{path}: {section}: expected a [{section}] table, found {type(value).__name__}")
        if section == "hair":
            from kdsm import sections

            known = {**_SCHEMA["hair"], **{k: (object, False) for k in (*sections.field_tables()["hair"], "mesh",
                                                                        "blend")}}
            _check_fields(path, section, value, known)
        elif section not in _STAGE_SECTIONS:
            _check_fields(path, section, value, _SCHEMA[section])
    if "builtin" not in data.get("scene", {}) and "body" not in data and "water" not in data:
        raise KdsmError(f"{path}: scene.builtin: required field is missing (or give a [body] file, or a [water] "
                        "for water alone)")

    def get(section, key, default=None):
        return data.get(section, {}).get(key, default)

    from kdsm import scenes

    scene = SceneFile(path=path, builtin=get("scene", "builtin"), name=get("scene", "name"))
    _inputs(path, data, scene)
    tet = get("kdsm", "tet_mesh")
    if tet is not None:
        scene.tet_mesh = _file_field(path, "kdsm.tet_mesh", tet)
    scene.kdsm_box = bool(get("kdsm", "box", False))
    if scene.kdsm_box and (tet is not None or get("kdsm", "cell_size") is not None):
        raise KdsmError(f"{path}: kdsm.box: the box is the whole KDSM; expected no kdsm.tet_mesh or kdsm.cell_size "
                        f"with it, found kdsm.{'tet_mesh' if tet is not None else 'cell_size'}")
    if scene.builtin is not None and scene.builtin not in scenes.names():
        raise KdsmError(f"{path}: scene.builtin: unknown scene '{scene.builtin}' "
                        f"(built-in scenes: {', '.join(scenes.names())})")
    scene.scale = float(get("scene", "scale", 1.0))
    if not (scene.scale > 0 and scene.scale < float("inf")):
        raise KdsmError(f"{path}: scene.scale: expected a positive number, found {scene.scale}")
    scene.seed = int(get("scene", "seed", 0))
    scene.start = get("frames", "start")
    scene.end = get("frames", "end")
    if scene.start is not None and scene.end is not None and scene.end < scene.start:
        raise KdsmError(f"{path}: frames.end: {scene.end} is before frames.start {scene.start}")
    cell = get("kdsm", "cell_size")
    if cell is not None and tet is not None:
        raise KdsmError(f"{path}: kdsm.cell_size: give either kdsm.cell_size or kdsm.tet_mesh, not both")
    if cell is not None and not (cell > 0 and cell < float("inf")):
        raise KdsmError(f"{path}: kdsm.cell_size: expected a positive length in metres, found {cell}")
    scene.cell_size = None if cell is None else float(cell)
    scene.repair = bool(get("kdsm", "repair", True))
    scene.hair_mode = get("hair", "mode")
    if scene.hair_mode is not None and scene.hair_mode not in HAIR_MODES:
        raise KdsmError(f"{path}: hair.mode: expected one of {', '.join(HAIR_MODES)}, found {scene.hair_mode!r}")
    th = get("hair", "thickness")
    if th is not None and not (th >= 0 and th < float("inf")):
        raise KdsmError(f"{path}: hair.thickness: expected a non-negative length in metres, found {th}")
    scene.thickness = None if th is None else float(th)
    scene.pushout = get("hair", "pushout", "exact")
    if scene.pushout not in PUSHOUTS:
        raise KdsmError(f"{path}: hair.pushout: expected one of {', '.join(PUSHOUTS)}, found {scene.pushout!r}")
    out = get("output", "dir")
    scene.out_dir = None if out is None else (path.parent / out)
    scene.preview = bool(get("output", "preview", True))
    scene.velocities = bool(get("output", "velocities", True))
    scene.preview_pngs = int(get("output", "preview_pngs", 4))
    if not 0 <= scene.preview_pngs <= 1000:
        raise KdsmError(f"{path}: output.preview_pngs: expected 0..1000, found {scene.preview_pngs}")
    for key in ("width", "height"):
        v = get("output", key)
        if v is not None:
            if v < 16 or v > 8192 or v % 2:
                raise KdsmError(f"{path}: output.{key}: expected an even number of pixels in 16..8192, found {v}")
            setattr(scene, key, int(v))
    _stage_sections(path, data, scene)
    return scene
