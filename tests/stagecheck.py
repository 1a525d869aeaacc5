"""Compare two run directories' stages value by value."""
import json
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom

PRIMS = ("/World/Body", "/World/Hair", "/World/Kdsm")


def stage_values(run_dir: Path) -> dict:
    """Every attribute of the run's prims: default and each time sample, as numpy arrays."""
    stage = Usd.Stage.Open(str(Path(run_dir) / "scene.usdc"))
    out = {"range": (stage.GetStartTimeCode(), stage.GetEndTimeCode())}
    for path in PRIMS:
        prim = stage.GetPrimAtPath(path)
        assert prim, path
        for attr in prim.GetAttributes():
            v = attr.Get(Usd.TimeCode.Default())
            if v is not None:
                out[(path, attr.GetName(), "default")] = np.asarray(v) if hasattr(v, "__len__") else v
            for t in attr.GetTimeSamples():
                out[(path, attr.GetName(), t)] = np.asarray(attr.Get(t))
    return out


def assert_same_stage(a: Path, b: Path) -> None:
    va, vb = stage_values(a), stage_values(b)
    assert va.keys() == vb.keys()
    for k in va:
        x, y = va[k], vb[k]
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y), k
        else:
            assert x == y, k


def frame_stats_without_timings(run_dir: Path) -> list:
    s = json.loads((Path(run_dir) / "stats.json").read_text())
    return [{k: v for k, v in f.items() if k != "time_s"} for f in s["frames"]]
