"""The benchmark's numpy baseline computes the same kinematic step as the engine."""
import sys
from pathlib import Path

import numpy as np

import kdsm
from conftest import bent_neck

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import numpy_baseline  # noqa: E402


def test_numpy_baseline_agrees_with_the_engine(mohawk):
    groom = kdsm.generate_fur(mohawk.body, 300, 2400, length=0.04, bend=0.9, comb=(0.0, -1.0, 0.3), seed=5)
    body = bent_neck(mohawk.body, 0.8)
    km, emb = kdsm.build_kdsm(body, groom, cell_size=0.05)
    sk = kdsm.skin_kdsm(km, body, 0)
    bv = kdsm.skin_body(body, 0)
    thickness = 1e-3 * body.size()
    rest = groom.rest_lengths()
    hair, report = kdsm.kinematic_step(sk.vertices, km, emb, groom, bv, body, thickness=thickness, rest_lengths=rest)
    assert report.pushed > 0
    roots = kdsm.root_positions(bv, body, groom)
    ref = numpy_baseline.kinematic_step(sk.vertices, km.tets, emb.tet, emb.bary, groom.strand_offsets, rest, roots,
                                        bv, body.triangles, thickness)
    err = np.abs(ref.astype(np.float64) - hair).max() / body.size()
    print('max difference / body size', err)
    assert err <= 1e-5, err
