"""Hair–water coupling through the bindings and a tiny coupled run: porosity integrates to
the hair volume, the hair drag only takes kinetic energy from the water and shrinks the
relative velocity, k = 0 reproduces the uncoupled water exactly, the wetness follows its
absorption and drip/dry laws, and a coupled run directory has its prims, primvars and stats."""
import json

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from kdsm import _core, coupling, water
from kdsm.errors import KdsmError
from meshcheck import hair_signed_distances

CLOSED = ["closed"] * 6
TETS = np.array([[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]], np.uint32)


def box_kdsm(lo, hi, jitter=0.0, seed=0):
    """A box split into five tets (corners jittered by up to `jitter` m)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    bits = np.array([[(i & 1), (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], float)
    v = lo + bits * (hi - lo)
    v += np.random.default_rng(seed).uniform(-jitter, jitter, v.shape)
    return np.ascontiguousarray(v, np.float32)


def random_hair(lo, hi, strands=60, per=8, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    roots = rng.uniform(lo, hi, (strands, 1, 3))
    steps = rng.normal(0, 0.01, (strands, per, 3))
    steps[:, 0] = 0
    pts = (roots + np.cumsum(steps, axis=1)).reshape(-1, 3).astype(np.float32)
    offsets = (np.arange(strands + 1) * per).astype(np.uint32)
    radius = rng.uniform(2e-4, 6e-4, strands * per).astype(np.float32)
    return pts, offsets, radius


def tet_volumes(v, t):
    e = v[t[:, 1:]].astype(np.float64) - v[t[:, :1]]
    return np.abs(np.linalg.det(e)) / 6.0


def test_porosity_integrates_to_the_total_hair_volume():
    v = box_kdsm((0, 0, 0), (0.4, 0.3, 0.5), jitter=0.03)
    pts, off, r = random_hair((0.05, 0.05, 0.05), (0.35, 0.25, 0.45))
    n = 40.0
    por, vol = _core.hair_porosity(v, TETS, pts, off, r, n)
    seg = np.linalg.norm(np.diff(pts.astype(np.float64), axis=0), axis=1)
    rm = 0.5 * (r[1:].astype(np.float64) + r[:-1])
    inner = np.ones(len(seg), bool)
    inner[off[1:-1].astype(np.int64) - 1] = False  # the step from a strand's tip to the next root
    expect = float((n * seg * np.pi * rm * rm)[inner].sum())
    assert abs(float((por * tet_volumes(v, TETS)).sum()) - expect) <= 1e-10 * expect
    assert abs(float(vol.sum()) - expect) <= 1e-10 * expect
    # Twice the hairs, twice the porosity; no hair, none.
    por2, _ = _core.hair_porosity(v, TETS, pts, off, r, 2 * n)
    np.testing.assert_allclose(por2, 2 * por, rtol=1e-12)
    assert not _core.hair_porosity(v, TETS, pts, off, np.zeros_like(r), n)[0].any()
    # A tet hint per segment (right or wrong) only shortens the search.
    hint = (np.arange(len(pts)) % len(TETS)).astype(np.uint32)
    args = ((4, 4, 4), 0.1, (0.0, 0.0, 0.0), v, TETS, pts, off, r, n, np.zeros((8, 3)), 1.0)
    np.testing.assert_allclose(_core.hair_water_drag(*args, hint)["porosity"], por, rtol=1e-12)
    with pytest.raises(ValueError, match="hint"):
        _core.hair_water_drag(*args, np.full(len(pts), 9, np.uint32))


def full_box(dims=(8, 8, 8), h=0.05):
    """A closed box full of water (no free surface), no gravity, and a divergence-free swirl."""
    c = water.cell_centers(dims, h, (0, 0, 0))
    sim = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), np.full(len(c), -1.0), CLOSED, gravity=[0.0, 0.0, 0.0],
                         particles=False)
    nx, ny, nz = dims
    mid = 0.5 * h * np.array(dims)
    # u = -(y - cy) on x faces, v = (x - cx) on y faces: a solid-body swirl about z, zero on the walls' normals.
    xf = np.array([[(i * h, (j + 0.5) * h) for i in range(nx + 1)] for j in range(ny)])
    yf = np.array([[((i + 0.5) * h, j * h) for i in range(nx)] for j in range(ny + 1)])
    u = np.broadcast_to(-(xf[..., 1] - mid[1]) * (np.arange(nx + 1) % nx != 0), (nz, ny, nx + 1)).ravel()
    vv = np.broadcast_to((yf[..., 0] - mid[0]) * (np.arange(ny + 1)[:, None] % ny != 0), (nz, ny + 1, nx)).ravel()
    sim.set_velocity(np.ascontiguousarray(u, float), np.ascontiguousarray(vv, float),
                     np.zeros((nz + 1) * ny * nx))
    return sim, dims, h


def kinetic(sim):
    return float((sim.cell_velocity() ** 2).sum())


def test_hair_drag_only_takes_kinetic_energy_and_shrinks_the_relative_velocity():
    sim, dims, h = full_box()
    free, _, _ = full_box()
    v = box_kdsm((0, 0, 0), (0.4, 0.4, 0.4))
    pts, off, r = random_hair((0.02, 0.02, 0.02), (0.38, 0.38, 0.38), strands=200)
    still = np.zeros((8, 3))
    d = _core.hair_water_drag(dims, h, (0.0, 0.0, 0.0), v, TETS, pts, off, r, 50.0, still, 1000.0)
    assert d["drag_cells"] == int(np.prod(dims)) and (d["drag_k"] > 0).all()
    assert not d["drag_target"].any()  # still hair: the drag pulls toward rest
    sim.set_forcing(drag_k=d["drag_k"], drag_target=d["drag_target"])
    e, e_free = kinetic(sim), kinetic(free)
    assert e > 0
    for _ in range(6):
        sim.step(1 / 96)
        free.step(1 / 96)
        e1, f1 = kinetic(sim), kinetic(free)
        assert e1 < e, "the hair's drag added kinetic energy"
        assert e1 < f1, "the coupled water kept more energy than the free one"
        e, e_free = e1, f1
    # The hair moving: the water's velocity relative to it shrinks, frame after frame.
    sim2, _, _ = full_box()
    moving = np.tile([0.0, 0.0, 0.3], (8, 1))
    d2 = _core.hair_water_drag(dims, h, (0.0, 0.0, 0.0), v, TETS, pts, off, r, 50.0, moving, 1000.0)
    np.testing.assert_allclose(d2["drag_target"], np.tile([0.0, 0.0, 0.3], (len(d2["drag_k"]), 1)), atol=1e-12)
    sim2.set_forcing(drag_k=d2["drag_k"], drag_target=d2["drag_target"])
    rel = np.linalg.norm(sim2.cell_velocity() - [0, 0, 0.3], axis=1).mean()
    for _ in range(6):
        sim2.step(1 / 96)
        r1 = np.linalg.norm(sim2.cell_velocity() - [0, 0, 0.3], axis=1).mean()
        assert r1 < rel
        rel = r1


def test_zero_drag_reproduces_the_uncoupled_water_exactly():
    dims, h = (10, 12, 8), 0.05
    c = water.cell_centers(dims, h, (0, 0, 0))
    phi = c[:, 1] - (0.25 + 0.15 * (c[:, 0] - 0.25))  # a tilted surface: it sloshes
    walls = ["closed", "closed", "closed", "open", "closed", "closed"]
    a = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), phi, walls)
    b = _core.WaterSim(dims, h, (0.0, 0.0, 0.0), phi, walls)
    v = box_kdsm((0.05, 0.0, 0.05), (0.45, 0.5, 0.35))
    pts, off, r = random_hair((0.1, 0.05, 0.1), (0.4, 0.4, 0.3))
    for f in range(4):
        vel = np.random.default_rng(f).normal(0, 0.2, (8, 3))
        d = _core.hair_water_drag(dims, h, (0.0, 0.0, 0.0), v, TETS, pts, off, r, 50.0, vel, 0.0)
        assert d["drag_cells"] == 0 and not d["drag_k"].any()
        b.set_forcing(drag_k=d["drag_k"], drag_target=d["drag_target"])
        a.advance(1 / 24)
        b.advance(1 / 24)
        assert np.array_equal(a.phi(), b.phi())
        assert np.array_equal(a.cell_velocity(), b.cell_velocity())
    # And k > 0 does change it.
    d = _core.hair_water_drag(dims, h, (0.0, 0.0, 0.0), v, TETS, pts, off, r, 50.0, np.zeros((8, 3)), 1e4)
    b.set_forcing(drag_k=d["drag_k"], drag_target=d["drag_target"])
    a.advance(1 / 24)
    b.advance(1 / 24)
    assert not np.array_equal(a.cell_velocity(), b.cell_velocity())


def one_strand(n=5):
    pts = np.zeros((n, 3), np.float32)
    pts[:, 1] = np.arange(n) * 0.01
    return pts, np.array([0, n], np.uint32)


def test_submerged_wetness_follows_the_absorption_law():
    pts, off = one_strand()
    w0 = np.array([0.0, 0.2, 0.5, 0.9, 1.0])
    w = w0.copy()
    a, dt = 3.0, 1 / 24
    for _ in range(10):
        w = _core.wetness_step(w, np.full(5, -0.1), pts, off, dt, a, 0.6, 1.5, 0.02, 0.0)
    np.testing.assert_allclose(w, 1 - (1 - w0) * np.exp(-a * 10 * dt), rtol=0, atol=1e-12)


def drip_dry(w, retention, drip, dry, t, steps=20000):
    """dw/dt = -drip (w - r)+ - dry w, by RK4 (the law, integrated independently)."""
    f = lambda x: -drip * np.maximum(x - retention, 0) - dry * x  # noqa: E731
    hh = t / steps
    for _ in range(steps):
        k1 = f(w)
        k2 = f(w + 0.5 * hh * k1)
        k3 = f(w + 0.5 * hh * k2)
        k4 = f(w + hh * k3)
        w = w + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return w


def test_retained_wetness_drips_to_the_retention_level_and_dries():
    pts, off = one_strand()
    w0 = np.array([1.0, 0.8, 0.61, 0.4, 0.1])
    r, drip, dry, dt = 0.6, 2.0, 0.1, 1 / 24
    w = w0.copy()
    for _ in range(48):
        w = _core.wetness_step(w, np.full(5, 0.1), pts, off, dt, 5.0, r, drip, dry, 0.0)
    np.testing.assert_allclose(w, drip_dry(w0, r, drip, dry, 48 * dt), atol=1e-8)
    # Without drying the drip stops at the retention level: the hair keeps that much water.
    w = np.array([1.0, 0.9])
    for _ in range(240):
        w = _core.wetness_step(w, np.full(2, 0.1), pts[:2], np.array([0, 2], np.uint32), dt, 5.0, r, drip, 0.0, 0.0)
    np.testing.assert_allclose(w, r, atol=1e-8)
    assert (w >= r).all()


def test_wetness_spreads_along_the_strand_keeping_its_sum():
    pts, off = one_strand(6)
    w = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    phi = np.array([1.0, 1.0, -1.0, 1.0, 1.0, 1.0])
    out = _core.wetness_step(w, phi, pts, off, 1 / 24, 0.0, 1.0, 0.0, 0.0, 1e-3)
    assert abs(out.sum() - 1.0) < 1e-12 and out[1] > 0 and out[3] > 0 and out[0] == 0 and out.max() == out[2]


def test_the_look_is_dry_under_water_and_follows_the_wetness_out_of_it():
    look = np.array([0.3, 0.3])
    out = _core.wetness_look(look, np.array([1.0, 1.0]), np.array([-1.0, 1.0]), np.array([4.0]), 0.1)
    np.testing.assert_allclose(out, [0.3 * np.exp(-0.4), 1 - 0.7 * np.exp(-0.4)], atol=1e-12)


def test_bad_coupling_input_names_the_field():
    with pytest.raises(KdsmError, match="coupling.retention"):
        coupling.CouplingParams(retention=1.5).check()
    with pytest.raises(KdsmError, match="coupling.drag_k"):
        coupling.CouplingParams(drag_k=-1).check()
    pts, off = one_strand()
    with pytest.raises(ValueError, match="retention"):
        _core.wetness_step(np.zeros(5), np.zeros(5), pts, off, 0.04, 1.0, 2.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="node_velocity"):
        v = box_kdsm((0, 0, 0), (1, 1, 1))
        _core.hair_water_drag((2, 2, 2), 0.5, (0.0, 0.0, 0.0), v, TETS, pts, off, np.zeros(5, np.float32), 1.0,
                              np.zeros((3, 3)), 1.0)


def tiny_bear_water():
    from kdsm import scenes

    scene = scenes.build_coupled("bear-water", scale=0.0005, grid_scale=0.5, frames=3)
    # A clumped "sagged" style instead of the settled one keeps the test fast.
    scene.spec.body.extras["styles"]["makers"]["sagged"] = {"maker": "clump", "knot": 0.5, "count": 40,
                                                            "render": {"colour": (0.22, 0.15, 0.10)}}
    return scene


def test_a_tiny_coupled_run_writes_hair_water_and_stats(tmp_path):
    scene = tiny_bear_water()
    out = tmp_path / "bw"
    stats = coupling.run_coupled(scene, out)
    assert {"run.json", "rest.usdc", "scene.usdc", "stats.json", "checkpoint.npz"} <= {p.name for p in out.iterdir()}
    assert sorted(p.name for p in (out / "frames").glob("*.usdc")) == ["0000.usdc", "0000.velocities.usdc",
                                                                       "0001.usdc", "0001.velocities.usdc",
                                                                       "0002.usdc", "0002.velocities.usdc"]
    on_disk = json.loads((out / "stats.json").read_text())
    assert len(on_disk["frames"]) == 3 and on_disk["frames"][-1]["frame"] == 2
    for f in on_disk["frames"]:
        for key in ("wet_particles", "active_strands", "water_volume", "drag_cells", "hair_s", "water_s"):
            assert key in f
        assert set(f["time_s"]) == {"hair", "water"}
        assert "styles" in f["time_s"]["hair"] and "water" in f["time_s"]["water"]
        assert f["water_volume"] > 0 and f["drag_cells"] > 0
    # The bear stands chest-deep: its soaked fur counts as wet from the first frame.
    assert on_disk["frames"][0]["wet_particles"] > 0.3 * stats["counts"]["particles"]
    # Strands at the water surface are activated for individual simulation, up to the cap.
    cap = scene.spec.body.extras["dynamics"]["max_active"]
    assert all(0 < f["active_strands"] <= cap for f in on_disk["frames"][1:])
    assert on_disk["frames"][0]["active_strands"] == 0
    stage = Usd.Stage.Open(str(out / "scene.usdc"))
    for p in ("/World/Hair", "/World/Water", "/World/Body"):
        assert stage.GetPrimAtPath(p).IsValid(), p
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Hair"))
    api = UsdGeom.PrimvarsAPI(curves)
    n = stats["counts"]["particles"]
    for f, fs in enumerate(on_disk["frames"]):
        wet = np.asarray(api.GetPrimvar("wetness").Get(f))
        assert wet.shape == (n,) and wet.min() >= 0 and wet.max() <= 1
        assert int((wet > scene.coupling.wet_threshold).sum()) == fs["wet_particles"]
        colour = np.asarray(api.GetPrimvar("displayColor").Get(f))
        assert colour.shape == (n, 3) and colour.min() >= 0 and colour.max() <= 1
        assert len(stage.GetPrimAtPath("/World/Water").GetAttribute("points").Get(f)) > 0
        hair = np.asarray(curves.GetPointsAttr().Get(f))
        assert hair.shape == (n, 3) and np.isfinite(hair).all()


def test_the_dry_run_has_no_wet_hair_no_water_and_no_active_strand(tmp_path):
    stats = coupling.run_coupled(tiny_bear_water(), tmp_path / "dry", frames=2, water=False)
    assert all(f["wet_particles"] == 0 and f["water_s"] == 0 and f["active_strands"] == 0 for f in stats["frames"])


def test_a_triggered_strand_is_simulated_and_an_untriggered_one_is_not():
    from kdsm.dynamics import DEFAULTS, DynamicHair
    from kdsm.groom import Groom

    n = 6
    pts = np.zeros((2 * n, 3), np.float32)
    pts[:n, 0] = pts[n:, 0] = np.arange(n) * 0.01  # horizontal: a simulated one bends under gravity
    pts[n:, 2] = 0.1
    groom = Groom(pts, np.array([0, n, 2 * n], np.uint32), np.zeros(2, np.uint32), np.zeros((2, 3), np.float32),
                  np.full(2 * n, 1e-3, np.float32))
    hair = DynamicHair(groom, {**DEFAULTS, "max_active": 2, "contact_margin": -1.0}, pts)
    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32))
    hair.sim.set_triggered(np.array([False, True]))
    out, rep = hair.step(1, pts, 1 / 24, *empty, 0.0)
    assert rep["active_strands"] == 1
    assert np.array_equal(out[:n], pts[:n]) and not np.array_equal(out[n:], pts[n:])  # it sags
    with pytest.raises(ValueError, match="strands"):
        hair.sim.set_triggered(np.array([True]))


def test_the_body_solid_near_the_body_equals_the_full_mesh_solid():
    from kdsm.water_solids import sphere_mesh

    v, t = sphere_mesh(0.2)
    c = water.cell_centers((12, 12, 12), 0.05, (-0.3, -0.3, -0.3))
    prev = v - np.float32(0.01)
    full = water.mesh_solid(c, v + 0.05, t, prev + 0.05, 24.0, 0.125)
    part = coupling.body_solid(c, v + 0.05, t, prev + 0.05, 24.0, 0.125, 0.05)
    near = np.abs(full.phi) < 0.2
    assert near.sum() > 100
    np.testing.assert_array_equal(part.phi[near], full.phi[near])
    np.testing.assert_array_equal(part.velocity, full.velocity)
    assert (np.sign(part.phi) == np.sign(full.phi)).all() and (part.phi <= full.phi + 1e-6).all()


@pytest.fixture(scope="module")
def coupled_frames():
    """Three frames of the tiny coupled bear, and of the same run with the hair's drag on the
    water off (k = 0: the uncoupled water), with what each frame put on the dynamic KDSM."""
    import dataclasses

    out = {}
    for name, drag_k in (("coupled", None), ("uncoupled", 0.0)):
        scene = tiny_bear_water()
        if drag_k is not None:
            scene = dataclasses.replace(scene, coupling=dataclasses.replace(scene.coupling, drag_k=drag_k))
        run = coupling.CoupledRun(scene)
        frames = []
        triggered = np.zeros(run.groom.strand_count, bool)
        for f in range(3):
            triggered = triggered | run.touching  # the strands simulated so far (they return slowly)
            r = run.step(f)
            frames.append({"hair": r["hair"].copy(), "body": r["body"].copy(), "stats": r["stats"],
                           "triggered": triggered.copy(), "wetness": run.wetness.copy(), "phi_hair": run.phi_hair.copy(),
                           "water_mass": run.mesh_inputs[0].copy()})
        out[name] = (run, frames)
    return out


def _strand_length_errors(hair, groom):
    """(S,) largest |segment − groom rest length| / rest length of each strand, in f64."""
    rest = groom.rest_lengths().astype(np.float64)
    seg = np.zeros(len(hair))
    seg[1:] = np.linalg.norm(np.diff(hair.astype(np.float64), axis=0), axis=1)
    err = np.zeros(len(hair))
    m = rest > 0
    err[m] = np.abs(seg[m] - rest[m]) / rest[m]
    return np.maximum.reduceat(err, groom.strand_offsets[:-1].astype(np.int64)), rest


def test_coupled_hair_keeps_its_lengths_and_stays_outside_the_body(coupled_frames):
    run, frames = coupled_frames["coupled"]
    g = run.groom
    for f, fr in enumerate(frames):
        err, rest = _strand_length_errors(fr["hair"], g)
        # f32 rounding: 4 ulps of the largest coordinate (1.2 m) over the shortest segment
        # (2.1 mm): 2.3e-4 (measured: 2.2e-5) on every strand the run has not simulated.
        tol = 4.0 * float(np.spacing(np.float32(np.abs(fr["hair"]).max()))) / float(rest[rest > 0].min())
        kinematic = ~fr["triggered"]
        assert kinematic.sum() > 0.5 * g.strand_count
        assert err[kinematic].max() <= tol, (f, err[kinematic].max(), tol)
        # Outside the body by the mesh itself (tests/meshcheck.py): roots on the skin to f32
        # rounding of 1 m coordinates, nothing deeper than 1e-6 m (~8 ulps).
        d = hair_signed_distances(fr["body"], run.body.triangles, fr["hair"], g.strand_offsets, root_tolerance=1e-6)
        assert d.min() >= -1e-6, (f, d.min())
    assert any(fr["triggered"].any() for fr in frames), "some strands are simulated: the split above means something"


def test_the_strands_a_coupled_run_simulates_keep_their_lengths(coupled_frames):
    # The strand solver pushes a particle out over the sphere of its rest length around the
    # previous one (docs/design.md §3.6); pushing it along the normal after the lengths were
    # restored left these strands up to 28 % off (the moving body caught them 2 cm deep).
    run, frames = coupled_frames["coupled"]
    for f, fr in enumerate(frames[1:], 1):
        err, _ = _strand_length_errors(fr["hair"], run.groom)
        assert err[fr["triggered"]].max() <= 1e-3, (f, err[fr["triggered"]].max())


def test_coupled_water_volume_stays_near_the_uncoupled_run(coupled_frames):
    # The hair's drag only pulls the water toward the hair velocity, and the projection keeps
    # that flow divergence-free, so the two runs' volumes part only by the level set's
    # discretisation of their different flows: a tank at rest keeps 1e-3 over 100 steps
    # (1e-5 a step); bound 1e-4 a frame (measured: 8e-6 at frame 1, 2.2e-5 at frame 2).
    coupled = [fr["stats"]["water_volume"] for fr in coupled_frames["coupled"][1]]
    uncoupled = [fr["stats"]["water_volume"] for fr in coupled_frames["uncoupled"][1]]
    assert coupled[0] == uncoupled[0] > 0
    for f, (a, b) in enumerate(zip(coupled, uncoupled)):
        assert abs(a - b) <= 1e-4 * f * b, (f, a, b)
    assert coupled_frames["coupled"][1][-1]["stats"]["drag_cells"] > 0  # the drag did act


def test_the_water_mass_on_the_dynamic_kdsm_follows_each_vertexs_wet_hair(coupled_frames):
    # Per vertex v: water_ratio x mass_v x share_v, where share_v is the embedding-weighted mean
    # of the retained wetness (wetness out of the water) of the particles in v's tets.
    run, frames = coupled_frames["coupled"]
    emb, tets = run.embedding, run.kdsm.tets.astype(np.int64)
    w = np.asarray(emb.bary, np.float64)
    w4 = np.c_[w, 1.0 - w.sum(axis=1)]  # (P,4)
    corners = tets[np.asarray(emb.tet, np.int64)]  # (P,4)
    mass = run.mesh.mass
    for f, fr in enumerate(frames):
        retained = fr["wetness"] * (fr["phi_hair"] >= 0)
        num = np.zeros(run.kdsm.vertex_count)
        den = np.zeros(run.kdsm.vertex_count)
        np.add.at(num, corners.ravel(), (w4 * retained[:, None]).ravel())
        np.add.at(den, corners.ravel(), w4.ravel())
        share = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
        want = run.scene.coupling.water_ratio * mass * share
        got = fr["water_mass"]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-15 * mass.max(), err_msg=f"frame {f}")
        dry = num == 0
        assert (got[dry] == 0).all(), f"frame {f}: water mass on a vertex whose hair is dry"
        assert dry.any() and (~dry).any(), "both wet and dry vertices: the check above can fail"
