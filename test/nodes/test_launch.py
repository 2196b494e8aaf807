"""rgf launch (processes and single-process; the rtmodel process on its default EventsExecutor) stops
cleanly on SIGINT with the bag closed;
a SIGKILLed recorder process loses at most its open chunk."""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from residual_estimator_ros.replay import BagReader

from helpers.topics import AVERAGES, PRESSURE
from helpers.msgs import make_bag

pytestmark = pytest.mark.ros


def _wait_messages(bag_dir, n, proc, timeout_s=40.0):
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        assert proc.poll() is None, f"process ended early with {proc.returncode}"
        try:
            got = sum(1 for _ in BagReader(bag_dir).messages([PRESSURE, AVERAGES]))
        except FileNotFoundError:
            got = 0
        if got >= n:
            return got
        time.sleep(0.1)  # polling the file system, not waiting for DDS
    raise AssertionError(f"fewer than {n} messages recorded in {timeout_s} s")


def _wait_topic_listed(bag_dir, topic, proc, timeout_s=60.0):
    """Until the recorder has registered topic (metadata.yaml is rewritten at every chunk); hang guard only."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        assert proc.poll() is None, f"process ended early with {proc.returncode}"
        try:
            info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            if topic in {t["topic_metadata"]["name"] for t in info["topics_with_message_count"]}:
                return
        except (FileNotFoundError, yaml.YAMLError, KeyError, TypeError):
            pass   # between two rewrites
        time.sleep(0.1)  # polling the file system, not waiting for DDS
    raise AssertionError(f"{topic} not listed in {bag_dir}/metadata.yaml in {timeout_s} s")


def _has_mcap(bag_dir) -> bool:
    return bag_dir.is_dir() and any(bag_dir.glob("*.mcap"))


@pytest.mark.parametrize("mode", ["processes", "single"])
def test_launch_sigint_closes_bag(tmp_path, mode):
    make_bag(tmp_path / "src", n=20)
    cfg = {
        # rtmodel: its own executor (events) in a process of its own, the shared one in "single"
        "launch": {"nodes": ["player", "window", "rtmodel", "recorder"], "mode": mode},
        "rgf_player": {"ros__parameters": {"bag": str(tmp_path / "src"), "rate": 2.0, "loop": True,
                                           "exclude_topics": ["/diagnostics"]}},
        "rgf_window": {"ros__parameters": {"ingest": {"n_cylinders": 1}}},
        "rgf_recorder": {"ros__parameters": {"output_dir": str(tmp_path), "bag_name": "rec",
                                             "chunk_interval_s": 0.1}},
    }
    f = tmp_path / "graph.yaml"
    f.write_text(yaml.safe_dump(cfg))
    proc = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.cli", "launch", str(f)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_messages(tmp_path / "rec", 30, proc)
        _wait_topic_listed(tmp_path / "rec", "/rgf/window", proc)   # the window process may come up late
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out   # an interrupted run exits 128 + SIGINT, as shells report it
    assert "stopped" in out and "Traceback" not in out
    if mode == "processes":   # the rtmodel executable's default executor
        assert "rgf_rtmodel: executor events" in out, out
    r = BagReader(tmp_path / "rec")
    assert r.truncated_files == []  # closed: summary and footer written
    info = yaml.safe_load((tmp_path / "rec" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts[PRESSURE] == sum(1 for _ in r.messages([PRESSURE])) >= 15
    assert "/rgf/window" in counts and counts["/diagnostics"] > 0  # silent topics are listed too


def test_recorder_process_sigkill(ros_context, tmp_path):
    from rclpy.executors import SingleThreadedExecutor

    from residual_estimator_ros.nodes.player_node import PlayerNode

    make_bag(tmp_path / "src", n=20)
    rec = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.nodes.recorder_node",
                            "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=killed",
                            "-p", "chunk_interval_s:=0.2", "-p", "record_diagnostics:=false"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    player = PlayerNode(context=ros_context, params={"bag": str(tmp_path / "src"), "rate": 4.0, "loop": True,
                                                    "exclude_topics": ["/diagnostics"]})
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(player)
    try:
        # hang guard only: the recorder process starts (rclpy import, discovery) and records 40 messages
        t_end = time.monotonic() + 120
        n_before = 0
        while time.monotonic() < t_end and n_before < 40:
            ex.spin_once(timeout_sec=0.05)
            # the recorder makes the bag directory before its first .mcap file: none yet is 0 messages
            bag = tmp_path / "killed"
            n_before = sum(1 for _ in BagReader(bag).messages()) if _has_mcap(bag) else 0
        assert n_before >= 40, f"{n_before} messages recorded before the hang guard ran out"
        sent_at_kill = player.published   # the player goes on while the kill takes effect (load)
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
        sent = player.published
    finally:
        if rec.poll() is None:
            rec.kill()
        player.close()
        ex.shutdown()
        player.destroy_node()
    r = BagReader(tmp_path / "killed")
    assert r.truncated_files  # no summary: it was killed
    n_after = sum(1 for _ in r.messages())
    # everything flushed before the kill survives
    assert n_before <= n_after <= sent
    # metadata.yaml is current at every chunk: it lists what survived, or one chunk less when the kill
    # came between a chunk and its metadata.yaml. How many messages a chunk holds depends on load (a
    # starved chunk timer lets a chunk fill to its 256 kB), so the check counts the last chunk's messages.
    info = yaml.safe_load((tmp_path / "killed" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert n_after - info["message_count"] in (0, last_chunk_messages(tmp_path / "killed"))
    # (what the recorder had not yet taken from DDS when it was killed depends on the machine's load:
    # test/benchmarks/bench_recorder.py measures that lag; sent_at_kill is only printed)
    print(f"sent before the kill {sent_at_kill}, in the bag {n_after}")


def last_chunk_messages(bag) -> int:
    """Messages in the last complete chunk of the bag's (single, truncated) MCAP file."""
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    (path,) = sorted(bag.glob("*.mcap"))
    last = 0
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    last = sum(isinstance(r, Message) for r in breakup_chunk(rec))
        except Exception:  # the torn tail of a killed recording
            pass
    return last
