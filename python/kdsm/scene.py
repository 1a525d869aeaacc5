"""Scene files (TOML): what to run and how, validated field by field.

    [scene]
    builtin = "mohawk"     # a built-in procedural scene (see `kdsm scenes`)
    scale = 1.0            # hair count scale
    seed = 0

    [frames]
    start = 0              # first frame (inclusive)
    end = 47               # last frame (inclusive)

    [kdsm]
    cell_size = 0.03       # lattice cube edge, m (default: from the body and hair)

    [hair]
    mode = "kinematic"     # or strands, dynamic-mesh, dynamic-mesh+strands (default: the scene's)
    thickness = 0.0003     # hair-to-skin distance, m (default: 1e-3 x body size)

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

# field -> (type, required); sections not listed here are rejected.
_SCHEMA: dict[str, dict[str, tuple[type | tuple, bool]]] = {
    "scene": {"builtin": (str, True), "scale": ((int, float), False), "seed": (int, False)},
    "frames": {"start": (int, False), "end": (int, False)},
    "kdsm": {"cell_size": ((int, float), False), "repair": (bool, False)},
    "hair": {"mode": (str, False), "thickness": ((int, float), False)},
    "output": {"dir": (str, False), "preview": (bool, False), "preview_pngs": (int, False),
               "width": (int, False), "height": (int, False)},
}
_HAIR_MODES = ("kinematic", "strands", "dynamic-mesh", "dynamic-mesh+strands")  # kdsm.dynamics.MODES


@dataclass
class SceneFile:
    """A validated scene file."""

    path: Path
    builtin: str
    scale: float = 1.0
    seed: int = 0
    start: int | None = None
    end: int | None = None
    cell_size: float | None = None
    repair: bool = True
    hair_mode: str | None = None  # None: the scene's own mode
    thickness: float | None = None
    out_dir: Path | None = None
    preview: bool = True
    preview_pngs: int = 4
    width: int = 1280
    height: int = 720


def _type_name(t) -> str:
    if isinstance(t, tuple):
        return "a number"
    return {str: "a string", int: "an integer", bool: "true or false", float: "a number"}[t]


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
        if not isinstance(value, dict):
            raise KdsmError(f"{path}: {section}: expected a [{section}] table, found {type(value).__name__}")
        for key, v in value.items():
            if key not in _SCHEMA[section]:
                raise KdsmError(f"{path}: {section}.{key}: unknown field (expected one of: "
                                f"{', '.join(_SCHEMA[section])})")
            t, _ = _SCHEMA[section][key]
            ok = isinstance(v, t) and not (t in (int, (int, float)) and isinstance(v, bool))
            if not ok:
                raise KdsmError(f"{path}: {section}.{key}: expected {_type_name(t)}, found {v!r}")
    for section, fields in _SCHEMA.items():
        for key, (_, required) in fields.items():
            if required and key not in data.get(section, {}):
                raise KdsmError(f"{path}: {section}.{key}: required field is missing")

    def get(section, key, default=None):
        return data.get(section, {}).get(key, default)

    from kdsm import scenes

    scene = SceneFile(path=path, builtin=get("scene", "builtin"))
    if scene.builtin not in scenes.names():
        raise KdsmError(f"{path}: scene.builtin: unknown scene '{scene.builtin}' "
                        f"(built-in scenes: {', '.join(scenes.names())})")
    scene.scale = float(get("scene", "scale", 1.0))
    if not scene.scale > 0:
        raise KdsmError(f"{path}: scene.scale: expected a positive number, found {scene.scale}")
    scene.seed = int(get("scene", "seed", 0))
    scene.start = get("frames", "start")
    scene.end = get("frames", "end")
    if scene.start is not None and scene.end is not None and scene.end < scene.start:
        raise KdsmError(f"{path}: frames.end: {scene.end} is before frames.start {scene.start}")
    cell = get("kdsm", "cell_size")
    if cell is not None and not cell > 0:
        raise KdsmError(f"{path}: kdsm.cell_size: expected a positive length in metres, found {cell}")
    scene.cell_size = None if cell is None else float(cell)
    scene.repair = bool(get("kdsm", "repair", True))
    scene.hair_mode = get("hair", "mode")
    if scene.hair_mode is not None and scene.hair_mode not in _HAIR_MODES:
        raise KdsmError(f"{path}: hair.mode: expected one of {', '.join(_HAIR_MODES)}, found {scene.hair_mode!r}")
    th = get("hair", "thickness")
    if th is not None and not th >= 0:
        raise KdsmError(f"{path}: hair.thickness: expected a non-negative length in metres, found {th}")
    scene.thickness = None if th is None else float(th)
    out = get("output", "dir")
    scene.out_dir = None if out is None else (path.parent / out)
    scene.preview = bool(get("output", "preview", True))
    scene.preview_pngs = int(get("output", "preview_pngs", 4))
    for key in ("width", "height"):
        v = get("output", key)
        if v is not None:
            if v < 16 or v > 8192 or v % 2:
                raise KdsmError(f"{path}: output.{key}: expected an even number of pixels in 16..8192, found {v}")
            setattr(scene, key, int(v))
    return scene
