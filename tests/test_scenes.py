"""Procedural scenes: exact counts, closed manifold bodies, valid skinning, roots on the surface,
determinism."""
import numpy as np
import pytest

from kdsm import _core, scenes
from kdsm.scenes import bear, mohawk


@pytest.fixture(scope="module")
def mohawk_scene():
    return scenes.build("mohawk")


@pytest.fixture(scope="module")
def bear_scene():
    return scenes.build("bear", scale=0.01)


def both(mohawk_scene, bear_scene):
    return [mohawk_scene, bear_scene]


def test_names_and_unknown_name():
    assert scenes.names()[:2] == ["mohawk", "bear"]  # dynamic scenes follow
    with pytest.raises(KeyError, match="mohawk"):
        scenes.build("dragon")


def test_mohawk_counts_at_scale_one(mohawk_scene):
    g = mohawk_scene.groom
    assert g.strand_count == 1263
    assert g.particle_count == 15784
    assert g.strand_offsets[-1] == g.particle_count
    assert mohawk_scene.frames == 48 and mohawk_scene.body.frame_count == 48
    assert mohawk_scene.kdsm_cell_size > 0


def test_bear_count_formula(bear_scene):
    assert (bear.STRANDS, bear.PARTICLES) == (540_078, 20_885_989)
    g = bear_scene.groom
    assert g.strand_count == round(540_078 * 0.01)
    assert g.particle_count == round(20_885_989 * 0.01)
    assert bear_scene.body.frame_count == 48
    assert len(bear_scene.body.skeleton.names) == 20


def test_bodies_are_closed_manifold_and_sized(mohawk_scene, bear_scene):
    for spec, lo_tri, hi_tri in ((mohawk_scene, 5_000, 12_000), (bear_scene, 10_000, 40_000)):
        b = spec.body
        assert b.rest_vertices.dtype == np.float32 and b.triangles.dtype == np.uint32
        assert lo_tri <= b.triangles.shape[0] <= hi_tri
        assert _core.is_closed_manifold(b.triangles)
        assert len(np.unique(b.triangles)) == b.rest_vertices.shape[0]  # no unused vertices
    ext = lambda b: b.rest_vertices.max(0) - b.rest_vertices.min(0)
    assert 0.28 < ext(mohawk_scene.body)[1] < 0.4
    e = ext(bear_scene.body)
    assert 0.95 < e[1] < 1.2 and 1.9 < e[2] < 2.5


