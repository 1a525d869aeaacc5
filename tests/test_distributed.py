"""Frame-parallel runs (local pool, Dask), resume after a crash or SIGKILL, run identity."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import kdsm
from kdsm import frames as frames_mod
from kdsm.errors import KdsmError
from stagecheck import assert_same_stage, frame_stats_without_timings

FRAMES = list(range(6))


@pytest.fixture(scope="module")
def small_mohawk():
    from kdsm import scenes

    return scenes.build("mohawk", scale=0.3)


def run_into(scene, out, **kw):
    opts = kdsm.RunOptions(frames=kw.pop("frames", FRAMES), width=160, height=90, preview_pngs=2, **kw)
    return kdsm.run(scene.name, scene.body, scene.groom, out, opts, kdsm_cell_size=scene.kdsm_cell_size)


@pytest.fixture(scope="module")
def serial_run(small_mohawk, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "run"
    run_into(small_mohawk, out, workers=1)
    return out


def test_local_pool_equals_serial(small_mohawk, serial_run, tmp_path):
    out = tmp_path / "pool"
    run_into(small_mohawk, out, workers=2)
    assert_same_stage(serial_run, out)
    assert frame_stats_without_timings(serial_run) == frame_stats_without_timings(out)


def test_dask_local_cluster_with_two_workers_equals_serial(small_mohawk, serial_run, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        run_into(small_mohawk, out, scheduler=cluster.scheduler_address)
    assert_same_stage(serial_run, out)
    assert frame_stats_without_timings(serial_run) == frame_stats_without_timings(out)


def test_crash_midway_keeps_complete_frames_and_rerun_finishes_identically(small_mohawk, serial_run, tmp_path,
                                                                         monkeypatch):
    out = tmp_path / "crash"
    real = frames_mod.kinematic_step
    calls = {"n": 0}

    def failing(*a, **k):
        calls["n"] += 1
        if calls["n"] == 4:
            raise RuntimeError("simulated crash")
        return real(*a, **k)

    monkeypatch.setattr(frames_mod, "kinematic_step", failing)
    with pytest.raises(RuntimeError):
        run_into(small_mohawk, out, workers=1)
    monkeypatch.undo()
    done = sorted(p.name for p in (out / "frames").glob("*.json"))
    assert done == ["0000.json", "0001.json", "0002.json"]
    assert not (out / "scene.usdc").exists() and not (out / "stats.json").exists()
    assert not [p for p in out.rglob(".*")], "no temporary files are left behind"
    run_into(small_mohawk, out, workers=1)
    assert_same_stage(serial_run, out)
    assert frame_stats_without_timings(serial_run) == frame_stats_without_timings(out)


def test_sigkill_midway_then_rerun_gives_the_uninterrupted_stage(tmp_path):
    scene = tmp_path / "shot.toml"
    scene.write_text('[scene]\nbuiltin = "mohawk"\nscale = 0.3\n[output]\ndir = "RUN"\nwidth = 160\nheight = 90\n'
                     "[frames]\nstart = 0\nend = 23\n")
    ref = tmp_path / "ref.toml"
    ref.write_text(scene.read_text().replace('"RUN"', '"REF"'))
    cmd = [sys.executable, "-m", "kdsm", "run"]
    assert subprocess.run(cmd + [str(ref), "--workers", "1"], capture_output=True, timeout=600).returncode == 0
    proc = subprocess.Popen(cmd + [str(scene), "--workers", "1"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    frames_dir = tmp_path / "RUN" / "frames"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if frames_dir.exists() and len(list(frames_dir.glob("*.json"))) >= 3:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "RUN" / "stats.json").exists()
    r = subprocess.run(cmd + [str(scene), "--workers", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stderr
    assert_same_stage(tmp_path / "REF", tmp_path / "RUN")
    assert frame_stats_without_timings(tmp_path / "REF") == frame_stats_without_timings(tmp_path / "RUN")
    assert not [p for p in (tmp_path / "RUN").rglob(".*")]


def test_a_directory_holding_another_run_is_not_overwritten_by_accident(small_mohawk, serial_run, tmp_path):
    out = tmp_path / "other"
    run_into(small_mohawk, out, workers=1, frames=[0, 1])
    with pytest.raises(KdsmError, match="holds a different run"):
        run_into(small_mohawk, out, workers=1, frames=[0, 1], thickness=0.01)
    stats = json.loads((out / "stats.json").read_text())
    assert stats["settings"]["thickness"] != 0.01
    run_into(small_mohawk, out, workers=1, frames=[0, 1], thickness=0.01, overwrite=True)
    assert json.loads((out / "stats.json").read_text())["settings"]["thickness"] == 0.01


def test_time_dependent_modes_refuse_frame_parallelism(small_mohawk, tmp_path):
    from kdsm import scenes

    dyn = scenes.build("mohawk-dynamic", scale=0.05)
    for mode in ("dynamic-mesh", "strands"):
        with pytest.raises(KdsmError, match="cannot run in parallel"):
            run_into(dyn, tmp_path / "dyn", workers=2, mode=mode)
    with pytest.raises(KdsmError, match="does not support 'strands'"):
        run_into(small_mohawk, tmp_path / "dyn", workers=1, mode="strands")
    assert not (tmp_path / "dyn").exists()
