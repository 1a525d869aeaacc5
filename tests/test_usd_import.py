"""USD import: UsdSkel and point-cache bodies, BasisCurves grooms, units and up axis."""
import subprocess
import sys

import numpy as np
import pytest
from pxr import Usd, UsdGeom, Vt

import kdsm
from kdsm.errors import KdsmError
from kdsm.io.groom_bind import bind_groom
from kdsm.io.usd_import import read_usd_body, read_usd_curves, sample_cubic
from kdsm.io.usd_skel_write import write_curves, write_point_cache, write_usdskel

from assets import FRAMES, run_frames, small_mohawk


@pytest.fixture(scope="module")
def scene():
    return small_mohawk()


@pytest.mark.parametrize("mpu,up", [(1.0, "Y"), (0.01, "Z")])
def test_usdskel_round_trip_run_matches_native(scene, tmp_path, mpu, up):
    b, g = scene.body, scene.groom
    body = read_usd_body(write_usdskel(tmp_path / "m.usda", b, meters_per_unit=mpu, up_axis=up))
    assert np.abs(body.rest_vertices - b.rest_vertices).max() < 1e-6
    assert body.frame_count == FRAMES and body.skeleton.names == b.skeleton.names
    pts, off, widths = read_usd_curves(write_curves(tmp_path / "g.usda", g, meters_per_unit=mpu, up_axis=up))
    assert np.abs(pts - g.points).max() < 1e-6 and np.array_equal(off, g.strand_offsets)
    assert np.abs(widths - g.widths).max() < 1e-9
    groom = bind_groom("g.usda", body, pts, off, widths)
    native = run_frames(b, g, range(FRAMES), cell_size=scene.kdsm_cell_size)
    imported = run_frames(body, groom, range(FRAMES), cell_size=scene.kdsm_cell_size)
    assert np.abs(native - imported).max() <= 1e-5


def test_point_cache_is_read_frame_by_frame(scene, tmp_path):
    b = scene.body
    frames = np.stack([kdsm.skin_body(b, f) for f in range(FRAMES)])
    body = read_usd_body(write_point_cache(tmp_path / "pc.usda", b, frames, meters_per_unit=0.01, up_axis="Z"))
    assert body.skeleton is None and body.point_cache.shape == frames.shape
    assert np.abs(body.point_cache - frames).max() < 1e-6
    assert np.abs(kdsm.skin_body(body, 2) - frames[2]).max() < 1e-6


def test_point_cache_rigid_motion_carries_the_hair_rigidly(scene):
    """KDSM skinning by triangle frames: a rigidly moving point cache moves the hair rigidly."""
    import dataclasses

    from conftest import rigid

    b, g = scene.body, scene.groom
    moves = [rigid([0.3, 1, 0.2], a, [0.05 * a, 0.0, -0.1 * a]) for a in (0.0, 0.4, 1.0)]
    cache = np.stack([(b.rest_vertices @ m[:3, :3].T + m[:3, 3]).astype(np.float32) for m in moves])
    body = dataclasses.replace(b, skeleton=None, skin_weights=None, joint_world=None, point_cache=cache)
    hair = run_frames(body, g, range(3), cell_size=scene.kdsm_cell_size)
    for m, h in zip(moves, hair):
        want = g.points @ m[:3, :3].T + m[:3, 3]
        assert np.abs(h - want).max() <= 1e-5 * b.size() * 10


def test_kdsm_run_on_a_usd_point_cache(scene, tmp_path):
    b = scene.body
    frames = np.stack([kdsm.skin_body(b, f) for f in range(FRAMES)])
    write_point_cache(tmp_path / "pc.usdc", b, frames, meters_per_unit=0.01)
    (tmp_path / "s.toml").write_text('[body]\nfile = "pc.usdc"\n[groom.generate]\nstrands = 80\nparticles = 640\n'
                                     '[output]\npreview = false\n')
    r = subprocess.run([sys.executable, "-m", "kdsm", "run", tmp_path / "s.toml", "--out", tmp_path / "o"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import json

    stats = json.loads((tmp_path / "o" / "stats.json").read_text())
    assert len(stats["frames"]) == FRAMES
    for f in stats["frames"]:
        assert f["max_length_error"] <= 1e-5 and f["max_penetration"] <= 1e-4 * b.size()


def test_static_usd_mesh_needs_static(scene, tmp_path):
    path = write_point_cache(tmp_path / "still.usda", scene.body, np.zeros((0, 1, 3)))
    with pytest.raises(KdsmError, match="static"):
        read_usd_body(path)
    body = read_usd_body(path, static=True)
    assert body.frame_count == 1 and body.skin_weights.shape == (len(body.rest_vertices), 1)


def test_cubic_curves_are_sampled_to_polylines(tmp_path):
    ctrl = np.array([[0, 0, 0], [0, 1, 0], [1, 2, 0], [2, 2, 0], [3, 2, 0], [4, 3, 0], [4, 4, 0.0]])
    pts, counts = sample_cubic(ctrl, np.array([7]), "bezier", 4)
    assert counts.tolist() == [9]
    assert np.allclose(pts[[0, 4, 8]], ctrl[[0, 3, 6]])  # bezier passes through every third point
    pts, counts = sample_cubic(ctrl, np.array([7]), "catmullRom", 2)
    assert counts.tolist() == [9] and np.allclose(pts[::2], ctrl[1:6])  # through the inner points
    stage = Usd.Stage.CreateNew(str(tmp_path / "c.usda"))
    c = UsdGeom.BasisCurves.Define(stage, "/Hair")
    c.CreateTypeAttr(UsdGeom.Tokens.cubic)
    c.CreateBasisAttr(UsdGeom.Tokens.bspline)
    c.CreateCurveVertexCountsAttr(Vt.IntArray([7, 4]))
    line = np.array([[0, 0, 0], [0, 1, 0], [0, 2, 0], [0, 3, 0.0]])
    c.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.concatenate([ctrl, line]).astype(np.float32)))
    stage.GetRootLayer().Save()
    p, off, w = read_usd_curves(tmp_path / "c.usda", samples_per_segment=3)
    assert off.tolist() == [0, 13, 17] and w is None
    # No metersPerUnit authored: USD's fallback is centimetres.
    assert np.allclose(p[13:, 0], 0) and np.allclose(np.diff(p[13:, 1]), 0.01 / 3)
    assert np.allclose(p[[13, 16], 1], [0.01, 0.02])


