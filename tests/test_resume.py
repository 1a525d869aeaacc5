"""Checkpoint and resume of time-dependent runs: a run killed with SIGKILL after frame k and
rerun with the same command ends with the stage and stats.json (timings aside) of an
uninterrupted run, value by value, for dynamic hair, coupled and hairless water runs; the
engine handles' state round-trips bit for bit; a coupled run writes per-frame value clips
with a wetness primvar; a changed setting is refused as a different run without overwrite."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from kdsm import checkpoint
from kdsm.errors import KdsmError

HERE = Path(__file__).resolve().parent
FRAMES = {"coupled": 3, "dynamic": 5, "whale": 4}  # the tiny coupled scene has 3


def tiny_coupled(drag_k: float | None = None):
    """bear-water at its smallest, with a clumped sagged style (fast) and strands simulated."""
    sys.path.insert(0, str(HERE))
    from test_coupling import tiny_bear_water

    scene = tiny_bear_water()
    if drag_k is not None:
        scene.coupling.drag_k = drag_k
    return scene


def dynamic_spec():
    """mohawk-dynamic, small: the dynamic KDSM (with its preroll) and simulated strands."""
    from kdsm import scenes

    return scenes.build("mohawk-dynamic", scale=0.05)


def dynamic_options():
    from kdsm import pipeline

    return pipeline.RunOptions(frames=list(range(FRAMES["dynamic"])), preview=False)


def drive(kind: str, out: str) -> None:
    """One run of `kind` into `out`: what a user's command does (and what the killed
    subprocess runs)."""
    if kind == "coupled":
        from kdsm import coupling

        coupling.run_coupled(tiny_coupled(), out, previews=2, width=64, height=48)
    elif kind == "dynamic":
        from kdsm import pipeline, scenes

        spec = dynamic_spec()
        pipeline.run(spec.name, spec.body, spec.groom, out, dynamic_options(), kdsm_cell_size=spec.kdsm_cell_size)
    elif kind == "whale":
        from kdsm import scenes, water

        s = scenes.build_water("whale-breach", 0.4, drag="on")
        water.run_water(s, out, frames=FRAMES[kind], **scenes.water_run_options(s))
    else:
        raise ValueError(kind)


def run_subprocess(kind: str, out: Path, kill_at: str | None = None) -> int:
    env = dict(os.environ)
    env.pop(checkpoint.KILL_ENV, None)
    if kill_at is not None:
        env[checkpoint.KILL_ENV] = kill_at
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import test_resume; test_resume.drive({kind!r}, {str(out)!r})"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True).returncode


def untimed(obj):
    """`obj` (stats) without its timings: keys `time_s` and `*_s` (seconds)."""
    if isinstance(obj, dict):
        return {k: untimed(v) for k, v in obj.items() if not (k == "time_s" or k.endswith("_s"))}
    if isinstance(obj, list):
        return [untimed(v) for v in obj]
    return obj


def stage_values(path: Path) -> dict:
    """Every authored attribute value of the stage at `path`, at every time sample (and the
    default), as numpy arrays: {(prim, attribute, time): array}."""
    stage = Usd.Stage.Open(str(path))
    out = {}
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            for t in [Usd.TimeCode.Default()] + [Usd.TimeCode(s) for s in attr.GetTimeSamples()]:
                v = attr.Get(t)
                if v is not None:
                    out[(str(prim.GetPath()), attr.GetName(), t.GetValue() if not t.IsDefault() else None)] = \
                        np.asarray(v) if hasattr(v, "__len__") and not isinstance(v, str) else v
    return out


def assert_same_run(a: Path, b: Path) -> None:
    sa, sb = stage_values(a / "scene.usdc"), stage_values(b / "scene.usdc")
    assert sa.keys() == sb.keys()
    different = [k for k in sa if not np.array_equal(sa[k], sb[k])]
    assert not different, different[:5]
    assert untimed(json.loads((a / "stats.json").read_text())) == untimed(json.loads((b / "stats.json").read_text()))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The uninterrupted run directory of each kind, made on first use."""
    done = {}

    def get(kind: str) -> Path:
        if kind not in done:
            out = tmp_path_factory.mktemp(f"{kind}-whole") / "run"
            drive(kind, str(out))
            done[kind] = out
        return done[kind]

    return get


