"""The built-in water scenes as scene files (kdsm/scenes/files: pool, dam-break, bear-water)
give what the Python builders they replaced gave. Each reference below is that builder's
code as it was (commit 600e01d), kept here, apart from the files, as the check; and the
[[water.solids]] a file describes, checked against numpy written here."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kdsm import scenes, water
from kdsm.cli import main
from kdsm.water import Solid, WaterScene, box_phi, cell_centers, mesh_solid
from kdsm.water_solids import Ground, Sphere, sphere_mesh, union

CLOSED_TOP_OPEN = ("closed", "closed", "closed", "open", "closed", "closed")


def _same_grid(a: WaterScene, b: WaterScene) -> None:
    assert a.dims == b.dims and a.h == b.h and tuple(a.origin) == tuple(b.origin) and tuple(a.walls) == tuple(b.walls)
    assert a.frames == b.frames and a.fps == b.fps
    np.testing.assert_array_equal(a.phi, b.phi)


def _without_times(frames):
    return [{k: v for k, v in f.items() if k != "time_s"} for f in frames]


# --- dam-break: water alone -------------------------------------------------------------------

def old_dam_break(a: float = 0.2, cells_per_a: int = 10, fps: float = 60.0, duration: float = 0.5) -> WaterScene:
    h = a / cells_per_a
    dims = (5 * cells_per_a, int(round(2.5 * cells_per_a)), 3)
    c = cell_centers(dims, h, (0.0, 0.0, 0.0))
    phi = box_phi(c, (-1.0, -1.0, -1.0), (a, 2 * a, 10.0))
    return WaterScene(name="dam-break", dims=dims, h=h, origin=(0.0, 0.0, 0.0), walls=("closed",) * 6, phi=phi,
                      frames=int(round(duration * fps)) + 1, fps=fps, params=dict(volume_correction=False))


@pytest.mark.parametrize("cells_per_a", [10, 4])
def test_dam_break_file_is_the_builder_it_replaced(cells_per_a):
    from kdsm.scenes import dam_break

    old = old_dam_break(cells_per_a=cells_per_a, duration=0.05)
    new = dam_break.build(cells_per_a=cells_per_a, duration=0.05)
    _same_grid(old, new)
    # The builder left max_substeps at the solver's default, 64; the file says it.
    assert new.params == {**old.params, "max_substeps": 64} and new.sources == () and new.solids is None
    a, b = water.simulate(old, 3), water.simulate(new, 3)
    assert _without_times(a) == _without_times(b)


def test_dam_break_demo_runs_from_its_file(tmp_path):
    out = tmp_path / "db"
    assert main(["demo", "dam-break", "--frames", "2", "--no-preview", "--out", str(out)]) == 0
    assert (out / "scene.usdc").exists() and (out / "checkpoint.npz").exists()


# --- pool: the ball and the bear without fur --------------------------------------------------

BALL_R, BALL_Z, BALL_Y0, BALL_REST = 0.18, 2.6, 1.0, 0.4


def _ball(t: float) -> tuple[float, float]:
    y = BALL_Y0 - 0.5 * 9.81 * t * t
    if y <= BALL_REST:
        return BALL_REST, 0.0
    return y, -9.81 * t


def old_pool(scale: float = 1.0, frames: int = 72) -> WaterScene:
    from kdsm.kinematic import skin_body

    h = 0.05 / scale
    origin = (-0.8, 0.0, -1.3)
    dims = (int(round(1.6 / h)), int(round(1.2 / h)), int(round(4.6 / h)))
    c = cell_centers(dims, h, origin)
    phi = c[:, 1] - 0.45
    bear = scenes.build("bear", scale=0.002).body
    tri = np.ascontiguousarray(bear.triangles, np.uint32)
    sv, st = sphere_mesh(BALL_R)

    def body_at(f: int) -> np.ndarray:
        return np.asarray(skin_body(bear, int(np.clip(f - 24, 0, bear.frame_count - 1))), np.float32)

    def solids(f: int) -> Solid:
        y, vy = _ball(f / 24.0)
        ball_phi = np.linalg.norm(c - [0.0, y, BALL_Z], axis=1) - BALL_R
        s = mesh_solid(c, body_at(f), tri, body_at(f - 1) if f > 0 else None, 24.0, 2.5 * h)
        in_ball = ball_phi < s.phi
        s.phi = np.minimum(s.phi, ball_phi)
        s.velocity[in_ball | (ball_phi < 2.5 * h)] = [0.0, vy, 0.0]
        s.vertices = np.concatenate([s.vertices, sv + np.array([0.0, y, BALL_Z], np.float32)])
        s.triangles = np.concatenate([tri, st + len(bear.rest_vertices)]).astype(np.uint32)
        return s

    return WaterScene(name="pool", dims=dims, h=h, origin=origin, walls=CLOSED_TOP_OPEN, phi=phi, frames=frames,
                      fps=24.0, solids=solids, params=dict(max_substeps=16, volume_correction=True))


def test_pool_file_is_the_builder_it_replaced():
    old, new = old_pool(scale=0.4), scenes.build_water("pool", 0.4)
    _same_grid(old, new)
    assert new.params == old.params
    for f in (0, 5, 9, 30, 71):
        a, b = old.solids(f), new.solids(f)
        # The bear exactly (its mesh, and its distance near it: further out the file's run
        # gives the distance to its box, all the solver reads there), the ball at the keyed
        # heights (6 decimals) of the free fall.
        np.testing.assert_array_equal(a.vertices[:len(a.vertices) - 258], b.vertices[:len(b.vertices) - 258])
        np.testing.assert_array_equal(a.triangles, b.triangles)
        assert np.abs(a.vertices - b.vertices).max() < 1e-6
        near = np.abs(a.phi) < 2.5 * new.h
        assert np.abs(a.phi[near] - b.phi[near]).max() < 1e-6 and (np.sign(a.phi) == np.sign(b.phi)).all()
        # The ball's velocity is its keys' slope over the frame (the builder's: g t at its end).
        ball = np.abs(np.linalg.norm(cell_centers(new.dims, new.h, new.origin) - [0.0, _ball(f / 24)[0], BALL_Z],
                                     axis=1) - BALL_R) < new.h
        dt = 1 / 24
        y0, y1 = _ball(max(f - 1, 0) * dt)[0], _ball(f * dt)[0]
        expect = 0.0 if f == 0 else (y1 - y0) / dt
        if f <= 9:  # later the trotting bear comes near the ball
            assert np.abs(b.velocity[ball, 1] - expect).max() < 1e-3, f
        # Beyond the band round each solid the water sees no solid velocity (the builder gave
        # the ball's wherever the ball was nearer than the bear).
        far = b.phi > 2.5 * new.h
        assert (b.velocity[far] == 0).all()
    # Both runs over the first frames (the ball still falls through air): the same water up to
    # frame 1, then within 1e-5 (the substeps' CFL sees the ball's velocity; measured 1e-6).
    va = [s["water_volume"] for s in water.simulate(old, 3)]
    vb = [s["water_volume"] for s in water.simulate(new, 3)]
    assert va[:2] == vb[:2] and abs(va[2] - vb[2]) < 1e-5 * va[2], (va, vb)


def test_pool_demo_runs_from_its_file(tmp_path):
    out = tmp_path / "pool"
    assert main(["demo", "pool", "--frames", "2", "--no-preview", "--scale", "0.4", "--out", str(out)]) == 0
    assert (out / "scene.usdc").exists()


# --- bear-water: the bear walking out of the pool up the bank ---------------------------------

WATER_LEVEL, BANK, FLOOR = 0.3, (0.0, 2.4), (-0.5, 0.45)
LO, HI = (-0.6, -0.6, -1.3), (0.6, 1.6, 4.2)


def old_ground(z):
    s = np.clip((np.asarray(z, float) - BANK[0]) / (BANK[1] - BANK[0]), 0.0, 1.0)
    return FLOOR[0] + (FLOOR[1] - FLOOR[0]) * s


def old_walk_out(frames: int):
    from kdsm.scenes import bear
    from kdsm.scenes.skeleton import rotation

    rot, trans = bear.animation(frames)
    z = bear.SPEED * np.arange(frames) / bear.FPS
    front, back = old_ground(z + 0.46), old_ground(z - 0.46)
    root = bear.JOINTS.index("root")
    trans[:, root, 1] += 0.5 * (front + back)
    rot[:, root] = rotation("x", -np.arctan2(front - back, 0.92)) @ rot[:, root]
    return rot, trans


def old_ground_solid(centers):
    slope = (FLOOR[1] - FLOOR[0]) / (BANK[1] - BANK[0])
    on_slope = (centers[:, 2] > BANK[0]) & (centers[:, 2] < BANK[1])
    phi = (centers[:, 1] - old_ground(centers[:, 2])) / np.where(on_slope, np.sqrt(1 + slope * slope), 1.0)
    return Solid(phi, np.zeros((len(centers), 3)))


def test_bear_water_file_is_the_builder_it_replaced():
    from kdsm import dynamics
    from kdsm.coupling import CouplingParams
    from kdsm.scenes import bear, bear_blendshape

    scale, grid_scale, frames = 0.0005, 0.5, 3
    new = scenes.build_coupled("bear-water", scale=scale, grid_scale=grid_scale, frames=frames)
    h = 0.05 / grid_scale
    dims = tuple(int(round((HI[a] - LO[a]) / h)) for a in range(3))
    c = cell_centers(dims, h, LO)
    old = WaterScene(name="bear-water", dims=dims, h=h, origin=LO, walls=CLOSED_TOP_OPEN, phi=c[:, 1] - WATER_LEVEL,
                     frames=frames, fps=bear.FPS, params=dict(max_substeps=16, volume_correction=True))
    _same_grid(old, new.water)
    assert new.water.params == old.params
    ground, solid = old_ground_solid(c), new.water.solids(0)
    np.testing.assert_array_equal(ground.phi, solid.phi)
    np.testing.assert_array_equal(ground.velocity, solid.velocity)
    assert new.coupling == CouplingParams(hairs_per_strand=1.0 / scale, start_soaked=True)
    assert new.mode == "dynamic-mesh+strands"
    # The body and its fur: the bear walking out, at the same counts.
    spec = bear.build(scale=scale, seed=0, frames=frames, motion=old_walk_out)
    np.testing.assert_array_equal(spec.body.joint_world, new.spec.body.joint_world)
    np.testing.assert_array_equal(spec.groom.points, new.spec.groom.points)
    # The stage settings: the dynamics as the builder's (the engine's defaults filled in) and
    # bear-blendshape's styles.
    extras = {"dynamics": {"mode": "dynamic-mesh", "modes": ("dynamic-mesh", "dynamic-mesh+strands"),
                           "mesh": {"density": 800.0, "preroll": 6}, "max_active": 300}}
    # (Beside them the file's body declares every dynamic mode runnable and no blend.)
    a, b = dynamics.config(extras, new.mode), dynamics.config(new.spec.body.extras, new.mode)
    assert {k: v for k, v in a.items() if k != "modes"} == {k: v for k, v in b.items() if k not in ("modes", "blend")}
    assert b["blend"] is None and set(a["modes"]) <= set(b["modes"])
    mesh = new.spec.body.extras["dynamics"]["mesh"]
    assert mesh == {**dynamics.MESH_DEFAULTS, "density": 800.0, "preroll": 6}
    assert new.spec.body.extras["styles"]["makers"] == bear_blendshape.styles()["makers"]


# --- [[water.solids]] against numpy -----------------------------------------------------------

def test_a_keyed_sphere_moves_linearly_between_keys_with_the_keys_slope():
    s = Sphere(0.1, ((0.5, (0.0, 1.0, 0.0)), (1.0, (0.0, 0.0, 2.0)), (2.0, (1.0, 0.0, 2.0))))
    for t, p, v in ((0.0, (0, 1, 0), (0, 0, 0)), (0.5, (0, 1, 0), (0, 0, 0)), (0.75, (0, 0.5, 1), (0, -2, 4)),
                    (1.0, (0, 0, 2), (0, -2, 4)), (1.5, (0.5, 0, 2), (1, 0, 0)), (3.0, (1, 0, 2), (0, 0, 0))):
        pos, vel = s.at(t)
        assert np.allclose(pos, p, atol=1e-15) and np.allclose(vel, v, atol=1e-12), (t, pos, vel)
    c = cell_centers((8, 8, 8), 0.05, (-0.2, 0.6, -0.2))
    so = s.solid(c, 0.0, 0.05)
    np.testing.assert_array_equal(so.phi, np.sqrt(((c - [0.0, 1.0, 0.0]) ** 2).sum(axis=1)) - 0.1)


def test_ground_follows_its_profile_and_the_union_takes_the_nearest_solid():
    g = Ground(((0.0, 0.0), (1.0, 1.0), (3.0, 0.0)))
    z = np.array([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(g.height(z), [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0], atol=1e-15)
    c = np.array([[0.0, 2.0, -1.0], [0.0, 1.5, 0.5], [0.0, 0.5, 2.0]])
    np.testing.assert_allclose(g.solid(c).phi, [2.0, 1.0 / np.sqrt(2), 0.0 / np.sqrt(1.25)], atol=1e-15)
    a = Solid(np.array([1.0, -1.0, 0.5]), np.array([[1.0, 0, 0]] * 3))
    b = Solid(np.array([0.5, 0.0, 2.0]), np.array([[0, 2.0, 0]] * 3))
    u = union([a, None, b])
    np.testing.assert_array_equal(u.phi, [0.5, -1.0, 0.5])
    np.testing.assert_array_equal(u.velocity, [[0, 2.0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    assert union([None]) is None
