"""Dynamic hair end to end: the carpet brushed by a rod, all hairs active vs adaptive."""
import json

import numpy as np
import pytest

from kdsm import dynamics, scenes

SCALE = 0.1


def _run(name):
    spec = scenes.build(name, scale=SCALE)
    cfg = dynamics.config(spec.body.extras)
    g = spec.groom
    targets = np.ascontiguousarray(g.points, np.float32)  # static pad: the kinematic hair is the rest groom
    sim = dynamics.DynamicHair(g, cfg, targets)
    empty_v = np.zeros((0, 3), np.float32)
    empty_t = np.zeros((0, 3), np.uint32)
    out, reports, depth = [], [], 0.0
    for f in range(1, spec.frames):
        x, rep = sim.step(f, targets, 1.0 / 24.0, empty_v, empty_t, 0.0)
        (a,), (b,), (r,) = dynamics.capsules_at(cfg["colliders"], f, 1.0 / 24.0)  # the rod
        depth = max(depth, dynamics.capsule_penetration(x.astype(np.float64), a, b, r))
        out.append(x)
        reports.append(rep)
    return spec, np.stack(out), reports, depth


@pytest.fixture(scope="module")
def carpet_runs():
    return _run("carpet"), _run("carpet-adaptive")


def test_carpet_hair_stays_out_of_the_rod_and_moves(carpet_runs):
    (spec, x, reps, depth), _ = carpet_runs
    assert depth < 1e-4, f"hair {depth} m inside the rod"
    assert all(r["active_strands"] == spec.groom.strand_count for r in reps)
    assert all(r["failed_solves"] == 0 for r in reps)
    moved = np.linalg.norm(x - spec.groom.points[None], axis=2).max()
    assert moved > 2e-3, "the rod pushes the hair it passes"


def test_adaptive_caps_active_strands_and_matches_away_from_the_rod(carpet_runs):
    (spec, xa, _, _), (spec_b, xb, reps_b, depth_b) = carpet_runs
    cap = spec_b.body.extras["dynamics"]["max_active"]
    active = [r["active_strands"] for r in reps_b]
    assert max(active) <= cap
    assert max(active) > 0, "the rod activates hairs"
    g = spec.groom
    roots = g.points[g.strand_offsets[:-1].astype(np.int64)]
    strand_of = np.repeat(np.arange(g.strand_count), np.diff(g.strand_offsets.astype(np.int64)))
    far = np.abs(roots[:, 0]) > 0.08 + 0.008 + 0.06  # beyond the rod's reach (end + radius + hair)
    assert far.any()
    diff = np.linalg.norm(xa - xb, axis=2).max(axis=0)  # per particle over frames
    assert diff[far[strand_of]].max() < 1e-4
    # and the adaptive run does simulate near the rod: it differs from the kinematic rest there
    near = ~far[strand_of]
    assert np.linalg.norm(xb[:, near] - g.points[near][None], axis=2).max() > 1e-3


def test_pipeline_records_active_strands_per_frame(tmp_path):
    from kdsm.pipeline import RunOptions, run

    spec = scenes.build("carpet-adaptive", scale=0.02)
    stats = run(spec.name, spec.body, spec.groom, tmp_path / "out", RunOptions(frames=list(range(0, 4)), preview=False),
                kdsm_cell_size=spec.kdsm_cell_size)
    saved = json.loads((tmp_path / "out" / "stats.json").read_text())
    assert [f["active_strands"] for f in saved["frames"]] == [f["active_strands"] for f in stats["frames"]]
    assert "sequential" in saved["settings"]["hair_mode"]
    with pytest.raises(Exception, match="sequential"):
        run(spec.name, spec.body, spec.groom, tmp_path / "o2", RunOptions(frames=[0, 2], preview=False),
            kdsm_cell_size=spec.kdsm_cell_size)
