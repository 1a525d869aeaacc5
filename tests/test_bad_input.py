"""The bad-input catalogue: every bad file gives one clear line and exit code 2 with no output,
or a documented repair with a warning in the log and a finite result."""
import dataclasses
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from kdsm.io.gltf_write import write_gltf
from kdsm.io.usd_skel_write import write_curves

from assets import small_mohawk

SPEC = small_mohawk(scale=0.03, frames=2)
FUR = "[groom.generate]\nstrands = 60\nparticles = 480\n"


def kdsm_run(tmp_path, toml: str):
    f = tmp_path / "shot.toml"
    f.write_text(toml + "\n[output]\ndir = \"out\"\npreview = false\n")
    return subprocess.run([sys.executable, "-m", "kdsm", "run", f], capture_output=True, text=True, timeout=300)


def assert_fails(tmp_path, toml, message):
    r = kdsm_run(tmp_path, toml)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    return lines[0]


def assert_repaired(tmp_path, toml, warning):
    r = kdsm_run(tmp_path, toml)
    assert r.returncode == 0, r.stderr
    assert warning in r.stderr and "Traceback" not in r.stderr
    stage = Usd.Stage.Open(str(tmp_path / "out" / "scene.usdc"))
    hair = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Hair")).GetPointsAttr()
    for t in hair.GetTimeSamples():
        assert np.isfinite(np.array(hair.Get(t))).all()
    stats = json.loads((tmp_path / "out" / "stats.json").read_text())
    assert all(f["max_length_error"] <= 1e-4 for f in stats["frames"])
    return r.stderr


def glb(tmp_path, body=None, name="body.glb", **kw):
    return write_gltf(tmp_path / name, body or SPEC.body, **kw)


def body_with(vertices=None, triangles=None):
    b = SPEC.body
    return dataclasses.replace(b, rest_vertices=b.rest_vertices if vertices is None else vertices.astype(np.float32),
                               triangles=b.triangles if triangles is None else triangles.astype(np.uint32))


def curves(tmp_path, points, offsets, name="groom.usda"):
    points = np.asarray(points, np.float32)
    g = SimpleNamespace(points=points, strand_offsets=np.asarray(offsets), widths=np.full(len(points), 1e-4))
    return write_curves(tmp_path / name, g)


# --- containers -------------------------------------------------------------------------------
def test_truncated_glb(tmp_path):
    p = glb(tmp_path)
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    assert_fails(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "body.glb: truncated .glb")


def test_empty_glb(tmp_path):
    (tmp_path / "body.glb").write_bytes(b"")
    assert_fails(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "expected a 12-byte header, found 0 bytes")


def test_wrong_magic_glb(tmp_path):
    p = glb(tmp_path)
    p.write_bytes(b"GLTF" + p.read_bytes()[4:])
    assert_fails(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "not a binary glTF: expected magic b'glTF'")


def test_malformed_json_gltf(tmp_path):
    (tmp_path / "body.gltf").write_text('{"asset": {"version": "2.0"}, "nodes": [')
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "body.gltf: malformed JSON")


def test_accessor_past_its_buffer_view(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    doc["accessors"][0]["count"] *= 2
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "body.gltf: accessors[0].count:")


def test_skin_joint_that_does_not_exist(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    doc["skins"][0]["joints"][1] = 17
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}',
                 "body.gltf: skins[0].joints[1]: node 17 does not exist")


def test_node_hierarchy_cycle(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    doc["nodes"][2].setdefault("children", []).append(0)
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "the node hierarchy has a cycle")


# --- static bodies and animations ---------------------------------------------------------------
def test_gltf_without_skin_or_animation(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    del doc["animations"], doc["skins"], doc["nodes"][-1]["skin"]
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    attrs.pop("JOINTS_0"), attrs.pop("WEIGHTS_0")
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "no skin and no animation: the body is static")
    r = kdsm_run(tmp_path, f'[body]\nfile = "body.gltf"\nstatic = true\n{FUR}')
    assert r.returncode == 0, r.stderr
    assert len(json.loads((tmp_path / "out" / "stats.json").read_text())["frames"]) == 1


def test_animation_name_that_does_not_exist(tmp_path):
    glb(tmp_path, animation_name="nod")
    line = assert_fails(tmp_path, f'[body]\nfile = "body.glb"\nanimation = "walk"\n{FUR}',
                        "animation 'walk' does not exist")
    assert "'nod'" in line


