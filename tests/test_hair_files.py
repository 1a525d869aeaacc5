"""The hair scenes as scene files over built-in bodies: carpet, carpet-adaptive and
mohawk-long give what their Python builders gave (tests/data/hair_files_reference.npz,
recorded at 600e01d with `kdsm demo NAME --scale 0.05 --frames N --no-preview`, N = 24 for the
carpets, whose rod reaches the pad at frame 4, and 3 for mohawk-long; the files gave it bit
for bit). The strands' collision response changed after that (a particle is pushed over its
length sphere, docs/design.md §3.6), moving the carpets' hair by up to 7.9 mm where the rod
touches it: their last frame's hair was recorded again from the files then; the grooms,
KDSMs, active strand counts and mohawk-long's hair are still the builders'. The fields
they brought to every body: [[colliders]], [kdsm] box, [groom.generate] region over a
built-in or a file body, and the activation window [hair] active_from / active_until."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from test_scene_sections import FIGURE, REPO, _run, _write
from test_scene_sections import FUR as FIGURE_FUR

from kdsm.cli import main

DATA = Path(__file__).parent / "data"
FUR = FIGURE_FUR + "[output]\npreview = false\n"  # 150 strands of fur grown on RiggedFigure
# A small mohawk (63 strands) on the built-in head: the cheapest simulated hair.
MOHAWK = '''
[scene]
scale = 0.05
[body]
builtin = "mohawk"
[output]
preview = false
'''


def _points(out: Path, frames) -> list[np.ndarray]:
    from pxr import Usd

    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    a = stage.GetPrimAtPath("/World/Hair").GetAttribute("points")
    return [np.asarray(a.Get(float(t))) for t in frames]


def _frame_stats(out: Path, key: str) -> list:
    return [f[key] for f in json.loads((out / "stats.json").read_text())["frames"]]


@pytest.mark.parametrize("name, frames", [("carpet", 24), ("carpet-adaptive", 24), ("mohawk-long", 3)])
def test_the_scene_file_gives_what_the_python_builder_gave(tmp_path, name, frames):
    from kdsm import scenes
    from kdsm.scene import load_scene_file

    sf = load_scene_file(REPO / "examples" / "builtin" / f"{name}.toml")
    assert sf.body_builtin is not None and name in scenes.file_names()  # the demo runs the file
    ref = np.load(DATA / "hair_files_reference.npz")
    key = name.replace("-", "_")
    out = tmp_path / name
    if name == "carpet-adaptive":
        # The builder scaled its cap of 150 strands with the fur (8 at 0.05); a file's cap is a
        # count of strands at any scale, so the file run here says 8.
        text = (REPO / "examples" / "builtin" / f"{name}.toml").read_text()
        text = text.replace("max_active = 150", "max_active = 8").replace("scale = 1.0", "scale = 0.05")
        f = _write(tmp_path, name, text + "\n[output]\npreview = false\n")
        assert main(["run", str(f), "--frames", f"0:{frames}", "--out", str(out)]) == 0
    else:
        assert main(["demo", name, "--scale", "0.05", "--frames", str(frames), "--no-preview", "--out", str(out)]) == 0
    spec = scenes.build(name, scale=0.05)
    fur = "carpet" if name == "carpet-adaptive" else key  # the same carpet fur
    assert np.array_equal(spec.groom.points, ref[f"{fur}/rest"])
    assert np.array_equal(spec.groom.strand_offsets, ref[f"{fur}/offsets"])
    from kdsm.frames import frame_layer_path
    from kdsm.io.usd import read_frame_points

    _, hair, kdsm_points = read_frame_points(frame_layer_path(out, frames - 1), frames - 1)
    assert np.array_equal(hair, ref[f"{key}/hair"])
    assert np.array_equal(kdsm_points, ref[f"{key}/kdsm"])
    assert _frame_stats(out, "active_strands") == ref[f"{key}/active_strands"].tolist()


def test_the_box_kdsm_is_eight_vertices_and_five_tets_holding_the_hair():
    from kdsm import scenes
    from kdsm.tetmesh import reconstruct

    spec = scenes.build("carpet", scale=0.05)
    km, emb = spec.build_kdsm(spec.body, spec.groom)
    assert (km.vertex_count, km.tet_count) == (8, 5) and km.quality["inverted"] == 0 and emb.outside == 0
    assert np.abs(reconstruct(km.vertices, km, emb) - spec.groom.points).max() <= 1e-6 * spec.body.size()
    pts = np.concatenate([spec.body.rest_vertices, spec.groom.points])
    assert (km.vertices.min(axis=0) < pts.min(axis=0)).all() and (km.vertices.max(axis=0) > pts.max(axis=0)).all()


def test_hair_is_simulated_only_inside_the_activation_window(tmp_path):
    # 24 frames/s: frames 1-2 end before 0.125 s, frames 3-4 inside [0.125, 0.2] s; after it the
    # strands return over 0.05 s, on their targets again by frame 6.
    kin, win = tmp_path / "kin", tmp_path / "win"
    assert _run(_write(tmp_path, "kin", MOHAWK + '[hair]\nmode = "kinematic"\n'), kin, "--frames", "0:8") == 0
    f = _write(tmp_path, "win", MOHAWK + '[hair]\nmode = "strands"\nactive_from = 0.125\nactive_until = 0.2\n'
                                         'return_time = 0.05\n')
    assert _run(f, win, "--frames", "0:8") == 0
    a, b = _points(kin, range(8)), _points(win, range(8))
    strands = json.loads((win / "stats.json").read_text())["counts"]["strands"]
    assert _frame_stats(win, "active_strands") == [0, 0, 0, strands, strands, 0, 0, 0]
    for frame in (0, 1, 2, 6, 7):
        assert np.array_equal(a[frame], b[frame]), f"frame {frame}: outside the window the hair is its target"
    for frame in (3, 4, 5):
        assert np.abs(a[frame] - b[frame]).max() > 1e-6, f"frame {frame}: simulated (or returning) hair lags"


def test_adaptive_activation_by_region_wakes_exactly_the_strands_whose_target_enters_the_box(tmp_path):
    # Half the head (x > 0.01 m) as the region; no settling (settle_time 0) and no deviation
    # trigger (deviation 1 km), so a frame's active strands are exactly those with a particle of
    # their target (the kinematic hair, the run without dynamics) inside the box.
    kin, reg = tmp_path / "kin", tmp_path / "reg"
    assert _run(_write(tmp_path, "kin", MOHAWK + '[hair]\nmode = "kinematic"\n'), kin, "--frames", "0:6") == 0
    box = [[0.01, -1.0, -1.0], [1.0, 1.0, 1.0]]
    f = _write(tmp_path, "reg", MOHAWK + f'[hair]\nmode = "strands"\nmax_active = 10000\nactive_region = {box}\n'
                                         'settle_time = 0.0\ndeviation = 1000.0\n')
    assert _run(f, reg, "--frames", "0:6") == 0
    from kdsm import driver
    from kdsm.scene import load_scene_file

    offsets = driver.job(load_scene_file(f)).spec.groom.strand_offsets.astype(int)
    owner = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    lo, hi = np.array(box[0]), np.array(box[1])
    a, b = _points(kin, range(6)), _points(reg, range(6))
    ever = np.zeros(len(offsets) - 1, bool)
    for frame in range(1, 6):
        inside = np.zeros(len(offsets) - 1, bool)
        np.logical_or.at(inside, owner, ((a[frame] >= lo) & (a[frame] <= hi)).all(axis=1))
        ever |= inside
        assert _frame_stats(reg, "active_strands")[frame] == inside.sum() > 0, frame
        assert np.array_equal(a[frame][~ever[owner]], b[frame][~ever[owner]])  # never woken: the target exactly
    assert 0 < ever.sum() < len(ever)


def test_a_collider_on_a_file_body_pushes_the_simulated_hair_out(tmp_path):
    # A capsule of 1 cm around the tip of a strand at frame 2 of the run without it.
    free, pushed = tmp_path / "free", tmp_path / "pushed"
    hair = '[hair]\nmode = "strands"\n'
    assert _run(_write(tmp_path, "free", FUR + hair), free, "--frames", "0:3") == 0
    x = _points(free, [2])[0].astype(np.float64)
    from kdsm.inputs import load_inputs
    from kdsm.scene import load_scene_file

    groom = load_inputs(load_scene_file(tmp_path / "free.toml")).groom
    tip = x[groom.strand_offsets[1:].astype(int) - 1][len(groom.strand_offsets) // 2]
    a, b, r = tip - [0.01, 0, 0], tip + [0.01, 0, 0], 0.01
    col = f'[[colliders]]\nradius = {r}\nkeys = [[0.0, {a.tolist()}, {b.tolist()}]]\n'
    assert _run(_write(tmp_path, "pushed", FUR + hair + col), pushed, "--frames", "0:3") == 0

    def depth(p):  # deepest point inside the capsule, m (numpy, apart from the engine)
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        return float((r - np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1)).max())

    assert depth(x) > 0.005  # without the collider the tip lies inside it
    assert depth(_points(pushed, [2])[0].astype(np.float64)) < 1e-4


def test_a_region_grows_fur_only_inside_its_box_on_builtin_and_file_bodies(tmp_path):
    from kdsm import driver
    from kdsm.scene import load_scene_file

    # The top of the mohawk's head; the figure's head (its rest pose is z-up).
    box = {"mohawk": ([-0.03, 0.15, -0.1], [0.03, np.inf, 0.05]), "figure": ([-0.2, -0.2, 1.2], [0.2, 0.2, np.inf])}
    for name, base in (("mohawk", '[body]\nbuiltin = "mohawk"\n'), ("figure", f'[body]\nfile = "{FIGURE}"\n')):
        lo, hi = (np.array(c) for c in box[name])
        toml = lambda c: "[" + ", ".join("inf" if np.isinf(x) else f"{x:g}" for x in c) + "]"  # noqa: E731
        f = _write(tmp_path, name, base + '[groom.generate]\nstrands = 200\nparticles = 1000\n'
                                          f'region = {{ min = {toml(lo)}, max = {toml(hi)}, falloff = 0.01 }}\n')
        spec = driver.job(load_scene_file(f)).spec
        assert spec.groom.strand_count == 200
        # Independent of the engine: the density is 0 at every vertex outside the open box, so
        # every root's triangle has a vertex inside it, and most of the body's triangles have none.
        v = spec.body.rest_vertices[spec.body.triangles]
        inside = ((v > lo) & (v < hi)).all(axis=2).any(axis=1)
        assert inside[spec.groom.root_triangle.astype(int)].all(), name
        assert inside.mean() < 0.5, name


BAD = [
    ('[hair]\nmode = "strands"\nactive_from = -1\n', "hair.active_from: expected a number >= 0, found -1"),
    ('[hair]\nmode = "strands"\nactive_from = "soon"\n', "hair.active_from: expected a number >= 0, found 'soon'"),
    ('[hair]\nmode = "strands"\nactive_from = 1.0\nactive_until = 0.5\n',
     "hair.active_until: expected a time at or after hair.active_from (1 s), found 0.5"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nkind = "box"\nradius = 0.01\nkeys = [[0, [0, 0, 0], [1, 0, 0]]]\n',
     "colliders[0].kind: expected one of 'capsule', found 'box'"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nradius = 0\nkeys = [[0, [0, 0, 0], [1, 0, 0]]]\n',
     "colliders[0].radius: expected a number > 0, found 0"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nradius = 0.01\n', "colliders[0].keys: required field is missing"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nradius = 0.01\nkeys = [[1, [0, 0, 0], [1, 0, 0]], '
     '[0, [0, 0, 0], [1, 0, 0]]]\n', "colliders[0].keys: expected a list of [t, [ax, ay, az], [bx, by, bz]]"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nradius = 0.01\nkeys = [[0, [0, 0], [1, 0, 0]]]\n',
     "colliders[0].keys: expected a list of [t, [ax, ay, az], [bx, by, bz]]"),
    ('[hair]\nmode = "strands"\n[[colliders]]\nradius = 0.01\nkeys = [[0, [0, 0, 0], [1, 0, 0]]]\nspeed = 2\n',
     "colliders[0].speed: unknown field"),
    ('[hair]\nmode = "strands"\n[colliders]\nradius = 0.01\n', "colliders: expected [[colliders]] tables"),
    ('[[colliders]]\nradius = 0.01\nkeys = [[0, [0, 0, 0], [1, 0, 0]]]\n',
     "colliders: colliders push simulated strands: expected hair.mode 'strands' or 'dynamic-mesh+strands', "
     "found 'kinematic'"),
    ('[hair]\nmode = "strands"\nactive_region = [[0, 0, 0], [1, 1, 1]]\n',
     "hair.active_region: a trigger of adaptive activation: expected hair.max_active with it"),
    ('[hair]\nmode = "strands"\nmax_active = 5\nactive_region = [[0, 0, 0], [1, -1, 1]]\n',
     "hair.active_region: expected [[x0, y0, z0], [x1, y1, z1]] with x1 > x0"),
    ('[kdsm]\nbox = "yes"\n', "kdsm.box: expected true or false, found 'yes'"),
    ('[kdsm]\nbox = true\ncell_size = 0.1\n', "kdsm.box: the box is the whole KDSM; expected no kdsm.tet_mesh or "
                                              "kdsm.cell_size with it, found kdsm.cell_size"),
]
REGION_BAD = [
    ('region = { min = [0, 0, 0], max = [1, 0, 1] }',
     "groom.generate.region.max: expected each coordinate above groom.generate.region.min"),
    ('region = { falloff = -0.1 }', "groom.generate.region.falloff: expected a number >= 0 or an array of 3"),
    ('region = { min = [0, 0] }', "groom.generate.region.min: expected an array of 3 numbers (inf and -inf allowed)"),
    ('region = { centre = [0, 0, 0] }', "groom.generate.region.centre: unknown field"),
    ('region = [0, 1]', "groom.generate.region: expected a table, found [0, 1]"),
    ('region = { min = [5, 5, 5] }', "groom.generate.region: expected a box that holds some of the body's vertices"),
]


@pytest.mark.parametrize("snippet, message", BAD + [(None, m) for _, m in REGION_BAD],
                         ids=[m.split(":")[0] + f"-{i}" for i, (_, m) in enumerate(BAD + REGION_BAD)])
def test_bad_new_fields_give_one_line_and_exit_2(tmp_path, capsys, snippet, message):
    if snippet is None:
        snippet = ""
        text = FUR.replace("seed = 1\n", "seed = 1\n" + dict((m, s) for s, m in REGION_BAD)[message] + "\n")
    else:
        text = FUR + snippet
    f = _write(tmp_path, "bad", text)
    out = tmp_path / "out"
    assert _run(f, out) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and message in err, err
    assert not out.exists()


def test_a_builtin_body_takes_a_groom_in_place_of_its_fur(tmp_path, capsys):
    from kdsm import driver
    from kdsm.scene import load_scene_file

    f = _write(tmp_path, "g", '[scene]\nscale = 0.5\nseed = 2\n[body]\nbuiltin = "carpet"\n'
                              '[groom.generate]\nstrands = 40\nparticles = 400\nlength = 0.02\n')
    spec = driver.job(load_scene_file(f)).spec
    # scene.scale scales a built-in body's hair counts, its own fur or a [groom.generate]
    assert (spec.groom.strand_count, spec.groom.particle_count) == (20, 200)
    lengths = spec.groom.attributes["strand_length"]  # this groom's 2 cm, not the carpet's 5 cm
    assert (lengths >= 0.02 * 0.8 - 1e-9).all() and (lengths <= 0.02 * 1.2 + 1e-9).all()
    bad = _write(tmp_path, "b", '[body]\nbuiltin = "carpet"\n[groom]\nprim = "/G"\n')
    assert _run(bad, tmp_path / "out") == 2
    assert "groom: expected exactly one of groom.file or [groom.generate], found neither" in capsys.readouterr().err
