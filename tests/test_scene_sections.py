"""Every stage from a scene file on someone else's character: the Khronos RiggedFigure
(tests/data/RiggedFigure, CC BY 4.0) with fur grown by kdsm, in each hair mode, with styles,
in a pool, and hairless in a tank; the packaged built-in scene files; bad fields of the
stage sections."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kdsm import _core, sections
from kdsm.cli import main

FIGURE = Path(__file__).parent / "data" / "RiggedFigure" / "RiggedFigure.gltf"
REPO = Path(__file__).resolve().parents[1]

FUR = f'''
[body]
file = "{FIGURE}"
[groom.generate]
strands = 150
particles = 1200
length = 0.05
seed = 1
'''
STYLES = '''
[styles.makers.dry]
maker = "dry"
knot = 0.0
[styles.makers.matted]
maker = "matte"
knot = 1.0
render = { colour = [0.1, 0.05, 0.02], specular = 0.8, roughness = 0.2, width_scale = 0.7 }
'''
# Water up to 0.6 m on the standing figure (1.47 m tall), on a coarse grid.
POOL = '''
[water]
box = [[-1.0, -0.1, -0.7], [1.0, 1.7, 0.8]]
cell_size = 0.1
fill = 0.6
'''


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def _run(path: Path, out: Path, *extra) -> int:
    return main(["run", str(path), "--out", str(out), *map(str, extra)])


def _stats(out: Path) -> dict:
    return json.loads((out / "stats.json").read_text())


def _stage_values(out: Path, prim: str, attr: str, times) -> list[np.ndarray]:
    from pxr import Usd

    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    a = stage.GetPrimAtPath(prim).GetAttribute(attr)
    return [np.asarray(a.Get(float(t))) for t in times]


def _without_times(frames: list[dict]) -> list[dict]:
    drop = ("time_s", "hair_s", "water_s", "drag_time_s")
    return [{k: v for k, v in f.items() if k not in drop} for f in frames]


@pytest.mark.parametrize("mode", ["kinematic", "strands", "dynamic-mesh", "dynamic-mesh+strands"])
def test_every_hair_mode_runs_on_the_rigged_figure(tmp_path, mode):
    f = _write(tmp_path, "fig", FUR + f'[hair]\nmode = "{mode}"\nmax_active = 50\n[output]\npreview = false\n')
    out = tmp_path / "out"
    assert _run(f, out, "--frames", "0:3") == 0
    st = _stats(out)
    assert [fr["frame"] for fr in st["frames"]] == [0, 1, 2]
    assert st["counts"]["strands"] == 150 and st["counts"]["particles"] == 1200
    hair = _stage_values(out, "/World/Hair", "points", [0, 2])
    assert all(h.shape == (1200, 3) and np.isfinite(h).all() for h in hair)
    fr = st["frames"][-1]
    if "mesh" in mode:
        assert "mesh_substeps" in fr and fr["mesh_substeps"] >= 1
    if "strands" in mode:
        assert "active_strands" in fr and fr["active_strands"] <= 50
    if mode == "kinematic":
        # Kinematic hair keeps its rest lengths (f32 length restoration: a few ulps of 1).
        assert max(x["max_length_error"] for x in st["frames"]) < 1e-5


def test_styles_follow_keyed_wetness_on_a_file_body(tmp_path):
    f = _write(tmp_path, "wet", FUR + STYLES + '''
[styles.wetness]
source = "keys"
times = [0.0, 0.5]
values = [0.0, 1.0]
[styles.speed]
default = 1e9
[output]
preview = false
''')
    out = tmp_path / "out"
    assert _run(f, out, "--frames", "0:13") == 0
    wet = [fr["wetness"]["mean"] for fr in _stats(out)["frames"]]
    assert wet[0] == 0.0 and wet[-1] > 0.99 and all(b >= a for a, b in zip(wet, wet[1:]))
    dry, soaked = _stage_values(out, "/World/Hair", "primvars:displayColor", [0, 12])
    # Dry is the dry style's default colour, soaked the matted style's (0.1, 0.05, 0.02).
    assert np.allclose(soaked, [0.1, 0.05, 0.02], atol=2e-3) and not np.allclose(dry, soaked, atol=1e-2)


def test_coupled_pool_wets_the_hair_under_water_and_not_above(tmp_path):
    f = _write(tmp_path, "pool", FUR + STYLES + POOL + '''
[styles.wetness]
source = "water"
[hair]
mode = "kinematic"
[coupling]
start_soaked = true
[output]
preview = false
''')
    out = tmp_path / "out"
    assert _run(f, out, "--frames", "0:3") == 0
    hair, = _stage_values(out, "/World/Hair", "points", [2])
    wet, = _stage_values(out, "/World/Hair", "primvars:wetness", [2])
    y = hair[:, 1]
    # Half a metre from the 0.6 m surface either way: the water moves by millimetres in 3
    # frames and the look follows it only within a cell (0.1 m) of the surface.
    below, above = y < 0.6 - 0.15, y > 0.6 + 0.15
    assert below.sum() > 50 and above.sum() > 50
    assert wet[below].min() > 0.5
    assert wet[above].max() == 0.0
    assert _stats(out)["frames"][-1]["wet_particles"] >= below.sum()


def _tank(tmp_path, name, hairless: str | None):
    text = f'[body]\nfile = "{FIGURE}"\n' + POOL.replace("fill = 0.6", "fill = 1.35") + (hairless or "")
    return _write(tmp_path, name, text)


def test_hairless_strength_zero_is_the_water_run_and_lifted_volume_rises_with_strength(tmp_path):
    runs = {}
    for name, section in (("plain", None), ("zero", "[hairless]\nstrength = 0.0\ncell_size = 0.08\n"),
                          ("weak", "[hairless]\nstrength = 10.0\ncell_size = 0.08\n"),
                          ("strong", "[hairless]\nstrength = 60.0\ncell_size = 0.08\n")):
        out = tmp_path / name
        assert _run(_tank(tmp_path, name, section), out, "--frames", "0:8") == 0
        runs[name] = (_stats(out), _stage_values(out, "/World/Water", "points", [7])[0])
    plain, zero = runs["plain"], runs["zero"]
    assert [f["water_volume"] for f in plain[0]["frames"]] == [f["water_volume"] for f in zero[0]["frames"]]
    assert np.array_equal(plain[1], zero[1])
    lifted = {k: runs[k][0]["frames"][-1]["lifted_volume"] for k in ("zero", "weak", "strong")}
    assert lifted["zero"] < lifted["weak"] < lifted["strong"], lifted


def test_root_tip_blend_is_exact_at_weights_one_and_zero():
    rng = np.random.default_rng(4)
    k, m, s = (rng.normal(size=(40, 3)).astype(np.float32) for _ in range(3))
    frac = rng.uniform(0, 1, 40).astype(np.float32)
    assert np.array_equal(_core.root_tip_blend_points(k, m, s, frac, [(0.0, 1.0)], []), k)
    assert np.array_equal(_core.root_tip_blend_points(k, m, s, frac, [], [(0.0, 1.0)]), m)
    assert np.array_equal(_core.root_tip_blend_points(k, m, s, frac, [(0.0, 0.0)], []), s)
    # Linear in between: weight 1 - s on the kinematic target, s on the simulated position.
    mid = _core.root_tip_blend_points(k, m, s, frac, [(0.0, 1.0), (1.0, 0.0)], [])
    expect = (1 - frac[:, None].astype(np.float64)) * k + frac[:, None] * s
    assert np.abs(mid - expect).max() < 1e-5  # f32 roundings of values of order 3


def test_arclength_fractions_from_rest_lengths():
    offsets = np.array([0, 4, 6], np.uint32)
    rest = np.array([0, 1, 1, 2, 0, 5], np.float32)
    assert np.array_equal(_core.arclength_fractions(offsets, rest), np.array([0, 0.25, 0.5, 1, 0, 1], np.float32))


def test_a_packaged_scene_file_is_what_its_demo_runs(tmp_path):
    a, b = tmp_path / "demo", tmp_path / "file"
    assert main(["demo", "mohawk-dynamic", "--frames", "2", "--no-preview", "--scale", "0.1", "--out", str(a)]) == 0
    sf = (REPO / "examples" / "builtin" / "mohawk-dynamic.toml").read_text().replace(
        '[body]', '[output]\npreview = false\n[body]').replace('name = "mohawk-dynamic"',
                                                              'name = "mohawk-dynamic"\nscale = 0.1')
    f = _write(tmp_path, "mohawk-dynamic", sf)
    assert _run(f, b, "--frames", "0:2") == 0
    assert _without_times(_stats(a)["frames"]) == _without_times(_stats(b)["frames"])
    for x, y in zip(_stage_values(a, "/World/Hair", "points", [0, 1]), _stage_values(b, "/World/Hair", "points", [0, 1])):
        assert np.array_equal(x, y)


def test_every_packaged_scene_file_validates_and_is_in_examples():
    from kdsm import scenes
    from kdsm.scene import load_scene_file

    names = scenes.file_names()
    assert {"bear-blendshape", "mohawk-dynamic", "bear-pour", "whale-breach", "bear-water", "pool",
            "dam-break"} <= set(names)
    kinds = {}
    for n in names:
        sf = load_scene_file(REPO / "examples" / "builtin" / f"{n}.toml")
        # A built-in body with the sections a user writes, or water alone.
        assert sf.body_builtin is not None or (sf.water is not None and sf.body is None and sf.builtin is None)
        kinds[n] = "water" if sf.hairless or not sf.body_fur or sf.body_builtin is None else (
            "coupled" if sf.water else "hair")
    assert kinds["bear-pour"] == "coupled" and kinds["whale-breach"] == "water" and kinds["bear-blendshape"] == "hair"
    assert kinds["bear-water"] == "coupled" and kinds["pool"] == "water" and kinds["dam-break"] == "water"


def test_docs_list_every_stage_field_as_the_code_has_it():
    docs = (REPO / "docs" / "scene-files.md").read_text()
    for section, fields in sections.field_tables().items():
        assert sections.markdown_table(fields) in docs, f"docs/scene-files.md: [{section}] table is out of date"


BAD = [
    ('[hair]\nmode = "strands"\nmax_active = -3\n', "hair.max_active: expected an integer >= 0, found -3"),
    ('[hair]\nmode = "strands"\n[hair.mesh]\ndensity = 0\n', "hair.mesh.density: expected a number > 0, found 0"),
    ('[hair]\nmode = "strands"\n[hair.blend]\nkinematic = [[0.5, 1.0], [0.2, 0.0]]\n', "hair.blend.kinematic: expected"),
    ('[hair]\nmode = "strands"\n[hair.blend]\nkinematic = [[0.0, 2.0]]\n', "hair.blend.kinematic: expected"),
    ('[styles.makers.dry]\nmaker = "dry"\n', "styles.makers.dry.knot: required field is missing"),
    ('[styles.makers.dry]\nmaker = "wet"\nknot = 0.0\n', "styles.makers.dry.maker: expected one of"),
    ('[styles.makers.c]\nmaker = "clump"\nknot = 0.0\n', "a clump maker needs exactly one of spacing and count"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\nhair_mass = 2.0\n', "styles.makers.d.hair_mass: not an option"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[styles.wetness]\nsource = "keys"\ntimes = [0, 1]\n'
     'values = [0, 2]\n', "styles.wetness.values: expected values in [0, 1]"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[styles.wetness]\nsource = "water"\n',
     "styles.wetness.source: 'water' needs a [water] section"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[water]\nbox = [[0, 0, 0], [1, 1, 1]]\ncell_size = 0.1\n',
     "water: expected water.fill"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[water]\nbox = [[0, 0, 0], [-1, 1, 1]]\ncell_size = 0.1\n'
     'fill = 0.5\n', "water.box: expected [[x0, y0, z0], [x1, y1, z1]]"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[water]\nbox = [[0, 0, 0], [1, 1, 1]]\ncell_size = 0.001\n'
     'fill = 0.5\n', "water.cell_size: 0.001 m makes a 1000x1000x1000 grid"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[water]\nbox = [[0, 0, 0], [1, 1, 1]]\ncell_size = 0.1\n'
     'fill = 0.5\nwalls = ["closed"]\n', "water.walls: expected 6"),
    ('[coupling]\ndrag_k = 1.0\n', "coupling: a [coupling] needs a [water]"),
    ('[styles.makers.d]\nmaker = "dry"\nknot = 0.0\n[water]\nbox = [[0, 0, 0], [1, 1, 1]]\ncell_size = 0.1\n'
     'fill = 0.5\n[coupling]\nretention = 1.5\n', "coupling.retention: expected a number in [0, 1], found 1.5"),
]


@pytest.mark.parametrize("snippet, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_stage_fields_give_one_line_and_exit_2(tmp_path, capsys, snippet, message):
    f = _write(tmp_path, "bad", FUR + snippet)
    out = tmp_path / "out"
    assert _run(f, out) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and message in err, err
    assert not out.exists()


def test_bad_hairless_and_body_fields(tmp_path, capsys):
    cases = [
        (f'[body]\nfile = "{FIGURE}"\n{POOL}[hairless]\nstrength = [[0, 5.0], [0, 1.0]]\n',
         "hairless.strength: expected a number or a list of [frame, value] pairs"),
        (f'[body]\nfile = "{FIGURE}"\n{POOL}[hairless]\nwidth = 0\n', "hairless.width: expected a number > 0"),
        ('[body]\nbuiltin = "yeti"\n', "body.builtin: expected one of mohawk, bear, carpet, whale, found 'yeti'"),
        ('[body]\nbuiltin = "bear"\nmotion = "fly"\n', "body.motion: expected one of trot, stand, walk-out, shake"),
        (f'[body]\nfile = "{FIGURE}"\nmotion = "trot"\n', "body.motion: only for a built-in body"),
        ('[hairless]\nstrength = 1.0\n[body]\nbuiltin = "whale"\n', "hairless: a [hairless] body drags water: it needs a [water]"),
    ]
    for i, (text, message) in enumerate(cases):
        f = _write(tmp_path, f"bad{i}", text)
        assert _run(f, tmp_path / f"out{i}") == 2
        err = capsys.readouterr().err.strip()
        assert message in err and str(f) in err, (message, err)


def test_simulate_regions_hardbinds_every_strand_outside_them(tmp_path):
    from kdsm import dynamics
    from kdsm.inputs import load_inputs
    from kdsm.scene import load_scene_file

    base = FUR + "[output]\npreview = false\n"
    kin, sim = tmp_path / "kin", tmp_path / "sim"
    assert _run(_write(tmp_path, "kin", base + '[hair]\nmode = "kinematic"\n'), kin, "--frames", "0:4") == 0
    f = _write(tmp_path, "sim", base + '[hair]\nmode = "strands"\nsimulate_regions = ["arm"]\n')
    assert _run(f, sim, "--frames", "0:4") == 0
    spec = load_inputs(load_scene_file(f))
    arm = dynamics.region_strands(spec.body, spec.groom, ["arm"])
    assert 0 < arm.sum() < len(arm)
    # Independent of the engine: the root's dominant joint by its triangle's skin weights.
    tri = spec.body.triangles[spec.groom.root_triangle.astype(int)]
    w = (spec.groom.root_bary[:, :, None] * spec.body.skin_weights[tri]).sum(axis=1)
    assert np.array_equal(arm, np.array(["arm" in spec.body.skeleton.names[j] for j in w.argmax(axis=1)]))
    owner = np.repeat(np.arange(len(arm)), np.diff(spec.groom.strand_offsets.astype(int)))
    a, = _stage_values(kin, "/World/Hair", "points", [3])
    b, = _stage_values(sim, "/World/Hair", "points", [3])
    assert np.array_equal(a[~arm[owner]], b[~arm[owner]])  # hardbound: the kinematic hair exactly
    assert np.abs(a[arm[owner]] - b[arm[owner]]).max() > 1e-5  # simulated: lags its target


@pytest.mark.parametrize("mode", ["strands", "dynamic-mesh+strands"])
def test_hair_blend_at_weight_one_is_the_kdsm_target_and_at_zero_the_simulation(tmp_path, mode):
    base = FUR + "[output]\npreview = false\n"
    runs = {}
    for name, hair in (("kin", '[hair]\nmode = "kinematic"\n'),
                       ("sim", f'[hair]\nmode = "{mode}"\n'),
                       ("one", f'[hair]\nmode = "{mode}"\n[hair.blend]\nkinematic = 1.0\n'),
                       ("zero", f'[hair]\nmode = "{mode}"\n[hair.blend]\nkinematic = 0.0\nmesh = 0.0\n'),
                       ("ramp", f'[hair]\nmode = "{mode}"\n[hair.blend]\nkinematic = [[0.0, 1.0], [1.0, 0.0]]\n')):
        out = tmp_path / name
        assert _run(_write(tmp_path, name, base + hair), out, "--frames", "0:4") == 0
        runs[name], = _stage_values(out, "/World/Hair", "points", [3])
    assert np.array_equal(runs["one"], runs["kin"])
    assert np.array_equal(runs["zero"], runs["sim"])
    assert not np.array_equal(runs["sim"], runs["kin"])  # the simulation moved the hair
    # The ramp: roots exactly kinematic (and on the skin), tips exactly simulated.
    from kdsm.inputs import load_inputs
    from kdsm.scene import load_scene_file

    g = load_inputs(load_scene_file(tmp_path / "ramp.toml")).groom
    roots, tips = g.strand_offsets[:-1].astype(int), g.strand_offsets[1:].astype(int) - 1
    assert np.array_equal(runs["ramp"][roots], runs["kin"][roots])
    assert np.array_equal(runs["ramp"][tips], runs["sim"][tips])


def test_time_dependent_water_runs_refuse_workers_and_a_late_start(tmp_path, capsys):
    f = _tank(tmp_path, "tank", None)
    assert _run(f, tmp_path / "a", "--workers", "2") == 2
    assert "sequential in time" in capsys.readouterr().err
    assert _run(f, tmp_path / "b", "--frames", "3:5") == 2
    assert "frames.start: a water run is sequential in time from frame 0, found 3" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
