"""The sweep's dask backend for real: a dask.distributed LocalCluster of 2 worker processes on
loopback (no dashboard). Same records as the process pool, progress on stderr, and a sweep
killed in the middle completes on a rerun without duplicate points."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from residual_estimator_ros.rtmodel.sources import SyntheticSource
from residual_estimator_ros.rtmodel.sweep import read_records, run_sweep

from helpers.sweep_grid import GRID

pytest.importorskip("dask.distributed", reason="dask[distributed] is pinned in requirements/python.txt")

TEST_DIR = Path(__file__).resolve().parents[1]
HANG_GUARD_S = 300.0  # only a hang guard (loaded machine), never a speed check


def _rgf_by_key(path):
    return {r["key"]: (r["ok"], r["rgf"], r["p_int_pa"], r["p_exh_pa"]) for r in read_records(path)[1]}


def test_dask_local_cluster_gives_the_process_pool_result(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    a, b = tmp_path / "process.jsonl", tmp_path / "dask.jsonl"
    sa = run_sweep(GRID.points(), SyntheticSource(), a, backend="process", workers=2, progress=False)
    sb = run_sweep(GRID.points(), SyntheticSource(), b, backend="dask", workers=2, progress=True)
    assert (sa.done, sb.done, sb.failed) == (len(GRID), len(GRID), 0)
    ra, rb = _rgf_by_key(a), _rgf_by_key(b)
    assert ra == rb and len(rb) == len(GRID)  # bit-identical numbers, every point once
    assert f"{len(GRID)}/{len(GRID)} points" in capsys.readouterr().err  # progress shown
    # a rerun on the finished file does nothing (every point is skipped)
    rerun = run_sweep(GRID.points(), SyntheticSource(), b, backend="dask", workers=2, progress=False)
    assert rerun.skipped == len(GRID)


def _start_child(out: Path, backend: str):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TEST_DIR), os.environ.get("PYTHONPATH", "")])}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    # its own session: the kill reaches the dask scheduler and worker processes it started too
    return subprocess.Popen([sys.executable, "-m", "helpers.sweep_child", str(out), backend], cwd=str(TEST_DIR),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _points_in(out: Path) -> int:
    try:
        return sum(1 for line in out.read_text().splitlines() if '"type": "point"' in line)
    except FileNotFoundError:
        return 0


def test_dask_sweep_killed_mid_run_completes_without_duplicates(tmp_path):
    out = tmp_path / "killed.jsonl"
    child = _start_child(out, "dask")
    t0 = time.monotonic()
    try:
        while _points_in(out) < 4:  # wait until the cluster is up and some points are written
            assert child.poll() is None, f"sweep child ended early: {child.communicate()}"
            assert time.monotonic() - t0 < HANG_GUARD_S, "sweep child made no progress"
            time.sleep(0.1)
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.communicate()
    n_before = _points_in(out)
    assert 4 <= n_before < len(GRID), "the kill must land mid-sweep"
    child = _start_child(out, "dask")
    stdout, stderr = child.communicate(timeout=HANG_GUARD_S)
    assert child.returncode == 0, stderr
    _h, recs = read_records(out)
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == len(GRID)  # complete, no duplicates
    assert sorted(keys) == sorted(p.key() for p in GRID.points())
    _d, done, _s, skipped = stdout.split()[-4:]
    assert int(skipped) in (n_before, n_before - 1)  # a line torn by the kill is redone
    assert int(done) + int(skipped) == len(GRID)
    assert "points" in stderr  # progress of the rerun
    ref = {p.key(): SyntheticSource()(p).rgf for p in GRID.points()}
    assert all(r["ok"] and r["rgf"] == ref[r["key"]] for r in recs)