# --- USD output completeness -----------------------------------------------------------------------
def _validation_errors(path):
    from pxr import UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(Usd.Stage.Open(str(path)))
    return [f"{e.GetName()}: {e.GetMessage()}" for e in errors
            if e.GetType() in (UsdValidation.ValidationErrorType.Error, UsdValidation.ValidationErrorType.Warn)]


def test_output_stage_has_primvars_velocities_extents_and_validates(scene, tmp_path):
    import dataclasses

    g = scene.groom
    p, s = g.particle_count, g.strand_count
    rng = np.random.default_rng(0)
    attrs = {"wetness": rng.random(p).astype(np.float32), "color": rng.random((p, 3)).astype(np.float32),
             "specular": rng.random(p).astype(np.float32), "clump": np.arange(s, dtype=np.float32)}
    groom = dataclasses.replace(g, attributes=attrs)
    kdsm.run("m", scene.body, groom, tmp_path / "run", kdsm.RunOptions(frames=[0, 1, 2], preview=False),
             kdsm_cell_size=scene.kdsm_cell_size)
    path = tmp_path / "run" / "scene.usdc"
    stage = Usd.Stage.Open(str(path))
    hair = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Hair"))
    api = UsdGeom.PrimvarsAPI(hair)
    for name in ("wetness", "specular", "displayColor"):
        pv = api.GetPrimvar(name)
        assert pv and pv.GetInterpolation() == UsdGeom.Tokens.vertex, name
    assert np.allclose(np.array(api.GetPrimvar("displayColor").Get()), attrs["color"])
    assert np.allclose(np.array(api.GetPrimvar("wetness").Get()), attrs["wetness"])
    assert api.GetPrimvar("clump").GetInterpolation() == UsdGeom.Tokens.uniform
    for prim in ("/World/Hair", "/World/Body", "/World/Kdsm"):
        pb = UsdGeom.PointBased(stage.GetPrimAtPath(prim))
        x = [np.array(pb.GetPointsAttr().Get(t), np.float64) for t in (0, 1, 2)]
        v = [np.array(pb.GetVelocitiesAttr().Get(t), np.float64) for t in (0, 1, 2)]
        assert pb.GetVelocitiesAttr().GetTimeSamples() == [0.0, 1.0, 2.0]
        assert np.allclose(v[1], (x[1] - x[0]) * 24.0, atol=1e-3) and np.allclose(v[2], (x[2] - x[1]) * 24.0, atol=1e-3)
        assert np.allclose(v[0], v[1])
        for t in (0, 1, 2):
            lo, hi = np.array(pb.GetExtentAttr().Get(t))
            assert (x[t] >= lo - 1e-6).all() and (x[t] <= hi + 1e-6).all()
    assert _validation_errors(path) == []


def test_usdskel_asset_validates(scene, tmp_path):
    assert _validation_errors(write_usdskel(tmp_path / "m.usda", scene.body)) == []


def test_groom_primvars_travel_from_the_input_curves_to_the_output(scene, tmp_path):
    from pxr import Sdf

    from kdsm.io.gltf_write import write_gltf

    g = scene.groom
    path = write_curves(tmp_path / "g.usda", g)
    stage = Usd.Stage.Open(str(path))
    api = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/Groom"))
    wet = np.linspace(0, 1, g.particle_count).astype(np.float32)
    col = np.tile(np.float32([0.2, 0.1, 0.05]), (g.particle_count, 1))
    api.CreatePrimvar("wetness", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.vertex).Set(Vt.FloatArray.FromNumpy(wet))
    api.CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.vertex).Set(
        Vt.Vec3fArray.FromNumpy(col))
    stage.GetRootLayer().Save()
    write_gltf(tmp_path / "b.glb", scene.body)
    (tmp_path / "s.toml").write_text('[body]\nfile = "b.glb"\n[groom]\nfile = "g.usda"\n[output]\npreview = false\n')
    r = subprocess.run([sys.executable, "-m", "kdsm", "run", tmp_path / "s.toml", "--out", tmp_path / "o", "--frames",
                        "0:2"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    result = Usd.Stage.Open(str(tmp_path / "o" / "scene.usdc"))
    out = UsdGeom.PrimvarsAPI(result.GetPrimAtPath("/World/Hair"))
    assert np.allclose(np.array(out.GetPrimvar("wetness").Get()), wet)
    assert np.allclose(np.array(out.GetPrimvar("displayColor").Get()), col)
