"""Ctrl-C of a one-process graph: every node and the estimator's worker pool stop in order, no
traceback, the bag closed, exit status 130.

Like a terminal, the test sends SIGINT to the whole process group (the worker processes get
it too)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml

from residual_estimator_ros.paths import repo_root

pytestmark = pytest.mark.ros


@contextlib.contextmanager
def _launched(cfg, marker: str):
    """``rgf launch CFG`` in its own process group; yields (proc, stderr lines so far, an Event set
    when a stderr line contains ``marker``). The group is killed on the way out if still running."""
    proc = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.cli", "launch", str(cfg)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    err: list[str] = []
    seen = threading.Event()

    def read() -> None:
        for line in proc.stderr:
            err.append(line)
            if marker in line:
                seen.set()

    t = threading.Thread(target=read, daemon=True)
    t.start()
    try:
        yield proc, err, seen
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        t.join(timeout=10)


def test_ctrl_c_stops_the_graph_cleanly(tmp_path):
    from residual_estimator_ros.replay import BagReader

    launch = {
        "launch": {"nodes": ["player", "window", "estimator", "rtmodel", "recorder"], "mode": "single",
                   "params_files": ["window.yaml", "estimator.yaml", "rtmodel.yaml", "recorder.yaml"]},
        "rgf_player": {"ros__parameters": {"bag": str(repo_root() / "bags" / "case8_steady"), "rate": 1.0,
                                           "loop": True, "wait_for_subscribers": 1, "exit_when_done": False,
                                           # the graph's inputs only: it computes the rest itself (and the
                                           # bag's /rgf/realtime predates RealTimeRgf's publisher_id/sequence)
                                           "topics": ["/rgf/pressure", "/rgf/averages"]}},
        "rgf_estimator": {"ros__parameters": {"cylinders": [1]}},
        "rgf_recorder": {"ros__parameters": {"output_dir": str(tmp_path), "bag_name": "session",
                                             "chunk_interval_s": 0.1}},
    }
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(yaml.safe_dump(launch))
    with _launched(cfg, "rgf launch: running") as (proc, err, running):
        t_end = time.monotonic() + 600  # hang guard only: a first run compiles the estimator's kernels
        bag = tmp_path / "session"
        while not (running.is_set() and any(f.stat().st_size > 100_000 for f in bag.glob("*.mcap"))):
            assert proc.poll() is None, "".join(err)
            assert time.monotonic() < t_end, "graph did not come up:\n" + "".join(err)
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(timeout=180)
    text = "".join(err)
    assert rc == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert "rgf launch: stopped" in text
    reader = BagReader(bag)
    assert reader.truncated_files == []             # closed: summary written
    assert reader.topics()["/rgf/pressure"].message_count > 0


def test_ctrl_c_during_the_estimator_warm_up_stops_at_once(tmp_path):
    """A Ctrl-C while the estimator worker warms up (numba; minutes on a first run) ends the run
    without waiting for the warm-up: exit 130, no traceback."""
    launch = {
        "launch": {"nodes": ["estimator", "recorder"], "mode": "single",
                   "params_files": ["estimator.yaml", "recorder.yaml"]},
        "rgf_estimator": {"ros__parameters": {"cylinders": [1]}},
        "rgf_recorder": {"ros__parameters": {"output_dir": str(tmp_path), "bag_name": "session"}},
    }
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(yaml.safe_dump(launch))
    with _launched(cfg, "warm-up 1/2") as (proc, err, warming):
        assert warming.wait(timeout=300), "".join(err)
        os.killpg(proc.pid, signal.SIGINT)
        early = not any("warm-up done" in line for line in err)
        rc = proc.wait(timeout=120)   # hang guard; without the fix it waits for the whole warm-up
    text = "".join(err)
    assert rc == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    if early:   # the usual case: the warm-up takes seconds even with every kernel cached
        assert "interrupted during the estimator worker's warm-up" in text and "warm-up done" not in text, text
    else:       # a fast machine finished the warm-up before the signal: a normal clean stop
        assert "rgf launch: stopped" in text, text
