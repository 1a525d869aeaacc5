"""[[water.sources]]: a pour into a closed tank from a scene file of water alone. What it
emits (the volume budget's `sources`) is at least rate × its open time plus the nozzle's own
water, the budget's causes explain every frame's change and the volume correction keeps the
poured water, nothing is emitted outside its window, a resumed run continues it exactly, and
bad fields of [[water.sources]], [[water.solids]] and water alone give one line and exit 2."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from kdsm.cli import main

# A closed tank 0.5 x 0.6 x 0.5 m (10 x 12 x 10 cells of 0.05 m), 0.15 m of water; a nozzle
# of radius 0.1 m at 0.45 m pours 0.05 m³/s straight down from 0.1 s to 0.4 s; 0.5 s at 24 fps,
# the volume correction on (the default).
TANK = '''
[water]
box = [[0.0, 0.0, 0.0], [0.5, 0.6, 0.5]]
cell_size = 0.05
fill = 0.15
walls = ["closed", "closed", "closed", "closed", "closed", "closed"]
duration = 0.5
'''
POUR = '''
[[water.sources]]
position = [0.25, 0.45, 0.25]
radius = 0.1
velocity = [0.0, -1.0, 0.0]
rate = 0.05
start = 0.1
end = 0.4
'''
RATE, START, END, FPS, H = 0.05, 0.1, 0.4, 24.0, 0.05


def _nozzle_volume() -> float:
    """The water the nozzle holds, m³: its region (within 0.1 m of the vertical axis through
    (0.25, 0.45, 0.25) and a cell of its plane, and the half ball of 0.1 m on its upper face)
    on the grid, by numpy."""
    import numpy as np

    i = (np.arange(10) + 0.5) * H
    j = (np.arange(12) + 0.5) * H
    z, y, x = np.meshgrid(i, j, i, indexing="ij")
    dr, da = np.hypot(x - 0.25, z - 0.25) - 0.1, np.abs(y - 0.45) - H
    d = np.minimum(np.maximum(dr, da), 0) + np.hypot(np.maximum(dr, 0), np.maximum(da, 0))
    d = np.minimum(d, np.sqrt((x - 0.25) ** 2 + (y - 0.45 - H) ** 2 + (z - 0.25) ** 2) - 0.1)
    return float(np.clip(0.5 - d / H, 0, 1).sum() * H ** 3)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def _frames(out: Path) -> list[dict]:
    return json.loads((out / "stats.json").read_text())["frames"]


@pytest.fixture(scope="module")
def pour(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pour")
    f = _write(tmp, "pour", TANK + POUR + "[output]\npreview = false\n")
    out = tmp / "out"
    assert main(["run", str(f), "--out", str(out)]) == 0
    return f, out, _frames(out)


def test_a_pour_emits_its_rate_and_the_budget_and_the_correction_keep_it(pour):
    _, _, fr = pour
    assert len(fr) == 13  # frames 0..round(0.5 * 24)
    emitted = sum(f["volume_sources"] for f in fr[1:])
    nominal = RATE * (END - START) + _nozzle_volume()
    # rate × time and the nozzle's own water, and what the nozzle refills of the level set's
    # diffusion there (measured +6 % of that here, with a nozzle 2 cells in radius).
    assert nominal < emitted < 1.2 * nominal, (emitted, nominal)
    # The causes explain the change, and the correction (its target grows by the sources)
    # keeps the poured water.
    for f in fr[1:]:
        explained = f["volume_sources"] - f["volume_outflow"] + f["volume_correction"] + f["volume_unexplained"]
        assert abs(f["volume_change"] - explained) < 1e-12
    gained = fr[-1]["water_volume"] - fr[0]["water_volume"]
    assert abs(gained - emitted) < 0.03 * emitted, (gained, emitted)


def test_nothing_is_emitted_outside_the_window(pour):
    _, _, fr = pour
    for f in fr[1:]:
        t0, t1 = (f["frame"] - 1) / FPS, f["frame"] / FPS  # the frame's advance
        if t1 <= START or t0 >= END:
            assert f["volume_sources"] == 0.0, f["frame"]
        elif START <= t0 and t1 <= END:
            assert f["volume_sources"] > 0.5 * RATE / FPS, f["frame"]


def test_a_resumed_pour_continues_as_the_uninterrupted_one(pour, tmp_path):
    f, out, fr = pour
    part = tmp_path / "part"
    assert main(["run", str(f), "--out", str(part), "--frames", "0:6"]) == 0
    assert main(["run", str(f), "--out", str(part)]) == 0
    drop = ("time_s",)
    assert [{k: v for k, v in x.items() if k not in drop} for x in _frames(part)] == \
        [{k: v for k, v in x.items() if k not in drop} for x in fr]


def test_the_rate_sets_the_speed_through_the_nozzle_area():
    import numpy as np

    from kdsm import _core

    sim = _core.WaterSim((4, 4, 4), 0.1, (0.0, 0.0, 0.0), np.ones(64), ["closed"] * 6)
    assert sim.add_source([0.2, 0.2, 0.2], 0.1, [0.0, -3.0, 0.0]) == pytest.approx(3.0 * math.pi * 0.01)
    assert sim.add_source([0.2, 0.2, 0.2], 0.1, [0.0, -3.0, 0.0], rate=0.01) == pytest.approx(0.01)
    with pytest.raises(ValueError, match="radius"):
        sim.add_source([0.2, 0.2, 0.2], -0.1, [0.0, -1.0, 0.0])


BAD = [
    (POUR.replace("radius = 0.1", "radius = -0.1"), "water.sources[0].radius: expected a number > 0, found -0.1"),
    (POUR.replace("end = 0.4", "end = 0.05"), "water.sources[0].end: expected a time after start (0.1 s), found 0.05"),
    (POUR.replace("velocity = [0.0, -1.0, 0.0]", "velocity = [0.0, -1.0]"),
     "water.sources[0].velocity: expected an array of 3 numbers, found [0.0, -1.0]"),
    (POUR.replace("velocity = [0.0, -1.0, 0.0]", "velocity = [0.0, 0.0, 0.0]"),
     "water.sources[0].velocity: expected a non-zero velocity"),
    (POUR + "nozzle = 3\n", "water.sources[0].nozzle: unknown field (expected one of: position, radius"),
    (POUR.replace("position = [0.25, 0.45, 0.25]", "position = [0.25, 1.45, 0.25]"),
     "water.sources[0].position: expected a point inside water.box"),
    (POUR.replace("rate = 0.05", "rate = 0"), "water.sources[0].rate: expected a number > 0, found 0"),
    ('[[water.solids]]\nkind = "cube"\n', "water.solids[0].kind: expected one of 'sphere', 'ground', found 'cube'"),
    ('[[water.solids]]\nkind = "sphere"\nradius = 0.1\n', "water.solids[0].position: required field is missing"),
    ('[[water.solids]]\nkind = "ground"\nprofile = [[0.0, 0.1]]\nradius = 0.2\n',
     "water.solids[0].radius: not a field of kind 'ground' (its fields: profile)"),
    ('[[water.solids]]\nkind = "sphere"\nradius = 0.1\nposition = [[1.0, [0, 0, 0]], [0.5, [0, 1, 0]]]\n',
     "water.solids[0].position: expected [x, y, z], or a list of [t, [x, y, z]] pairs with increasing t"),
    ('[[water.solids]]\nkind = "ground"\nprofile = [[1.0, 0.0], [0.0, 0.2]]\n',
     "water.solids[0].profile: expected a list of [z, y] pairs with increasing z"),
    ("[hair]\nmode = \"strands\"\n", "hair: a scene without a [body] is water alone; [hair] needs a [body]"),
]


@pytest.mark.parametrize("snippet, message", BAD, ids=[m.split(":")[0] + str(i) for i, (_, m) in enumerate(BAD)])
def test_bad_source_and_solid_fields_give_one_line_and_exit_2(tmp_path, capsys, snippet, message):
    f = _write(tmp_path, "bad", TANK + snippet)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and message in err, err
    assert not out.exists()


def test_water_alone_needs_its_duration_and_a_body_brings_its_own(tmp_path, capsys):
    f = _write(tmp_path, "nodur", TANK.replace("duration = 0.5\n", ""))
    assert main(["run", str(f)]) == 2
    assert "water.duration: required field is missing" in capsys.readouterr().err
    f = _write(tmp_path, "body", '[body]\nbuiltin = "whale"\n' + TANK + "[hairless]\nstrength = 0.0\n")
    assert main(["run", str(f)]) == 2
    assert "water.duration: only for water without a [body]" in capsys.readouterr().err
