"""Wetness keyed per body region ([styles.wetness] source = "regions") on the Khronos
RiggedFigure (tests/data/RiggedFigure, CC BY 4.0): every particle takes its root's region's
keyed wetness at the frame's time, strands in no region the default; bad regions, keys and
values are one line and exit 2 with nothing written."""
from __future__ import annotations

import numpy as np
import pytest

from kdsm.cli import main
from test_scene_sections import FUR as FIGURE_FUR, _write

FUR = FIGURE_FUR + '''
[styles.makers.dry]
maker = "dry"
knot = 0.0
[styles.makers.clumped]
maker = "clump"
knot = 1.0
count = 10
[output]
preview = false
'''
# Time s -> wetness. Every "joint_L" joint is an arm's or a leg's, listed before it: a joint
# matching two keys takes the first listed, so "joint_L" wets nothing.
KEYS = {"arm": [[0.0, 1.0], [0.25, 0.5]], "leg": [[0.0, 0.0], [0.5, 1.0]], "joint_L": [[0.0, 0.75]]}
DEFAULT = 0.125


def _toml_keys(keys: dict) -> str:
    return "{ " + ", ".join(f'"{k}" = {v}' for k, v in keys.items()) + " }"


def _interp(keys, t: float) -> float:
    """The keyed wetness at `t` s: linear between keys, held outside them (written apart
    from the engine)."""
    ts = [k[0] for k in keys]
    vs = [k[1] for k in keys]
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    i = max(j for j in range(len(ts)) if ts[j] <= t)
    return vs[i] + (t - ts[i]) / (ts[i + 1] - ts[i]) * (vs[i + 1] - vs[i])


def test_each_strand_takes_its_roots_regions_keyed_wetness(tmp_path):
    from pxr import Usd

    from kdsm.inputs import load_inputs
    from kdsm.scene import load_scene_file

    f = _write(tmp_path, "regions", FUR + f'''
[styles.wetness]
source = "regions"
regions = {_toml_keys(KEYS)}
default = {DEFAULT}
''')
    out = tmp_path / "out"
    frames = 8
    assert main(["run", str(f), "--out", str(out), "--frames", f"0:{frames}"]) == 0
    spec = load_inputs(load_scene_file(f))
    body, groom = spec.body, spec.groom
    # Each strand's region, independently: its root's dominant joint by the skin weights of
    # the root triangle, and the first key its name contains.
    tri = body.triangles[groom.root_triangle.astype(int)]
    w = (groom.root_bary[:, :, None] * body.skin_weights[tri]).sum(axis=1)
    joint = [body.skeleton.names[j] for j in w.argmax(axis=1)]
    region = [next((k for k in KEYS if k in n), None) for n in joint]
    assert set(region) == {"arm", "leg", None}, "both regions and the default are tested"
    assert any("joint_L" in n for n in joint), "the shadowed key matches joints"
    owner = np.repeat(np.arange(groom.strand_count), np.diff(groom.strand_offsets.astype(int)))
    fps = body.fps
    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    wet_attr = stage.GetPrimAtPath("/World/Hair").GetAttribute("primvars:wetness")
    for fr in range(frames):
        t = fr / float(fps)
        want_strand = np.array([DEFAULT if r is None else _interp(KEYS[r], t) for r in region], np.float32)
        got = np.asarray(wet_attr.Get(float(fr)))
        np.testing.assert_array_equal(got, want_strand[owner], err_msg=f"frame {fr}")
    # The keys moved: the arm dried from 1 to 0.5, the legs wetted from 0.
    assert _interp(KEYS["arm"], (frames - 1) / fps) == 0.5 and _interp(KEYS["leg"], (frames - 1) / fps) > 0.2


@pytest.mark.parametrize("wetness, message", [
    ('regions = { "tail" = [[0.0, 1.0]] }', "styles.wetness.regions.tail: no joint name contains any of ['tail']"),
    ('regions = { "leg" = [[0.5, 0.0], [0.5, 1.0]] }',
     "styles.wetness.regions.leg: expected increasing times in seconds, found [0.5, 0.5]"),
    ('regions = { "leg" = [[1.0, 0.0], [0.5, 1.0]] }',
     "styles.wetness.regions.leg: expected increasing times in seconds, found [1.0, 0.5]"),
    ('regions = { "arm" = [[0.0, 0.0], [1.0, 1.5]] }',
     "styles.wetness.regions.arm: expected wetness values in [0, 1], found [0.0, 1.5]"),
    ('regions = { "arm" = [[0.0, -0.1]] }', "styles.wetness.regions.arm: expected wetness values in [0, 1]"),
    ('regions = { "arm" = 0.5 }', "styles.wetness.regions.arm: expected a list of [time s, wetness] pairs"),
    ('regions = { "arm" = [[0.0, 0.5]] }\ndefault = 2.0', "styles.wetness.default: expected a number in [0, 1]"),
    ('regions = {}', "styles.wetness.regions: expected at least one region, found none"),
    ('default = 0.5', "styles.wetness.regions: required field is missing"),
    ('regions = { "arm" = [[0.0, 0.5]] }\ntimes = [0.0]', "styles.wetness.times: not a field of source 'regions'"),
])
def test_bad_regions_give_one_line_and_exit_2(tmp_path, capsys, wetness, message):
    f = _write(tmp_path, "bad", FUR + f'[styles.wetness]\nsource = "regions"\n{wetness}\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and str(f) in err, (message, err)
    assert len(err.splitlines()) == 1, err
    assert not out.exists(), "nothing is written"
