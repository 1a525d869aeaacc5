"""The water's drag on individually simulated strands in coupled runs ([coupling]
strand_drag, kdsm_core::coupling::strand_drag): only particles under water get the drag
rate, toward the water velocity there; a strand out of the water is exactly the run without
the drag, a submerged one is not; the "strands" hair mode runs in water. (The analytic decay
e^(−rate·t) of a free particle's velocity relative to the water is checked in the engine's
tests, where the springs can be switched off.)"""
import dataclasses
import numpy as np
import pytest

from kdsm import _core, coupling, water
from kdsm.cli import main
from kdsm.errors import KdsmError


def test_only_particles_under_water_get_the_drag_toward_the_water_velocity():
    dims, h, origin = (5, 6, 4), 0.1, (0.0, 0.0, 0.0)
    c = water.cell_centers(dims, h, origin)
    phi = c[:, 1] - 0.32  # water below y = 0.32
    vel = np.stack([0.5 + c[:, 0], np.full(len(c), -0.2), 2.0 * c[:, 2]], axis=1)
    rng = np.random.default_rng(3)
    # Within the outer cell centres (trilinear is exact there for linear fields), plus one
    # point outside the grid.
    pts = rng.uniform([0.05, 0.05, 0.05], [0.45, 0.55, 0.35], (200, 3)).astype(np.float32)
    pts = np.vstack([pts, [[3.0, 0.1, 0.1]]]).astype(np.float32)
    rate, flow = _core.strand_water_drag(dims, h, origin, phi, vel, pts, 12.0)
    p = pts.astype(np.float64)
    wet = (p[:, 1] < 0.32) & (p[:, 0] < 0.5)
    assert 50 < wet.sum() < 150
    assert (rate[wet] == 12.0).all() and (rate[~wet] == 0.0).all()
    want = np.stack([0.5 + p[:, 0], np.full(len(p), -0.2), 2.0 * p[:, 2]], axis=1)
    np.testing.assert_allclose(flow[wet], want[wet], atol=1e-12)
    assert not flow[~wet].any()
    with pytest.raises(ValueError, match="rate"):
        _core.strand_water_drag(dims, h, origin, phi, vel, pts, -1.0)


def test_the_drag_hook_checks_its_shapes():
    from kdsm.dynamics import DEFAULTS, DynamicHair
    from kdsm.groom import Groom

    pts = np.zeros((4, 3), np.float32)
    pts[:, 0] = np.arange(4) * 0.01
    groom = Groom(pts, np.array([0, 4], np.uint32), np.zeros(1, np.uint32), np.zeros((1, 3), np.float32),
                  np.full(4, 1e-3, np.float32))
    hair = DynamicHair(groom, dict(DEFAULTS), pts)
    hair.sim.set_drag(np.zeros(4), np.zeros((4, 3)))
    hair.sim.set_drag(np.zeros(0), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="one per particle"):
        hair.sim.set_drag(np.zeros(3), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="non-negative"):
        hair.sim.set_drag(np.full(4, -1.0), np.zeros((4, 3)))
    with pytest.raises(KdsmError, match="coupling.strand_drag"):
        coupling.CouplingParams(strand_drag=-1.0).check()


def _two_frames(strand_drag):
    from test_coupling import tiny_bear_water

    scene = tiny_bear_water()
    scene = dataclasses.replace(scene, coupling=dataclasses.replace(scene.coupling, strand_drag=strand_drag))
    run = coupling.CoupledRun(scene)
    out = [run.step(0)["hair"].copy()]
    drag = run.strand_drag[0].copy()  # what the strands feel over frame 1
    r = run.step(1)
    out.append(r["hair"].copy())
    return run, out, drag, r["stats"]


def test_a_strand_out_of_the_water_is_exactly_the_undragged_run_and_a_submerged_one_is_not():
    run, wet, drag, stats = _two_frames(None)  # the default: the dynamic KDSM's water_drag
    _, dry, none, _ = _two_frames(0.0)
    assert run.scene.coupling.strand_rate() == run.scene.coupling.water_drag > 0
    assert not len(none) and stats["strand_drag_particles"] > 0
    assert np.array_equal(wet[0], dry[0])
    g = run.groom
    starts = g.strand_offsets[:-1].astype(np.int64)
    owner = np.repeat(np.arange(g.strand_count), np.diff(g.strand_offsets.astype(np.int64)))
    dragged = np.logical_or.reduceat(drag > 0, starts)  # a particle of the strand under water
    moved = np.logical_or.reduceat(np.any(wet[1] != dry[1], axis=1), starts)
    assert dragged.sum() > 0 and (~dragged).sum() > 0
    assert not moved[~dragged].any(), "a strand out of the water felt the drag"
    assert moved.sum() > 0
    # The strands the drag changed are simulated ones (hardbound and inactive strands follow
    # their targets whatever the water).
    assert np.abs(wet[1][moved[owner]] - dry[1][moved[owner]]).max() > 1e-6


def test_strands_mode_runs_in_water_and_the_water_drags_its_strands(tmp_path):
    import json

    from test_scene_sections import FUR, POOL

    f = tmp_path / "pool.toml"
    f.write_text(FUR + POOL + '''
[styles.makers.dry]
maker = "dry"
knot = 0.0
[hair]
mode = "strands"
max_active = 40
[coupling]
strand_drag = 5.0
[output]
preview = false
''')
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--frames", "0:3"]) == 0
    frames = json.loads((out / "stats.json").read_text())["frames"]
    assert frames[-1]["active_strands"] > 0 and frames[-1]["strand_drag_particles"] > 0
    assert "mesh_substeps" not in frames[-1], "mode strands has no dynamic KDSM"