def test_obj_body_is_static_unless_asked(tmp_path):
    b = SPEC.body
    lines = [f"v {x} {y} {z}" for x, y, z in b.rest_vertices] + [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in b.triangles]
    (tmp_path / "body.obj").write_text("\n".join(lines) + "\n")
    assert_fails(tmp_path, f'[body]\nfile = "body.obj"\n{FUR}', "body.obj: a .obj file has no animation")
    r = kdsm_run(tmp_path, f'[body]\nfile = "body.obj"\nstatic = true\n{FUR}')
    assert r.returncode == 0, r.stderr


# --- body geometry ---------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_coordinates(tmp_path, value):
    v = SPEC.body.rest_vertices.copy()
    v[5, 1] = value
    glb(tmp_path, body_with(vertices=v))
    assert_fails(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "element 5 is not finite")


def test_zero_area_triangles_are_dropped_with_a_warning(tmp_path):
    t = SPEC.body.triangles
    extra = np.array([[t[0, 0], t[0, 1], t[0, 1]], [t[1, 0], t[1, 0], t[1, 0]]])
    glb(tmp_path, body_with(triangles=np.concatenate([t, extra])))
    assert_repaired(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "degenerate and")


def test_open_body_runs_with_a_warning(tmp_path):
    glb(tmp_path, body_with(triangles=SPEC.body.triangles[40:]))
    assert_repaired(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "not a closed, consistently oriented manifold")


def test_non_manifold_body_runs_with_a_warning(tmp_path):
    t = SPEC.body.triangles
    glb(tmp_path, body_with(triangles=np.concatenate([t, t[:3]])))
    assert_repaired(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "non-manifold")


def test_coordinates_of_a_million_far_from_the_origin(tmp_path):
    glb(tmp_path, body_with(vertices=SPEC.body.rest_vertices + np.float32(1e6)))
    assert_fails(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}', "move the character near the origin")


def test_a_body_a_million_units_across_runs(tmp_path):
    glb(tmp_path, scale=1e6 / 0.4)
    r = kdsm_run(tmp_path, f'[body]\nfile = "body.glb"\n{FUR}')
    assert r.returncode == 0, r.stderr
    stats = json.loads((tmp_path / "out" / "stats.json").read_text())
    assert all(np.isfinite(f["max_length_error"]) and f["max_length_error"] <= 1e-4 for f in stats["frames"])


# --- grooms ------------------------------------------------------------------------------------------
def test_groom_roots_far_from_the_body(tmp_path):
    glb(tmp_path)
    g = SPEC.groom
    curves(tmp_path, g.points + np.float32([0, 1.0, 0]), g.strand_offsets)
    assert_fails(tmp_path, '[body]\nfile = "body.glb"\n[groom]\nfile = "groom.usda"\n',
                 f"{g.strand_count} of {g.strand_count} strand roots are farther than")


def test_empty_groom(tmp_path):
    glb(tmp_path)
    stage = Usd.Stage.CreateNew(str(tmp_path / "groom.usda"))
    UsdGeom.Xform.Define(stage, "/Nothing")
    stage.GetRootLayer().Save()
    assert_fails(tmp_path, '[body]\nfile = "body.glb"\n[groom]\nfile = "groom.usda"\n', "the groom is empty")
    curves(tmp_path, np.zeros((0, 3)), [0], name="none.usda")
    assert_fails(tmp_path, '[body]\nfile = "body.glb"\n[groom]\nfile = "none.usda"\n', "the groom is empty")


def test_strands_of_one_point_are_dropped_with_a_warning(tmp_path):
    glb(tmp_path)
    g = SPEC.groom
    roots = g.points[g.strand_offsets[:-1]][:5]
    pts = np.concatenate([g.points, roots])
    off = np.concatenate([g.strand_offsets, g.strand_offsets[-1] + np.arange(1, 6)])
    curves(tmp_path, pts, off)
    assert_repaired(tmp_path, '[body]\nfile = "body.glb"\n[groom]\nfile = "groom.usda"\n',
                          "dropped 5 strands of fewer than two distinct points")
    assert json.loads((tmp_path / "out" / "stats.json").read_text())["counts"]["strands"] == g.strand_count


def test_zero_length_segments_are_dropped_with_a_warning(tmp_path):
    glb(tmp_path)
    g = SPEC.groom
    dup = g.strand_offsets[:-1].astype(np.int64) + 1  # repeat the second point of every strand
    pts = np.insert(g.points, dup, g.points[dup], axis=0)
    off = g.strand_offsets.astype(np.int64) + np.arange(len(g.strand_offsets))
    curves(tmp_path, pts, off)
    assert_repaired(tmp_path, '[body]\nfile = "body.glb"\n[groom]\nfile = "groom.usda"\n',
                    f"dropped {g.strand_count} repeated points (zero-length segments)")
    assert json.loads((tmp_path / "out" / "stats.json").read_text())["counts"]["particles"] == g.particle_count


