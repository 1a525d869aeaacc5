"""Seed inputs for the fuzz targets, made from the procedural scenes (nothing is shipped)."""
from __future__ import annotations

import base64
import json
from pathlib import Path


def write_seeds(out: Path) -> dict[str, Path]:
    """Writes seed corpora under `out`/<target>/ and returns the directories."""
    from kdsm.io.gltf_write import write_gltf
    from kdsm.scenes import mohawk

    spec = mohawk.build(scale=0.002, frames=2)
    body = spec.body
    body.rest_vertices = body.rest_vertices[:]
    dirs = {t: out / t for t in ("gltf", "scene")}
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    # A tiny skinned body keeps each execution fast: one triangle soup of a few triangles.
    small = _tiny(body)
    write_gltf(dirs["gltf"] / "skinned.glb", small)
    write_gltf(dirs["gltf"] / "soup.gltf", small, indexed=False, interpolation="STEP")
    (dirs["gltf"] / "rigid.gltf").write_text(_rigid())
    scenes = {
        "builtin.toml": '[scene]\nbuiltin = "mohawk"\nscale = 0.5\n[frames]\nstart = 0\nend = 3\n'
                        '[kdsm]\ncell_size = 0.09\n[hair]\nthickness = 0.001\n[output]\ndir = "o"\npreview = false\n',
        "body.toml": '[scene]\nname = "x"\n[body]\nfile = "seed.glb"\nanimation = "take"\nfps = 30\ntime_start = 0.0\n'
                     'time_end = 1.0\nstatic = false\nscale = 0.01\n[groom.generate]\nstrands = 10\nparticles = 40\n'
                     'comb = [0, -1, 0]\nlength = 0.02\n',
        "groom.toml": '[body]\nfile = "seed.glb"\n[groom]\nfile = "g.usda"\nprim = "/G"\ntime = 1.0\n'
                      'max_root_distance = 0.1\n[kdsm]\ntet_mesh = "t.vtk"\n',
    }
    for name, text in scenes.items():
        (dirs["scene"] / name).write_text(text)
    return dirs


def _tiny(body):
    import dataclasses

    import numpy as np

    t = body.triangles[:8]
    used, inv = np.unique(t, return_inverse=True)
    return dataclasses.replace(body, rest_vertices=body.rest_vertices[used], triangles=inv.reshape(-1, 3).astype(np.uint32),
                               skin_weights=body.skin_weights[used])


def _rigid() -> str:
    import numpy as np

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    idx = np.array([0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3], np.uint16)
    times = np.array([0.0, 1.0], np.float32)
    rot = np.array([[0, 0, 0, 1], [0, 0, 0.7071, 0.7071]], np.float32)
    blob = pos.tobytes() + idx.tobytes() + times.tobytes() + rot.tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"children": [1], "translation": [0, 1, 0]}, {"mesh": 0, "matrix": np.eye(4).reshape(-1).tolist()}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                         {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"},
                         {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR"},
                         {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC4"}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                           {"buffer": 0, "byteOffset": 48, "byteLength": 24},
                           {"buffer": 0, "byteOffset": 72, "byteLength": 8},
                           {"buffer": 0, "byteOffset": 80, "byteLength": 32, "byteStride": 16}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
           "animations": [{"name": "spin", "samplers": [{"input": 2, "output": 3, "interpolation": "LINEAR"}],
                           "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}]}
    return json.dumps(doc)
