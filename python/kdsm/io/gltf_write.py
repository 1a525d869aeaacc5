"""glTF 2.0 export of a skinned, animated Body (a `.glb`, or a `.gltf` with an embedded buffer).

Used to make test assets and fuzzing seeds from the procedural scenes, and to hand a kdsm
body to other tools. One skinned mesh node, one node per joint (TRS, parents from the
skeleton), inverseBindMatrices from the bind pose, JOINTS_0/WEIGHTS_0 (+_1 beyond four
influences), and one animation with translation/rotation/scale channels keyed at every frame.
"""
from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

from kdsm.body import Body


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """(...,3,3) rotation matrices -> (...,4) unit quaternions (x, y, z, w), w >= 0."""
    r = np.asarray(r, np.float64)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    q = np.stack([
        np.sqrt(np.maximum(0, 1 + m00 - m11 - m22)) / 2,
        np.sqrt(np.maximum(0, 1 - m00 + m11 - m22)) / 2,
        np.sqrt(np.maximum(0, 1 - m00 - m11 + m22)) / 2,
        np.sqrt(np.maximum(0, 1 + m00 + m11 + m22)) / 2,
    ], -1)
    q[..., 0] = np.copysign(q[..., 0], r[..., 2, 1] - r[..., 1, 2])
    q[..., 1] = np.copysign(q[..., 1], r[..., 0, 2] - r[..., 2, 0])
    q[..., 2] = np.copysign(q[..., 2], r[..., 1, 0] - r[..., 0, 1])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(...,4,4) affine matrices without shear -> translation (...,3), quaternion (...,4), scale (...,3)."""
    t = m[..., :3, 3]
    s = np.linalg.norm(m[..., :3, :3], axis=-2)
    return t, matrix_to_quat(m[..., :3, :3] / s[..., None, :]), s


class _Builder:
    def __init__(self):
        self.blob = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, array: np.ndarray, kind: str, ctype: int, *, minmax: bool = False) -> int:
        a = np.ascontiguousarray(array)
        while len(self.blob) % 4:
            self.blob.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": a.nbytes})
        self.blob += a.tobytes()
        acc = {"bufferView": len(self.views) - 1, "componentType": ctype, "count": int(a.shape[0]), "type": kind}
        if minmax:
            flat = a.reshape(a.shape[0], -1)
            acc["min"], acc["max"] = flat.min(axis=0).tolist(), flat.max(axis=0).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1


def write_gltf(path: str | Path, body: Body, *, indexed: bool = True, interpolation: str = "LINEAR",
               animation_name: str = "take", scale: float = 1.0) -> Path:
    """Writes `body` (skeleton, skin weights, joint_world at body.fps) as glTF 2.0.

    indexed        False writes a non-indexed triangle soup (3 vertices per triangle)
    interpolation  "LINEAR", "STEP" or "CUBICSPLINE" (zero tangents) for the keyed channels
    scale          multiplies every length (positions and translations), e.g. 100 for centimetres
    A `.glb` suffix writes the binary container, anything else a `.gltf` with a data-URI buffer.
    """
    path = Path(path)
    sk = body.skeleton
    J = sk.joint_count
    S = np.diag([scale, scale, scale, 1.0])
    Si = np.diag([1 / scale, 1 / scale, 1 / scale, 1.0])
    bind = S @ sk.bind_world @ Si
    world = S @ body.joint_world @ Si
    b = _Builder()
    verts = np.asarray(body.rest_vertices, np.float64) * scale
    tris = np.asarray(body.triangles, np.int64)
    weights = np.asarray(body.skin_weights, np.float32)
    if not indexed:
        src = tris.reshape(-1)
        verts, weights = verts[src], weights[src]
    sets = 1 if J <= 4 or (weights > 0).sum(axis=1).max() <= 4 else 2
    padded = np.pad(weights, ((0, 0), (0, max(0, 4 * sets - J))))
    top = np.argsort(-padded, axis=1, kind="stable")[:, : 4 * sets]
    w = np.take_along_axis(padded, top, axis=1)
    top = np.where(top < J, top, 0)
    w = w / w.sum(axis=1, keepdims=True)
    attrs = {"POSITION": b.add(verts.astype(np.float32), "VEC3", 5126, minmax=True)}
    for k in range(sets):
        attrs[f"JOINTS_{k}"] = b.add(top[:, 4 * k: 4 * k + 4].astype(np.uint16), "VEC4", 5123)
        attrs[f"WEIGHTS_{k}"] = b.add(w[:, 4 * k: 4 * k + 4].astype(np.float32), "VEC4", 5126)
    prim = {"attributes": attrs, "mode": 4}
    if indexed:
        prim["indices"] = b.add(tris.reshape(-1).astype(np.uint32), "SCALAR", 5125)
    ibm = np.linalg.inv(bind).transpose(0, 2, 1).reshape(J, 16).astype(np.float32)
    ibm_acc = b.add(ibm, "MAT4", 5126)

    parents = np.asarray(sk.parents)
    # Joint j is node j; the mesh node is node J.
    rest_local = np.array([bind[j] if parents[j] < 0 else np.linalg.inv(bind[parents[j]]) @ bind[j]
                           for j in range(J)])
    nodes = []
    for j in range(J):
        t, q, s = decompose(rest_local[j])
        node = {"name": sk.names[j], "translation": t.tolist(), "rotation": q.tolist(), "scale": s.tolist()}
        kids = [int(c) for c in np.flatnonzero(parents == j)]
        if kids:
            node["children"] = kids
        nodes.append(node)
    nodes.append({"name": body.name, "mesh": 0, "skin": 0})
    roots = [int(j) for j in np.flatnonzero(parents < 0)] + [J]

    F = world.shape[0]
    local = world.copy()
    for j in range(J):
        if parents[j] >= 0:
            local[:, j] = np.linalg.inv(world[:, parents[j]]) @ world[:, j]
    t, q, s = decompose(local)
    # Consecutive quaternions on the same hemisphere, so interpolation takes the short way.
    for f in range(1, F):
        flip = np.einsum("ij,ij->i", q[f], q[f - 1]) < 0
        q[f, flip] *= -1
    times = b.add((np.arange(F) / body.fps).astype(np.float32).reshape(F, 1), "SCALAR", 5126, minmax=True)
    samplers, channels = [], []
    for j in range(J):
        for pth, val, kind in (("translation", t[:, j], "VEC3"), ("rotation", q[:, j], "VEC4"),
                               ("scale", s[:, j], "VEC3")):
            if interpolation == "CUBICSPLINE":  # zero tangents: the keys exactly, smooth between
                val = np.stack([np.zeros_like(val), val, np.zeros_like(val)], 1).reshape(-1, val.shape[-1])
            samplers.append({"input": times, "output": b.add(val.astype(np.float32), kind, 5126),
                             "interpolation": interpolation})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": pth}})
    doc = {
        "asset": {"version": "2.0", "generator": "kdsm"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"name": body.name, "primitives": [prim]}],
        "skins": [{"joints": list(range(J)), "inverseBindMatrices": ibm_acc}],
        "animations": [{"name": animation_name, "samplers": samplers, "channels": channels}],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": len(b.blob)}],
    }
    while len(b.blob) % 4:
        b.blob.append(0)
    if path.suffix.lower() == ".glb":
        text = json.dumps(doc, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)
        total = 12 + 8 + len(text) + 8 + len(b.blob)
        out = struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<II", len(text), 0x4E4F534A) + text
        out += struct.pack("<II", len(b.blob), 0x004E4942) + bytes(b.blob)
        path.write_bytes(out)
    else:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(b.blob)).decode()
        path.write_text(json.dumps(doc))
    return path