# --- scene files --------------------------------------------------------------------------------------
BAD_SCENES = {
    "missing_body_file": ('[body]\nfile = "nope.glb"\n' + FUR, "body.file: expected an existing file"),
    "builtin_and_body": ('[scene]\nbuiltin = "mohawk"\n[body]\nfile = "body.glb"\n' + FUR,
                         "scene.builtin: give either a built-in scene or a [body]"),
    "no_groom": ('[body]\nfile = "body.glb"\n', "groom: a [groom] with a file or a [groom.generate]"),
    "groom_both": ('[body]\nfile = "body.glb"\n[groom]\nfile = "body.glb"\n' + FUR,
                   "groom: expected exactly one of groom.file or [groom.generate], found both"),
    "strands_type": ('[body]\nfile = "body.glb"\n[groom.generate]\nstrands = "many"\n',
                     "groom.generate.strands: expected an integer, found 'many'"),
    "comb_length": ('[body]\nfile = "body.glb"\n[groom.generate]\nstrands = 5\ncomb = [0, 1]\n',
                    "groom.generate.comb: expected an array of 3 numbers"),
    "few_particles": ('[body]\nfile = "body.glb"\n[groom.generate]\nstrands = 5\nparticles = 6\n',
                      "groom.generate.particles: expected at least 2 per strand"),
    "unknown_body_field": ('[body]\nfile = "body.glb"\nrig = 1\n' + FUR, "body.rig: unknown field"),
    "bad_fps": ('[body]\nfile = "body.glb"\nfps = 0\n' + FUR, "body.fps: expected a positive number"),
    "groom_without_body": ('[scene]\nbuiltin = "mohawk"\n' + FUR, "groom: a [groom] needs a [body]"),
    "groom_not_usd": ('[body]\nfile = "body.glb"\n[groom]\nfile = "body.glb"\n', "groom.file: expected a USD file"),
    "tet_and_cell": ('[body]\nfile = "body.glb"\n' + FUR + '[kdsm]\ncell_size = 0.1\ntet_mesh = "body.glb"\n',
                     "kdsm.cell_size: give either kdsm.cell_size or kdsm.tet_mesh"),
    "tet_mesh_without_tets": ('[body]\nfile = "body.glb"\n' + FUR + '[kdsm]\ntet_mesh = "surface.obj"\n',
                              "surface.obj: expected tetra cells, found triangle"),
    "tiny_cell": ('[body]\nfile = "body.glb"\n' + FUR + '[kdsm]\ncell_size = 1e-6\n',
                  "kdsm.cell_size: 1e-06 m makes about"),
    "time_range": ('[body]\nfile = "body.glb"\ntime_start = 2.0\ntime_end = 1.0\n' + FUR,
                   "body.time_end: 1.0 is before body.time_start 2.0"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_bad_scene_fields(tmp_path, case):
    glb(tmp_path)
    (tmp_path / "surface.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    text, message = BAD_SCENES[case]
    line = assert_fails(tmp_path, text, message)
    assert str(tmp_path / "shot.toml") in line or "surface.obj" in line


def test_buffer_uri_naming_a_device_or_a_huge_length(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    doc["buffers"][0]["uri"] = "/dev/zero"
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "buffers[0].uri: buffer file not found: /dev/zero")
    (tmp_path / "small.bin").write_bytes(b"\0" * 64)
    doc["buffers"][0].update(uri="small.bin", byteLength=10 ** 15)
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}', "buffers[0].byteLength: 1000000000000000 bytes, but")


@pytest.mark.parametrize("what", ["body", "groom"])
def test_corrupt_usd_file(tmp_path, what):
    glb(tmp_path)
    (tmp_path / "bad.usdc").write_bytes(b"PXR-USDC" + b"\xff" * 40)
    toml = ('[body]\nfile = "bad.usdc"\n' + FUR) if what == "body" else \
        '[body]\nfile = "body.glb"\n[groom]\nfile = "bad.usdc"\n'
    assert_fails(tmp_path, toml, "bad.usdc: cannot open the USD stage")


def test_required_compression_extension(tmp_path):
    p = glb(tmp_path, name="body.gltf")
    doc = json.loads(p.read_text())
    doc["extensionsRequired"] = ["KHR_materials_unlit", "KHR_draco_mesh_compression"]
    p.write_text(json.dumps(doc))
    assert_fails(tmp_path, f'[body]\nfile = "body.gltf"\n{FUR}',
                 "body.gltf: extensionsRequired[1]: 'KHR_draco_mesh_compression' is not supported")