@pytest.mark.parametrize("kind, kill_at", [("coupled", "1"), ("dynamic", "2:before"), ("whale", "1")])
def test_a_run_killed_after_frame_k_resumes_to_the_uninterrupted_result(kind, kill_at, tmp_path, uninterrupted):
    out = tmp_path / "run"
    assert run_subprocess(kind, out, kill_at) == -9
    k = int(kill_at.split(":")[0])
    # Killed after frame k's files: k's stats exist, the next frame's do not, no stats.json.
    assert (out / "frames" / f"{k:04d}.json").exists() and not (out / "frames" / f"{k + 1:04d}.json").exists()
    assert not (out / "stats.json").exists()
    ck = checkpoint.load(out)
    assert ck.frame == (k - 1 if kill_at.endswith(":before") else k)
    # The stage of the frames done so far opens while the run goes on.
    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    clips = Usd.ClipsAPI(stage.GetPrimAtPath("/World")).GetClips()["frames"]
    assert [p.path for p in clips["assetPaths"]] == [f"./frames/{f:04d}.usdc" for f in range(k + 1)]
    moving = "/World/Hair" if kind == "dynamic" else "/World/Water"
    assert len(stage.GetPrimAtPath(moving).GetAttribute("points").Get(k)) > 0
    del stage
    # A kill in the middle of an atomic write leaves its temporary file; the rerun removes it.
    stale = out / "frames" / f".{k + 1:04d}.usdc.4242.tmp.usdc"
    stale.write_bytes(b"cut short")
    assert run_subprocess(kind, out) == 0
    assert checkpoint.load(out).frame == FRAMES[kind] - 1
    assert not [p.name for d in (out, out / "frames") for p in d.glob(".*tmp*")]
    assert_same_run(uninterrupted(kind), out)


def test_a_coupled_run_writes_value_clips_with_a_wetness_primvar(uninterrupted):
    out = uninterrupted("coupled")
    n = FRAMES["coupled"]
    assert not (out / "hair.usdc").exists() and not (out / "water.usdc").exists()
    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    clips = Usd.ClipsAPI(stage.GetPrimAtPath("/World")).GetClips()["frames"]
    assert [p.path for p in clips["assetPaths"]] == [f"./frames/{f:04d}.usdc" for f in range(n)]
    stats = json.loads((out / "stats.json").read_text())
    api = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/Hair"))
    wet = api.GetPrimvar("wetness")
    assert wet.GetInterpolation() == UsdGeom.Tokens.vertex
    for f, fs in enumerate(stats["frames"]):
        w = np.asarray(wet.Get(f))
        assert w.shape == (stats["counts"]["particles"],)
        assert int((w > 0.05).sum()) == fs["wet_particles"]
        assert len(stage.GetPrimAtPath("/World/Water").GetAttribute("faceVertexIndices").Get(f)) > 0
    # The groom's own primvars do not change: written once, in the rest layer, not per frame.
    layer = Usd.Stage.Open(str(out / "frames" / "0001.usdc"))
    frame = layer.GetPrimAtPath("/World/Hair")
    assert frame.GetAttribute("primvars:wetness").IsValid()
    assert not frame.GetAttribute("primvars:strand_length").IsValid()
    assert api.GetPrimvar("strand_length").Get() is not None
    assert sorted(p.name for p in out.glob("preview_*.png")) == ["preview_0000.png", f"preview_{n - 1:04d}.png"]


def test_a_changed_setting_is_refused_as_another_run(uninterrupted, tmp_path):
    from kdsm import coupling, scenes, water

    with pytest.raises(KdsmError, match="holds a different run"):
        coupling.run_coupled(tiny_coupled(drag_k=10.0), uninterrupted("coupled"), previews=2, width=64, height=48)
    s = scenes.build_water("whale-breach", 0.4, drag=5.0)
    with pytest.raises(KdsmError, match="holds a different run"):
        water.run_water(s, uninterrupted("whale"), frames=FRAMES["whale"], **scenes.water_run_options(s))
    # With overwrite the other run replaces it (one frame: cheap).
    out = tmp_path / "w"
    water.run_water(s, out, frames=1, **scenes.water_run_options(s))
    off = scenes.build_water("whale-breach", 0.4, drag="off")
    with pytest.raises(KdsmError, match="holds a different run"):
        water.run_water(off, out, frames=1, **scenes.water_run_options(off))
    stats = water.run_water(off, out, frames=1, overwrite=True, **scenes.water_run_options(off))
    assert stats["drag"] is None and json.loads((out / "run.json").read_text())["extra_stats"]["drag"] is None
    # A longer rerun of the same water run continues it, to the longer run's result.
    longer = water.run_water(off, out, frames=2, **scenes.water_run_options(off))
    assert checkpoint.load(out).frame == 1 and len(longer["frames"]) == 2
    whole = water.run_water(off, tmp_path / "w2", frames=2, **scenes.water_run_options(off))
    assert untimed(longer) == untimed(whole)


def test_a_changed_dynamics_setting_is_refused(uninterrupted):
    from kdsm import pipeline

    spec = dynamic_spec()
    spec.body.extras["dynamics"]["mesh"]["density"] = 250.0
    with pytest.raises(KdsmError, match="holds a different run"):
        pipeline.run(spec.name, spec.body, spec.groom, uninterrupted("dynamic"), dynamic_options(),
                     kdsm_cell_size=spec.kdsm_cell_size)


