"""Promises kept on every style and on bodies that fold into themselves (issue 20).

Every check here is independent of the engine: numpy on the written stage and on the
deformed body, not the engine's own distance or winding code.
"""
import logging
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from kdsm import pipeline, scenes, styles

F32_EPS = float(np.finfo(np.float32).eps)


def _stage_hair(run_dir):
    """(rest points (P,3), {frame: points (P,3)}, strand offsets (S+1,)) of /World/Hair."""
    stage = Usd.Stage.Open(str(run_dir / "scene.usdc"))
    hair = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Hair"))
    attr = hair.GetPointsAttr()
    rest = np.asarray(attr.Get(Usd.TimeCode.Default()), np.float32)
    counts = np.asarray(hair.GetCurveVertexCountsAttr().Get(), np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    frames = {int(t): np.asarray(attr.Get(t), np.float32) for t in attr.GetTimeSamples()}
    return rest, frames, offsets


def _segments(points, offsets):
    """(P,) f64 length of the segment ending at each particle, NaN at roots."""
    p = points.astype(np.float64)
    seg = np.full(len(p), np.nan)
    seg[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1)
    seg[offsets[:-1]] = np.nan
    return seg


def test_every_style_keeps_the_grooms_lengths_on_every_frame(tmp_path):
    """A blendshape run, dry (frame 0) to mid-shot to wet (the last frame): every segment of
    the written hair within 1e-5 (relative) of its length in the rest pose written beside it."""
    spec = scenes.build("bear-blendshape", scale=0.002)
    last = spec.frames - 1
    opts = pipeline.RunOptions(frames=[0, last // 2, last], preview=False, workers=1)
    stats = pipeline.run(spec.name, spec.body, spec.groom, tmp_path / "run", opts,
                         kdsm_cell_size=spec.kdsm_cell_size)
    wet = [f["wetness"]["mean"] for f in stats["frames"]]
    assert wet[0] < 0.05 and wet[2] > 0.5, wet  # the run does go from dry to wet
    rest, frames, offsets = _stage_hair(tmp_path / "run")
    l0 = _segments(rest, offsets)
    live = np.isfinite(l0) & (l0 > 0)
    # The f32 floor: a written position rounds each coordinate by half an ulp, and the sweep's
    # y = prev + (l/|d|)·d adds about as much, so a stored segment's length can be off by up
    # to ~2·eps·(|y_i| + |y_i-1|) from the exact one, in this frame and in the rest pose. The
    # bear's 2 mm segments a metre from the origin put that at ~3e-4 relative: the promise is
    # 1e-5 above it (styles that regrow the hair were off by 0.4).
    norms = lambda p: np.linalg.norm(p.astype(np.float64), axis=1)
    r = norms(rest)
    assert sorted(frames) == [0, last // 2, last]
    for f, p in frames.items():
        y = norms(p)
        floor = 2 * F32_EPS * (y[1:] + y[:-1] + r[1:] + r[:-1])[live[1:]] / l0[live]
        tolerance = 1e-5 + floor
        rel = np.abs(_segments(p, offsets)[live] - l0[live]) / l0[live]
        worst = int(np.argmax(rel - tolerance))
        assert (rel < tolerance).all(), f"frame {f}: a segment {rel[worst]:.3g} off its rest length (allowed {tolerance[worst]:.3g})"


def _wavy_groom(groom, amplitude=0.3):
    """The groom with every strand's segments stretched 1 + amplitude·sin (an imported
    sculpt of other lengths), same directions."""
    p = groom.points.astype(np.float64)
    out = p.copy()
    for s in range(groom.strand_count):
        a, b = groom.strand_offsets[s], groom.strand_offsets[s + 1]
        k = np.arange(1, b - a)
        f = 1 + amplitude * np.sin(k + s)
        out[a + 1:b] = p[a] + np.cumsum((p[a + 1:b] - p[a:b - 1]) * f[:, None], axis=0)
    return out.astype(np.float32)


def test_an_imported_style_of_other_lengths_is_rescaled_with_a_warning(mohawk, mohawk_kdsm, tmp_path, caplog):
    groom = mohawk.groom
    km, _ = mohawk_kdsm
    sculpt = _wavy_groom(groom)
    path = tmp_path / "sculpt.npz"
    np.savez(path, points=sculpt, strand_offsets=groom.strand_offsets)
    pts = styles.import_points(path, groom)
    with caplog.at_level(logging.WARNING, logger="kdsm.styles"):
        st = styles.bind_style(km, groom, "sculpt", pts, 1.0)
    assert any("rescaled" in r.getMessage() and "sculpt" in r.getMessage() for r in caplog.records)
    assert np.array_equal(st.rest_lengths, groom.rest_lengths())
    # Rescaled along the strand: each segment keeps the sculpt's direction and the groom's length.
    off = groom.strand_offsets
    rescaled, _ = styles._core.style_rescale_lengths(pts, off, groom.rest_lengths())
    seg = np.diff(rescaled.astype(np.float64), axis=0)
    want = np.diff(sculpt.astype(np.float64), axis=0)
    inner = np.ones(len(seg), bool)
    inner[off[1:-1].astype(np.int64) - 1] = False  # across strands
    cos = np.einsum("ij,ij->i", seg, want)[inner] / (np.linalg.norm(seg, axis=1) * np.linalg.norm(want, axis=1))[inner]
    assert cos.min() > 1 - 1e-6
    l0 = groom.rest_lengths().astype(np.float64)
    got = _segments(rescaled, off)
    live = np.isfinite(got)
    np.testing.assert_allclose(got[live], l0[live], rtol=1e-5)


@pytest.mark.parametrize("maker", ["clump", "matte"])
def test_style_makers_do_not_regrow_the_hair(mohawk, maker, caplog):
    groom, body = mohawk.groom, mohawk.body
    with caplog.at_level(logging.WARNING, logger="kdsm.styles"):
        if maker == "clump":
            pts = styles.clump_points(groom, spacing=0.03, strength=0.9)
        else:
            pts = styles.matte_points(groom, body)
    moved = np.linalg.norm(pts.astype(np.float64) - groom.points, axis=1).max()
    assert moved > 0.2 * float(np.nanmax(_segments(groom.points, groom.strand_offsets)))  # it restyled
    got, want = _segments(pts, groom.strand_offsets), _segments(groom.points, groom.strand_offsets)
    live = np.isfinite(want) & (want > 0)
    np.testing.assert_allclose(got[live], want[live], rtol=1e-5)


# --- a real rig that folds into itself: the Khronos RiggedFigure (CC BY 4.0, tests/data) ---

RIG = Path(__file__).parent / "data" / "RiggedFigure" / "RiggedFigure.gltf"
#: Every how many frames of the rig's animation the independent checks run (numpy, brute force).
CHECK_EVERY = 3


def _probe_points(vertices, triangles, offset=1e-3):
    """Each triangle's buried-skin test point: `offset` of its longest edge out of its centroid
    along its unit normal (NaN for a degenerate triangle)."""
    v = vertices.astype(np.float64)[triangles.astype(np.int64)]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    ln = np.linalg.norm(n, axis=1)
    edge = np.max([np.linalg.norm(v[:, k] - v[:, (k + 1) % 3], axis=1) for k in range(3)], axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v.mean(axis=1) + (offset * edge / ln)[:, None] * n


@pytest.fixture(scope="module")
def rigged_run(tmp_path_factory):
    from kdsm.inputs import load_inputs
    from kdsm.scene import load_scene_file

    d = tmp_path_factory.mktemp("rig")
    scene = d / "rig.toml"
    scene.write_text(f'[body]\nfile = "{RIG.as_posix()}"\n\n[groom.generate]\nstrands = 3000\nparticles = 30000\n')
    inp = load_inputs(load_scene_file(scene))
    stats = pipeline.run(inp.name, inp.body, inp.groom, d / "run",
                         pipeline.RunOptions(preview=False, workers=1), kdsm_cell_size=inp.kdsm_cell_size)
    return inp, stats, d / "run"


def _stage_body(run_dir):
    stage = Usd.Stage.Open(str(run_dir / "scene.usdc"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Body"))
    attr = mesh.GetPointsAttr()
    return {int(t): np.asarray(attr.Get(t), np.float32) for t in attr.GetTimeSamples()}


def test_the_rigged_figure_keeps_free_hair_out_and_counts_buried_roots(rigged_run):
    """Every CHECK_EVERY-th frame: buried skin by an independent winding number (numpy) gives
    the run's buried_roots; no particle of a strand rooted on free skin is inside the body
    deeper than 1e-4 x body size (before the sphere search, 1-4 were, to 2.6e-4 x size)."""
    from meshcheck import distances, winding_numbers

    inp, stats, run_dir = rigged_run
    body, groom = inp.body, inp.groom
    tris = body.triangles
    size = body.size()
    bodies = _stage_body(run_dir)
    _, hair, offsets = _stage_hair(run_dir)
    strand_of = np.repeat(np.arange(groom.strand_count), np.diff(offsets))
    is_root = np.zeros(groom.particle_count, bool)
    is_root[offsets[:-1]] = True
    per_frame = {f["frame"]: f for f in stats["frames"]}
    seen_buried = 0
    for f in sorted(bodies)[::CHECK_EVERY]:
        bv = bodies[f]
        buried = winding_numbers(bv, tris, _probe_points(bv, tris)) > 0.5
        buried_strand = buried[groom.root_triangle]
        s = per_frame[f]
        assert s["buried_roots"] == int(buried_strand.sum()), f"frame {f}"
        seen_buried += int(buried_strand.sum())
        free = ~buried_strand[strand_of] & ~is_root
        pts = hair[f][free]
        inside = winding_numbers(bv, tris, pts) > 0.5
        depth = distances(bv, tris, pts[inside]).max() if inside.any() else 0.0
        assert depth <= 1e-4 * size, f"frame {f}: a free-root particle {depth / size:.2g} x body size inside"
        assert s["max_penetration"] <= 1e-4 * size and s["stuck_particles"] == 0, f"frame {f}"
    # This rig's skin never goes inside another part by the winding number (no buried roots
    # on any frame, by both counts); the folded neck below has them.
    assert seen_buried == 0


def test_a_neck_bent_100_degrees_buries_skin_and_counts_it(mohawk):
    """The mohawk's neck bent 100°, full-body fur: the chin folds into the chest. Buried
    triangles and roots agree with an independent numpy winding number; no particle of a
    strand rooted on free skin is inside deeper than 1e-4 x body size; the strands rooted on
    buried skin are led out and what stays inside is counted exactly."""
    import kdsm
    from conftest import bent_neck
    from meshcheck import distances, winding_numbers

    from kdsm.fur import generate_fur

    body = bent_neck(mohawk.body, np.radians(100))
    groom = generate_fur(mohawk.body, 600, 4800, seed=0)
    km, emb = kdsm.build_kdsm(body, groom, cell_size=0.04)
    sk = kdsm.skin_kdsm(km, body, 0)
    bv = kdsm.skin_body(body, 0)
    hair, rep = kdsm.kinematic_step(sk.vertices, km, emb, groom, bv, body, thickness=1e-3 * body.size())
    tris = body.triangles
    buried = winding_numbers(bv, tris, _probe_points(bv, tris)) > 0.5
    assert rep.buried_triangles == int(buried.sum()) > 100
    buried_strand = buried[groom.root_triangle]
    assert rep.buried_roots == int(buried_strand.sum()) > 10
    off = groom.strand_offsets.astype(np.int64)
    strand_of = np.repeat(np.arange(groom.strand_count), np.diff(off))
    is_root = np.zeros(len(hair), bool)
    is_root[off[:-1]] = True
    free = ~buried_strand[strand_of] & ~is_root
    inside = winding_numbers(bv, tris, hair[free]) > 0.5
    depth = distances(bv, tris, hair[free][inside]).max() if inside.any() else 0.0
    assert depth <= 1e-4 * body.size(), depth / body.size()
    on_buried = buried_strand[strand_of] & ~is_root
    assert rep.buried_particles == int((winding_numbers(bv, tris, hair[on_buried]) > 0.5).sum())
    rest = groom.rest_lengths()
    seg = np.linalg.norm(np.diff(hair.astype(np.float64), axis=0), axis=1)[~is_root[1:]]
    np.testing.assert_allclose(seg, rest[~is_root], rtol=1e-4)


# --- inversion repair on folds that invert the skinned KDSM ---

def _signed_volumes(vertices, tets):
    """(T,) f64 signed volume of every tet, m^3 (numpy, not the engine's)."""
    v = vertices.astype(np.float64)[tets.astype(np.int64)]
    return np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), v[:, 3] - v[:, 0]) / 6


def test_inversion_repair_leaves_no_inverted_tet_on_the_rigged_figure(rigged_run):
    """Every frame of the rig's animation: linear blend skinning inverts up to 30 KDSM tets
    (frames 0-12), the relaxation alone left up to 9; after the untangling pass none is
    inverted by an independent signed volume, and the run's stats say so."""
    import kdsm

    inp, stats, _ = rigged_run
    km, _ = kdsm.build_kdsm(inp.body, inp.groom, cell_size=inp.kdsm_cell_size)
    assert (_signed_volumes(km.vertices, km.tets) > 0).all()
    inverted_by_skinning = 0
    for f in range(inp.body.frame_count):
        sk = kdsm.skin_kdsm(km, inp.body, f)
        inverted_by_skinning = max(inverted_by_skinning, int((_signed_volumes(sk.skinned, km.tets) <= 0).sum()))
        assert int((_signed_volumes(sk.vertices, km.tets) <= 0).sum()) == 0, f"frame {f}"
        assert np.array_equal(sk.vertices[km.fixed], sk.skinned[km.fixed])  # the skin's vertices stay
    assert inverted_by_skinning > 10  # the rig does invert the skinned KDSM
    for s in stats["frames"]:
        assert s["inverted_tets_repaired"] == 0 and s["inverted_tets_left"] == [], s["frame"]


def test_every_tet_the_repair_leaves_inverted_on_a_bent_neck_is_reported(mohawk):
    """The mohawk's neck bent 100 deg: the repair turns most inverted tets back, and every one
    it leaves is in its report with its volume, exactly the tets an independent signed volume
    finds inverted."""
    import kdsm
    from conftest import bent_neck

    body = bent_neck(mohawk.body, np.radians(100))
    km, _ = kdsm.build_kdsm(body, mohawk.groom, cell_size=0.04)
    sk = kdsm.skin_kdsm(km, body, 0)
    before = _signed_volumes(sk.skinned, km.tets) <= 0
    vol = _signed_volumes(sk.vertices, km.tets)
    left = np.nonzero(vol <= 0)[0]
    # Measured: 49 inverted by skinning, 11 left.
    assert before.sum() > 20 and len(left) < before.sum() / 3, (before.sum(), len(left))
    assert sk.inverted_repaired == len(left)
    assert [e["tet"] for e in sk.inverted_left] == left.tolist()
    for e in sk.inverted_left:
        assert abs(e["volume"] - vol[e["tet"]]) <= 1e-6 * abs(vol[e["tet"]]) + 1e-15
        assert e["why"] and 0 <= e["held_corners"] <= 4