def test_skin_weights_and_bind_pose_lbs(mohawk_scene, bear_scene):
    for spec in both(mohawk_scene, bear_scene):
        b = spec.body
        w = b.skin_weights
        assert w.dtype == np.float32 and w.shape == (b.rest_vertices.shape[0], b.skeleton.joint_count)
        assert (w >= 0).all()
        np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-5)
        assert ((w > 0).sum(axis=1) <= 4).all()
        assert b.joint_world.dtype == np.float64
        assert b.joint_world.shape == (b.frame_count, b.skeleton.joint_count, 4, 4)
        parents = b.skeleton.parents
        assert all(p < j for j, p in enumerate(parents))
        # With joint_world = bind_world every skinning matrix is the identity.
        mats = b.skeleton.bind_world @ np.linalg.inv(b.skeleton.bind_world)
        v = np.c_[b.rest_vertices.astype(np.float64), np.ones(len(b.rest_vertices))]
        skinned = np.einsum("nj,jab,nb->na", w.astype(np.float64), mats, v)[:, :3]
        np.testing.assert_allclose(skinned, b.rest_vertices, atol=1e-6)
        # The animation actually moves the body.
        moved = np.einsum("nj,jab,nb->na", w.astype(np.float64), b.skinning_matrices(b.frame_count // 3), v)
        assert np.abs(moved[:, :3] - b.rest_vertices).max() > 0.01


def test_roots_lie_on_the_body_and_strands_are_well_formed(mohawk_scene, bear_scene):
    for spec in both(mohawk_scene, bear_scene):
        b, g = spec.body, spec.groom
        tri = b.triangles[g.root_triangle]
        v = b.rest_vertices
        bary = g.root_bary
        assert ((bary >= 0) & (bary <= 1)).all()
        np.testing.assert_allclose(bary.sum(axis=1), 1.0, atol=1e-6)
        roots = bary[:, 0, None] * v[tri[:, 0]] + bary[:, 1, None] * v[tri[:, 1]] + bary[:, 2, None] * v[tri[:, 2]]
        np.testing.assert_array_equal(g.points[g.strand_offsets[:-1]], roots)
        counts = np.diff(g.strand_offsets.astype(np.int64))
        assert (counts >= 2).all()
        assert g.widths.shape == (g.particle_count,) and (g.widths > 0).all()
        seg = g.rest_lengths()
        # Equal segment lengths within each strand.
        strand_of = np.repeat(np.arange(g.strand_count), counts)
        nonroot = seg > 0
        mean = np.bincount(strand_of[nonroot], seg[nonroot]) / (counts - 1)
        np.testing.assert_allclose(seg[nonroot], mean[strand_of[nonroot]], rtol=1e-3)


def test_mohawk_strip_stands_up_outside_the_head(mohawk_scene):
    b, g = mohawk_scene.body, mohawk_scene.groom
    roots = g.points[g.strand_offsets[:-1]]
    tips = g.points[g.strand_offsets[1:] - 1]
    # The mask is per vertex, so roots may reach one grid cell (12 mm) past its 26 mm half-width.
    assert (roots[:, 1] > 0.18).all() and (np.abs(roots[:, 0]) < 0.026 + 0.013).all()
    length = np.linalg.norm(tips - roots, axis=1)
    assert 0.07 < np.median(length) < 0.11
    assert ((tips - roots)[:, 1] > 0).mean() > 0.95
    phi = mohawk.solid().distance(g.points)
    nonroot = np.ones(g.particle_count, bool)
    nonroot[g.strand_offsets[:-1]] = False
    assert phi[nonroot].min() > -0.001


def test_bear_fur_stays_outside(bear_scene):
    g = bear_scene.groom
    phi = bear.solid().distance(g.points)
    nonroot = np.ones(g.particle_count, bool)
    nonroot[g.strand_offsets[:-1]] = False
    # The mesh is a piecewise-linear approximation of the solid: allow a few millimetres
    # and a tiny fraction in concave creases (leg/torso junctions).
    assert phi[nonroot].min() > -0.015
    assert (phi[nonroot] < -0.002).mean() < 0.002


@pytest.mark.parametrize("name,scale", [("mohawk", 0.3), ("bear", 0.005)])
def test_determinism(name, scale):
    a = scenes.build(name, scale=scale, seed=3)
    b = scenes.build(name, scale=scale, seed=3)
    c = scenes.build(name, scale=scale, seed=4)
    for x, y in ((a.body.rest_vertices, b.body.rest_vertices), (a.body.triangles, b.body.triangles),
                 (a.body.skin_weights, b.body.skin_weights), (a.body.joint_world, b.body.joint_world),
                 (a.groom.points, b.groom.points), (a.groom.strand_offsets, b.groom.strand_offsets),
                 (a.groom.root_triangle, b.groom.root_triangle), (a.groom.root_bary, b.groom.root_bary),
                 (a.groom.widths, b.groom.widths)):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.groom.root_bary, c.groom.root_bary)


def test_binding_shape_errors_name_the_argument():
    v = np.zeros((3, 3), np.float32)
    t = np.array([[0, 1, 2]], np.uint32)
    with pytest.raises(ValueError, match="vertices"):
        _core.scatter_roots(np.zeros((3, 2), np.float32), t, 5, 0)
    with pytest.raises(ValueError, match="density"):
        _core.scatter_roots(v, t, 5, 0, density=np.ones(4, np.float32))
    with pytest.raises(ValueError, match="root_bary"):
        _core.grow_strands(v, t, np.zeros(1, np.uint32), np.zeros((1, 2), np.float32), np.full(1, 3, np.uint32),
                           0.1, 0.0, 0.0, (0, 1, 0), 0.0, 0.0, 0.0, 0)
    with pytest.raises(ValueError, match="values"):
        _core.marching_tetrahedra(np.zeros((4, 4), np.float32), (0, 0, 0), 1.0)