def _equal_states(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in a)


def test_engine_state_round_trips_bit_for_bit():
    """A handle given another's state() continues exactly like it, for the water, the
    dynamic KDSM and the hair; a state of another size is refused with its field named."""
    from kdsm import dynamics, scenes, water
    from kdsm.scenes import dam_break

    s = dam_break.build(cells_per_a=4)
    a, b = water.make_sim(s), water.make_sim(s)
    for _ in range(3):
        a.advance(1 / 60)
    b.set_state(a.state())
    for _ in range(3):
        a.advance(1 / 60)
        b.advance(1 / 60)
    assert _equal_states(a.state(), b.state()) and a.state()["steps"] >= 6

    spec = scenes.build("carpet-adaptive", scale=0.02)
    cfg = dynamics.config(spec.body.extras)
    kdsm, _ = spec.build_kdsm(spec.body, spec.groom, cell_size=spec.kdsm_cell_size)
    dt = 1.0 / spec.body.fps
    ha, hb = dynamics.DynamicHair(spec.groom, cfg, spec.groom.points), dynamics.DynamicHair(spec.groom, cfg,
                                                                                             spec.groom.points)
    from kdsm.kinematic import skin_body

    def targets(f):  # the rest groom carried by the body's motion: any smooth target will do
        return (spec.groom.points + (skin_body(spec.body, f) - spec.body.rest_vertices).mean(axis=0)).astype(np.float32)

    body_t = np.zeros((0, 3), np.uint32)
    body_v = np.zeros((0, 3), np.float32)
    for f in range(1, 4):
        ha.step(f, targets(f), dt, body_v, body_t, 0.0)
    hb.sim.set_state(ha.sim.state())
    for f in range(4, 7):
        pa, _ = ha.step(f, targets(f), dt, body_v, body_t, 0.0)
        pb, _ = hb.step(f, targets(f), dt, body_v, body_t, 0.0)
        assert np.array_equal(pa, pb)
    assert _equal_states(ha.sim.state(), hb.sim.state())
    assert (ha.sim.state()["mode"] > 0).any()  # some strands were active: their clocks went through

    mesh_cfg = dynamics.MESH_DEFAULTS
    ma = dynamics.DynamicKdsm(kdsm, mesh_cfg, kdsm.vertices, dt)
    mb = dynamics.DynamicKdsm(kdsm, mesh_cfg, kdsm.vertices, dt)
    moved = lambda f: (kdsm.vertices + np.float32(0.01 * f)).astype(np.float32)  # noqa: E731
    for f in range(1, 3):
        ma.step(moved(f), dt)
    mb.mesh.set_state(ma.mesh.state())
    for f in range(3, 5):
        xa, _ = ma.step(moved(f), dt)
        xb, _ = mb.step(moved(f), dt)
        assert np.array_equal(xa, xb)
    assert _equal_states(ma.mesh.state(), mb.mesh.state())

    bad = a.state()
    bad["phi"] = bad["phi"][:-1]
    with pytest.raises(ValueError, match="phi: expected"):
        b.set_state(bad)
    bad = ma.mesh.state()
    del bad["kdsm"]
    with pytest.raises(ValueError, match="missing entry \"kdsm\""):
        mb.mesh.set_state(bad)


def test_a_blendshape_run_writes_its_wetness_as_a_per_point_primvar(mohawk, tmp_path):
    import dataclasses

    from kdsm import pipeline

    cfg = {"makers": {"dry": {"maker": "dry", "knot": 0.0},
                      "clumped": {"maker": "clump", "knot": 1.0, "spacing": 0.03}},
           "wetness": {"times": [0.0, 0.1], "values": [0.0, 1.0]}, "speed": {"default": 30.0}}
    body = dataclasses.replace(mohawk.body, extras={**mohawk.body.extras, "styles": cfg})
    stats = pipeline.run("mohawk-wet", body, mohawk.groom, tmp_path / "run",
                         pipeline.RunOptions(frames=[0, 3], preview=False, workers=1),
                         kdsm_cell_size=mohawk.kdsm_cell_size)
    stage = Usd.Stage.Open(str(tmp_path / "run" / "scene.usdc"))
    wet = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/Hair")).GetPrimvar("wetness")
    assert wet.GetInterpolation() == UsdGeom.Tokens.vertex
    for f, fs in zip((0, 3), stats["frames"]):
        w = np.asarray(wet.Get(f))
        assert w.shape == (mohawk.groom.particle_count,)
        assert float(w.mean()) == fs["wetness"]["mean"] and float(w.max()) == fs["wetness"]["max"]
    assert stats["frames"][0]["wetness"]["max"] == 0.0 < stats["frames"][1]["wetness"]["mean"]
