"""Geometry bindings: body signed distance, winding numbers, tet quality, inversion repair."""
import numpy as np
import pytest

import kdsm._core as core


def uv_sphere(radius, slices=64, rings=32):
    """Closed outward-oriented UV sphere: vertices (V,3) float32, triangles (T,3) uint32."""
    verts = [[0.0, 0.0, radius]]
    for i in range(1, rings):
        th = np.pi * i / rings
        for j in range(slices):
            ph = 2 * np.pi * j / slices
            verts.append([radius * np.sin(th) * np.cos(ph), radius * np.sin(th) * np.sin(ph), radius * np.cos(th)])
    verts.append([0.0, 0.0, -radius])
    at = lambda i, j: 1 + (i - 1) * slices + j % slices
    south = len(verts) - 1
    tris = []
    for j in range(slices):
        tris.append([0, at(1, j), at(1, j + 1)])
        for i in range(1, rings - 1):
            tris.append([at(i, j), at(i + 1, j), at(i + 1, j + 1)])
            tris.append([at(i, j), at(i + 1, j + 1), at(i, j + 1)])
        tris.append([south, at(rings - 1, j + 1), at(rings - 1, j)])
    return np.asarray(verts, np.float32), np.asarray(tris, np.uint32)


def bar(nx, ny, nz, h):
    """Structured bar of hexes, each split into 6 positive tets: (V,3) float32, (T,4) uint32."""
    idx = lambda i, j, k: i + nx * (j + ny * k)
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1)
    verts = (g.transpose(2, 1, 0, 3).reshape(-1, 3) * h).astype(np.float32)
    tets = []
    perms = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    for k in range(nz - 1):
        for j in range(ny - 1):
            for i in range(nx - 1):
                for perm in perms:
                    c = [0, 0, 0]
                    tet = [idx(i, j, k)]
                    for axis in perm:
                        c[axis] = 1
                        tet.append(idx(i + c[0], j + c[1], k + c[2]))
                    p = verts[tet].astype(np.float64)
                    if np.linalg.det(p[1:] - p[0]) < 0:
                        tet[2], tet[3] = tet[3], tet[2]
                    tets.append(tet)
    return verts, np.asarray(tets, np.uint32)


def test_sphere_signed_distance_matches_analytic():
    r = 0.5
    v, t = uv_sphere(r)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    radii = rng.uniform(0.2, 1.0, size=2000)
    pts = (d * radii[:, None]).astype(np.float32)
    sd = core.signed_distance(v, t, pts)
    assert sd.dtype == np.float32 and sd.shape == (2000,)
    # Facets sit inside the true sphere by at most the sagitta (~r·(π/32)²/2).
    np.testing.assert_allclose(sd, radii - r, atol=r * (np.pi / 32) ** 2)
    w = core.winding_numbers(v, t, pts)
    assert w.dtype == np.float64
    np.testing.assert_array_equal(w > 0.5, sd < 0)


def test_closest_points_and_max_distance():
    v, t = uv_sphere(1.0, 32, 16)
    pts = np.array([[0, 0, 1.5], [0, 0, 5.0], [0.1, 0.0, 0.0]], np.float32)
    q, sd, tri, bary = core.closest_points(v, t, pts, max_distance=1.0)
    assert q.shape == (3, 3) and bary.shape == (3, 3) and tri.dtype == np.int64
    np.testing.assert_allclose(q[0], [0, 0, 1], atol=1e-6)
    assert abs(sd[0] - 0.5) < 1e-6 and tri[0] >= 0
    assert tri[1] == -1 and np.isinf(sd[1]) and np.isnan(q[1]).all()
    assert sd[2] < 0
    np.testing.assert_allclose(bary[0].sum(), 1.0, atol=1e-6)
    recon = (v[t[tri[2]]] * bary[2][:, None]).sum(0)
    np.testing.assert_allclose(recon, q[2], atol=1e-6)


def test_bad_arguments_raise_value_error():
    v, t = uv_sphere(1.0, 8, 4)
    with pytest.raises(ValueError, match=r"points: expected an \(N,3\) float32 array, got \(10,2\)"):
        core.signed_distance(v, t, np.zeros((10, 2), np.float32))
    with pytest.raises(ValueError, match="points: .*float64"):
        core.signed_distance(v, t, np.zeros((10, 3)))
    bad = t.copy()
    bad[3, 1] = len(v)
    with pytest.raises(ValueError, match="triangles: index"):
        core.winding_numbers(v, bad, np.zeros((1, 3), np.float32))
    with pytest.raises(ValueError, match="tets"):
        core.tet_quality(v, np.zeros((2, 3), np.uint32))
    # Enough triangles for the check to run in parallel chunks: the first bad one is named.
    many = np.tile(t, (400_000 // len(t) + 1, 1))
    many[300_001, 2] = len(v) + 7
    many[390_000, 0] = len(v)
    with pytest.raises(ValueError, match=rf"triangles: index {len(v) + 7} in row 300001 is out of range for {len(v)} vertices"):
        core.winding_numbers(v, many, np.zeros((1, 3), np.float32))


def test_tet_quality_regular():
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], np.float32)
    q = core.tet_quality(v, np.array([[0, 2, 1, 3]], np.uint32))
    assert abs(q["min_dihedral_deg"] - np.degrees(np.arccos(1 / 3))) < 1e-9
    assert abs(q["max_aspect_ratio"] - 1.0) < 1e-9
    assert q["inverted"] == 0 and q["tet_count"] == 1


def test_repair_of_rigid_motion_is_identity():
    rest, tets = bar(6, 3, 3, 0.1)
    a = 0.8
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    moved = (rest.astype(np.float64) @ rot.T + [1.0, 2.0, -0.5]).astype(np.float32)
    fixed = rest[:, 0] < 0.05
    out, report = core.repair_inversions(rest, tets, fixed, moved)
    assert out.shape == rest.shape and out.dtype == np.float32
    np.testing.assert_allclose(out, moved, atol=1e-5 * 0.6)
    np.testing.assert_array_equal(out[fixed], moved[fixed])
    assert report["inverted_before"] == 0 and report["inverted_after"] == 0


def test_repair_fixes_pushed_vertex():
    rest, tets = bar(3, 3, 3, 0.1)
    centre = 13  # the middle vertex of the 3x3x3 grid
    fixed = np.ones(len(rest), bool)
    fixed[centre] = False
    skinned = rest.copy()
    skinned[centre] = [0.1, 0.1, 0.25]
    out, report = core.repair_inversions(rest, tets, fixed, skinned, iterations=30)
    assert report["inverted_before"] > 0 and report["inverted_after"] == 0
    np.testing.assert_allclose(out[centre], rest[centre], atol=1e-4)
