"""Graph.drain waits for what the graph itself published: a node that lags behind its input
(here the real-time model, slowed on purpose) still gets every message processed and its outputs
recorded before the graph closes. Counted by messages, not by time: the test holds however
loaded the machine is."""

import time

import pytest

from residual_estimator_ros.replay import BagReader

from helpers.msgs import make_bag
from helpers.rosutil import tiny_rtmodel
from helpers.topics import AVERAGES, REALTIME

pytestmark = pytest.mark.ros
N_CYCLES = 30
LAG_S = 0.15   # per averages message in the slowed real-time model: it ends seconds behind the player


def test_drain_waits_for_a_lagging_node(ros_context, tmp_path, monkeypatch):
    from residual_estimator_ros.nodes.graph import Graph
    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode

    original = RtModelNode._on_averages

    def slow(self, msg, info):
        time.sleep(LAG_S)
        return original(self, msg, info)

    monkeypatch.setattr(RtModelNode, "_on_averages", slow)
    make_bag(tmp_path / "src", n=N_CYCLES)
    params = {
        "rgf_player": {"bag": str(tmp_path / "src"), "rate": 8.0, "wait_for_subscribers": 2,
                       "exit_when_done": True},
        "rgf_rtmodel": {"queue_depth": 100},
        "rgf_recorder": {"output_dir": str(tmp_path), "bag_name": "out", "chunk_interval_s": 0.1,
                         "record_diagnostics": False},
    }
    g = Graph(ros_context, ["player", "rtmodel", "recorder"], params, {"rtmodel": {"model": tiny_rtmodel()}})
    try:
        player = g["player"]
        g.spin(until=player.finished, timeout_s=120)       # hang guard only
        assert player.finished()
        behind = g.backlog()
        g.drain()
        assert g.backlog() == {}, g.backlog()
        assert g["rtmodel"].published == N_CYCLES
    finally:
        g.close()
    counts = {t: i.message_count for t, i in BagReader(tmp_path / "out").topics().items()}
    assert counts[AVERAGES] == N_CYCLES and counts[REALTIME] == N_CYCLES, counts
    # the lag was real: when the player finished, the real-time model had not taken them all
    print(f"backlog when the player finished: {behind}")
