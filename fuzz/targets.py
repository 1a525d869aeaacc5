"""Fuzz targets: bytes in, and either a result or a KdsmError out. Anything else is a bug."""
from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

from kdsm.errors import KdsmError

# Repairs log warnings; the fuzzer wants only crashes.
logging.getLogger("kdsm").addHandler(logging.NullHandler())
logging.getLogger("kdsm").propagate = False

_DIR = Path(tempfile.mkdtemp(prefix="kdsm-fuzz-"))


def _file(data: bytes, name: str) -> Path:
    p = _DIR / f"{os.getpid()}-{name}"
    p.write_bytes(data)
    return p


def gltf(data: bytes) -> None:
    """The glTF reader on `data` as a .glb and as a .gltf, static bodies allowed."""
    from kdsm.io.gltf import read_gltf

    for name in ("in.glb", "in.gltf"):
        try:
            read_gltf(_file(data, name), static=True)
        except KdsmError:
            pass


def scene(data: bytes) -> None:
    """The scene-file reader on `data` (files it names are looked up beside it)."""
    from kdsm.scene import load_scene_file

    try:
        load_scene_file(_file(data, "scene.toml"))
    except KdsmError:
        pass


TARGETS = {"gltf": gltf, "scene": scene}
