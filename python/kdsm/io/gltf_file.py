"""glTF 2.0 containers: `.glb` and `.gltf` (external or embedded buffers) to JSON + buffers,
and typed, bounds-checked accessor reads.

The format is parsed directly (JSON + little-endian binary chunks) rather than through a
library: every offset, length and index is checked before anything is allocated, so a
truncated, fuzzed or hostile file fails with one message naming the file and the JSON path
(`body.glb: accessors[3].count: ...`), never with a deep traceback or a huge allocation.
"""
from __future__ import annotations

import base64
import binascii
import json
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from kdsm.errors import KdsmError

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
COMPONENT_TYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# An accessor without a bufferView is all zeros; cap what such an accessor may allocate.
MAX_ZERO_COMPONENTS = 1 << 24
MAX_FILE_BYTES = 1 << 33
# Extensions a file may require: quantized attributes are read like any accessor; material,
# texture and light extensions do not touch the geometry kdsm reads.
SUPPORTED_EXTENSIONS = {"KHR_mesh_quantization"}
IGNORED_EXTENSIONS = ("KHR_materials_", "KHR_texture_", "KHR_lights_", "EXT_texture_")


class GltfFile:
    """A parsed glTF document: `json` (dict) and `buffers` (list of bytes), with helpers that
    raise KdsmError naming `name` and the JSON path of the fault."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.name = self.path.name
        try:
            size = self.path.stat().st_size
        except FileNotFoundError:
            raise KdsmError(f"{self.path}: file not found") from None
        except OSError as e:
            raise KdsmError(f"{self.path}: cannot read ({e.__class__.__name__})") from None
        if size > MAX_FILE_BYTES:
            raise KdsmError(f"{self.name}: {size} bytes is larger than the {MAX_FILE_BYTES}-byte limit")
        try:
            data = self.path.read_bytes()
        except OSError as e:
            raise KdsmError(f"{self.path}: cannot read ({e.__class__.__name__})") from None
        self.bin_chunk: bytes | None = None
        if data[:4] == GLB_MAGIC or self.path.suffix.lower() == ".glb":
            text = self._parse_glb(data)
        else:
            text = data
        try:
            doc = json.loads(text)
        except (ValueError, RecursionError) as e:
            raise KdsmError(f"{self.name}: malformed JSON: {str(e)[:200]}") from None
        if not isinstance(doc, dict):
            raise KdsmError(f"{self.name}: expected a JSON object at the top level, found {type(doc).__name__}")
        self.json = doc
        version = self.field(doc, "asset", dict, "asset", required=True).get("version")
        if not isinstance(version, str) or not version.startswith("2"):
            raise KdsmError(f"{self.name}: asset.version: expected a glTF 2.x file, found {version!r}")
        required = doc.get("extensionsRequired", [])
        if not isinstance(required, list):
            raise KdsmError(f"{self.name}: extensionsRequired: expected an array, found {type(required).__name__}")
        for i, ext in enumerate(required):
            if not isinstance(ext, str) or not (ext in SUPPORTED_EXTENSIONS or ext.startswith(IGNORED_EXTENSIONS)):
                raise KdsmError(f"{self.name}: extensionsRequired[{i}]: {ext!r} is not supported (geometry must be "
                                f"uncompressed; re-export without Draco/meshopt compression)")
        self.buffers = [self._load_buffer(i, b) for i, b in enumerate(self.list("buffers"))]

    # --- container ---------------------------------------------------------------------------
    def _parse_glb(self, data: bytes) -> bytes:
        if len(data) < 12:
            raise KdsmError(f"{self.name}: truncated .glb: expected a 12-byte header, found {len(data)} bytes")
        magic, version, length = struct.unpack_from("<4sII", data, 0)
        if magic != GLB_MAGIC:
            raise KdsmError(f"{self.name}: not a binary glTF: expected magic b'glTF', found {magic!r}")
        if version != 2:
            raise KdsmError(f"{self.name}: header version: expected 2, found {version}")
        if length > len(data):
            raise KdsmError(f"{self.name}: truncated .glb: the header says {length} bytes, the file has {len(data)}")
        if length < 20:
            raise KdsmError(f"{self.name}: header length: {length} bytes leaves no room for the JSON chunk")
        offset, index, text = 12, 0, None
        while offset + 8 <= length:
            chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
            start, end = offset + 8, offset + 8 + chunk_length
            if end > length:
                raise KdsmError(f"{self.name}: truncated .glb: chunk {index} needs {chunk_length} bytes at byte "
                                f"{start}, the file ends at {length}")
            if index == 0:
                if chunk_type != CHUNK_JSON:
                    raise KdsmError(f"{self.name}: chunk 0: expected the JSON chunk, found type 0x{chunk_type:08x}")
                text = data[start:end]
            elif index == 1 and chunk_type == CHUNK_BIN:
                self.bin_chunk = data[start:end]
            offset, index = end + (-chunk_length % 4 if end < length else 0), index + 1
        if text is None:
            raise KdsmError(f"{self.name}: truncated .glb: no JSON chunk")
        return text

    def _load_buffer(self, i: int, b) -> bytes:
        where = f"buffers[{i}]"
        if not isinstance(b, dict):
            raise KdsmError(f"{self.name}: {where}: expected an object, found {type(b).__name__}")
        n = self.int_field(b, "byteLength", where, required=True, minimum=0)
        uri = b.get("uri")
        if uri is None:
            if i != 0 or self.bin_chunk is None:
                raise KdsmError(f"{self.name}: {where}: no uri and no binary chunk to read it from")
            data = self.bin_chunk
        elif not isinstance(uri, str):
            raise KdsmError(f"{self.name}: {where}.uri: expected a string, found {type(uri).__name__}")
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                raise KdsmError(f"{self.name}: {where}.uri: expected a base64 data URI, found {head[:60]!r}")
            try:
                data = base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                raise KdsmError(f"{self.name}: {where}.uri: malformed base64 data") from None
        else:
            file = self.path.parent / urllib.parse.unquote(uri)
            try:
                if not file.is_file():  # a device or directory could be read forever
                    raise FileNotFoundError
                with open(file, "rb") as fh:  # never more than the file holds, whatever byteLength says
                    data = fh.read(min(n, file.stat().st_size))
            except FileNotFoundError:
                raise KdsmError(f"{self.name}: {where}.uri: buffer file not found: {file}") from None
            except (OSError, ValueError) as e:
                raise KdsmError(f"{self.name}: {where}.uri: cannot read {uri!r} ({e.__class__.__name__})") from None
        if len(data) < n:
            raise KdsmError(f"{self.name}: {where}.byteLength: {n} bytes, but the buffer holds only {len(data)}")
        return data[:n]

    # --- JSON helpers --------------------------------------------------------------------------
    def error(self, where: str, message: str) -> KdsmError:
        """A KdsmError `name: where: message`."""
        return KdsmError(f"{self.name}: {where}: {message}")

    def list(self, key: str) -> list:
        """Top-level array `key` (empty when absent)."""
        v = self.json.get(key, [])
        if not isinstance(v, list):
            raise self.error(key, f"expected an array, found {type(v).__name__}")
        return v

    def item(self, key: str, index, where: str) -> dict:
        """Element `index` of top-level array `key`, checked; `where` names the referring field."""
        items = self.list(key)
        if isinstance(index, bool) or not isinstance(index, int):
            raise self.error(where, f"expected an index into {key}, found {index!r}")
        if not 0 <= index < len(items):
            noun = {"meshes": "mesh", "accessors": "accessor", "bufferViews": "bufferView", "nodes": "node",
                    "skins": "skin", "scenes": "scene", "animations": "animation"}.get(key, key)
            raise self.error(where, f"{noun} {index} does not exist ({len(items)} in the file)")
        v = items[index]
        if not isinstance(v, dict):
            raise self.error(f"{key}[{index}]", f"expected an object, found {type(v).__name__}")
        return v

    def field(self, obj: dict, key: str, kind, where: str, *, required: bool = False, default=None):
        """obj[key] checked to be of `kind` (a type or tuple); `where` is obj's path."""
        if key not in obj:
            if required:
                raise self.error(f"{where}.{key}" if where != key else key, "required field is missing")
            return default
        v = obj[key]
        if not isinstance(v, kind) or (isinstance(v, bool) and kind in (int, float, (int, float))):
            raise self.error(f"{where}.{key}" if where != key else key,
                             f"expected {getattr(kind, '__name__', 'a number')}, found {v!r:.60}")
        return v

    def int_field(self, obj: dict, key: str, where: str, *, required=False, default=None, minimum=None) -> int:
        """An integer field, optionally with a lower bound."""
        v = self.field(obj, key, int, where, required=required, default=default)
        if v is not None and minimum is not None and v < minimum:
            raise self.error(f"{where}.{key}", f"expected an integer >= {minimum}, found {v}")
        return v

    def numbers(self, obj: dict, key: str, where: str, n: int, default) -> np.ndarray:
        """A fixed-length array of n finite numbers (float64), or `default`."""
        v = obj.get(key)
        if v is None:
            return np.asarray(default, np.float64)
        if (not isinstance(v, list) or len(v) != n
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            raise self.error(f"{where}.{key}", f"expected an array of {n} numbers, found {v!r:.80}")
        a = np.asarray(v, np.float64)
        if not np.isfinite(a).all():
            raise self.error(f"{where}.{key}", "non-finite number")
        return a

    # --- accessors -----------------------------------------------------------------------------
    def accessor(self, index, where: str, *, types: tuple[str, ...], components: tuple[int, ...] | None = None,
                 as_float: bool = True) -> np.ndarray:
        """Reads accessor `index` (referenced from `where`) as a (count, k) array: float64 when
        `as_float` (normalized integers mapped to [0,1] / [-1,1]), else int64. Checks the type,
        component type, bounds of the buffer view and buffer, and finiteness."""
        acc = self.item("accessors", index, where)
        aw = f"accessors[{index}]"
        kind = self.field(acc, "type", str, aw, required=True)
        if kind not in types:
            raise self.error(f"{aw}.type", f"expected {' or '.join(types)} (for {where}), found {kind!r}")
        ctype = self.field(acc, "componentType", int, aw, required=True)
        if ctype not in COMPONENT_TYPES:
            raise self.error(f"{aw}.componentType", f"expected one of {sorted(COMPONENT_TYPES)}, found {ctype}")
        if components is not None and ctype not in components:
            raise self.error(f"{aw}.componentType", f"expected one of {list(components)} for {where}, found {ctype}")
        if "sparse" in acc:
            raise self.error(f"{aw}.sparse", "sparse accessors are not supported")
        count = self.int_field(acc, "count", aw, required=True, minimum=1)
        k = COMPONENTS[kind]
        dtype = np.dtype(COMPONENT_TYPES[ctype])
        elem = k * dtype.itemsize
        normalized = bool(self.field(acc, "normalized", bool, aw, default=False))
        if "bufferView" not in acc:
            if count * k > MAX_ZERO_COMPONENTS:
                raise self.error(f"{aw}.count", f"{count} elements without a bufferView is more than the limit")
            raw = np.zeros((count, k), dtype)
        else:
            vi = acc["bufferView"]
            view = self.item("bufferViews", vi, f"{aw}.bufferView")
            vw = f"bufferViews[{vi}]"
            buf_index = self.field(view, "buffer", int, vw, required=True)
            if not 0 <= buf_index < len(self.buffers):
                raise self.error(f"{vw}.buffer", f"buffer {buf_index} does not exist ({len(self.buffers)} in the file)")
            buf = self.buffers[buf_index]
            v_off = self.int_field(view, "byteOffset", vw, default=0, minimum=0)
            v_len = self.int_field(view, "byteLength", vw, required=True, minimum=1)
            if v_off + v_len > len(buf):
                raise self.error(vw, f"bytes {v_off}..{v_off + v_len} run past buffer {buf_index} "
                                     f"({len(buf)} bytes)")
            stride = self.int_field(view, "byteStride", vw, default=elem, minimum=1)
            if stride < elem:
                raise self.error(f"{vw}.byteStride", f"{stride} is smaller than one {kind} element ({elem} bytes)")
            a_off = self.int_field(acc, "byteOffset", aw, default=0, minimum=0)
            need = a_off + stride * (count - 1) + elem
            if need > v_len:
                raise self.error(f"{aw}.count", f"{count} elements need {need} bytes, bufferView {vi} has {v_len}")
            start = v_off + a_off
            if stride == elem:
                raw = np.frombuffer(buf, dtype=dtype, count=count * k, offset=start).reshape(count, k)
            else:
                b = np.frombuffer(buf, dtype=np.uint8, count=need - a_off, offset=start)
                rows = np.lib.stride_tricks.as_strided(b, shape=(count, elem), strides=(stride, 1))
                raw = np.ascontiguousarray(rows).view(dtype).reshape(count, k)
        if not as_float:
            return raw.astype(np.int64)
        out = raw.astype(np.float64)
        if normalized and dtype.kind in "iu":
            info = np.iinfo(dtype)
            out = out / info.max
            if dtype.kind == "i":
                out = np.maximum(out, -1.0)
        if not np.isfinite(out).all():
            bad = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
            raise self.error(aw, f"element {bad} is not finite (NaN or infinity), referenced from {where}")
        return out
