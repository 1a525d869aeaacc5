"""Water solver through the bindings: rest, the force/drag hook, argument checks, Zalesak's
disk with and without particles, and a pool run directory (USD mesh + stats)."""
import json

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from kdsm import _core, scenes, water
from kdsm.scenes import dam_break, zalesak

CLOSED = ["closed"] * 6


def small_tank(depth=0.33, **kw):
    dims, h = (8, 10, 8), 0.05
    c = water.cell_centers(dims, h, (0, 0, 0))
    return _core.WaterSim(dims, h, (0.0, 0.0, 0.0), c[:, 1] - depth, CLOSED, **kw), c


@pytest.mark.parametrize("preconditioner", ["multigrid", "mic0"])
def test_tank_at_rest_stays_at_rest_through_the_binding(preconditioner):
    sim, _ = small_tank(preconditioner=preconditioner)
    v0 = sim.volume()
    for _ in range(100):
        r = sim.step(1 / 240)
        assert r["converged"] and r["max_divergence"] <= 1e-4
        assert set(r["phase_seconds"]) >= {"pressure_solve", "reinit", "velocity_advection"}
    assert sim.max_water_speed() <= 1e-3
    assert abs(sim.volume() - v0) < 1e-3 * v0


def test_implicit_drag_hook_is_stable_at_any_k_and_pulls_toward_the_target():
    sim, c = small_tank(depth=0.3)
    n = len(c)
    # A divergence-free swirl about the tank's vertical axis (the projection keeps it).
    target = np.zeros((n, 3))
    target[:, 0] = -(c[:, 2] - 0.2)
    target[:, 2] = c[:, 0] - 0.2
    k = np.full(n, 1e9)
    sim.set_forcing(drag_k=k, drag_target=target)
    for _ in range(5):
        sim.step(1 / 120)
    vel = sim.cell_velocity()
    assert np.all(np.isfinite(vel)) and np.abs(vel).max() < 1.5 * np.abs(target).max()
    r = np.hypot(c[:, 0] - 0.2, c[:, 2] - 0.2)
    wet = (sim.phi() < -0.06) & (r > 0.05) & (r < 0.15)
    follow = np.einsum("nd,nd->n", vel[wet], target[wet]) / np.einsum("nd,nd->n", target[wet], target[wet])
    assert np.median(follow) > 0.7, np.median(follow)
    sim.set_forcing()  # clears
    with pytest.raises(ValueError, match="drag_k and drag_target"):
        sim.set_forcing(drag_k=k)


def test_bad_arguments_name_the_field():
    c = water.cell_centers((4, 4, 4), 0.1, (0, 0, 0))
    with pytest.raises(ValueError, match="walls"):
        _core.WaterSim((4, 4, 4), 0.1, (0.0, 0.0, 0.0), c[:, 1] - 0.2, ["closed"] * 5 + ["ajar"])
    with pytest.raises(ValueError, match="phi"):
        _core.WaterSim((4, 4, 4), 0.1, (0.0, 0.0, 0.0), np.zeros(10), CLOSED)
    with pytest.raises(ValueError, match="preconditioner"):
        _core.WaterSim((4, 4, 4), 0.1, (0.0, 0.0, 0.0), c[:, 1] - 0.2, CLOSED, preconditioner="amg")
    with pytest.raises(ValueError, match="scheme"):
        _core.WaterSim((4, 4, 4), 0.1, (0.0, 0.0, 0.0), c[:, 1] - 0.2, CLOSED, scheme="weno")


def test_particles_preserve_zalesak_disk_far_better_than_the_level_set_alone():
    with_p = zalesak.area_loss(50, True)
    without = zalesak.area_loss(50, False)
    assert abs(with_p) < 0.05, with_p
    assert without > 0.3 and without > 5 * abs(with_p), (with_p, without)


def test_dam_break_front_advances_like_martin_and_moyce():
    s = dam_break.build(cells_per_a=6, duration=0.25)
    fronts = []
    water.simulate(s, on_frame=lambda f, sim, solid, st: fronts.append(dam_break.front_position(sim.phi(), s.dims, s.h)))
    a = 0.2
    T = np.arange(len(fronts)) / s.fps * np.sqrt(2 * 9.81 / a)
    Z = np.array(fronts) / a
    ref = np.interp(T, dam_break.MARTIN_MOYCE_T, dam_break.MARTIN_MOYCE_Z)
    late = (T > 1.0) & (T < 3.0)
    assert late.sum() >= 5
    # One cell: at 6 cells per column width the surge's tip is under a cell high once T > 1, so
    # the level set locates the front to about a cell, h / a = 1/6 in Z (measured: 0.045).
    tol = s.h / a
    assert np.all(np.abs(Z[late] - ref[late]) <= tol), np.c_[T[late], Z[late], ref[late]]


def test_pool_run_writes_the_water_mesh_and_stats(tmp_path):
    scene = scenes.build_water("pool", 0.4)
    out = tmp_path / "pool"
    stats = water.run_water(scene, out, frames=4, levelset=True)
    assert (out / "levelset" / "0003.npz").exists()
    saved = json.loads((out / "stats.json").read_text())
    assert saved["frames"] == stats["frames"] and len(saved["frames"]) == 4
    for f in saved["frames"][1:]:
        assert {"water_volume", "max_divergence", "pressure_iterations", "substeps"} <= set(f)
        assert f["substeps"] >= 1 and f["converged"] and f["max_divergence"] <= 1e-4
    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Water"))
    assert mesh and len(mesh.GetPointsAttr().GetTimeSamples()) == 4
    pts = np.asarray(mesh.GetPointsAttr().Get(3))
    assert len(pts) > 100 and pts[:, 1].max() < 1.2
    assert stage.GetPrimAtPath("/World/Body")
