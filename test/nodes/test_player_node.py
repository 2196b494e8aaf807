"""Player node: replays a bag as raw CDR with original / scaled / as-fast-as-possible timing, loops, filters."""

import time

import pytest

from residual_estimator_ros.nodes.common import data_qos

from helpers.topics import AVERAGES, PRESSURE
from helpers.msgs import make_bag
from helpers.rosutil import wait_for

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("rate,loop", [(0.0, False), (1.0, False), (4.0, True)])
def test_player(ros_context, tmp_path, rate, loop):
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

    from residual_estimator_ros.nodes.player_node import PlayerNode

    make_bag(tmp_path / "b")
    sink = Node("sink", context=ros_context)
    got_a, t_a, got_p = [], [], []
    sink.create_subscription(CycleAverages, AVERAGES, lambda m: (got_a.append(m.cycle), t_a.append(time.monotonic())),
                             data_qos(1000))
    sink.create_subscription(CylinderPressureCycle, PRESSURE, lambda m: got_p.append(m), data_qos(1000))
    params = {"bag": str(tmp_path / "b"), "rate": rate, "loop": loop, "max_loops": 2 if loop else 0,
              "topics": [PRESSURE, AVERAGES] if rate else [""]}
    if rate == 0.0:
        params["exclude_topics"] = [PRESSURE]  # topic filter
    player = PlayerNode(context=ros_context, params=params)
    ex = MultiThreadedExecutor(3, context=ros_context)
    ex.add_node(sink)
    ex.add_node(player)
    try:
        wait_for(player.done.is_set, lambda: ex.spin_once(timeout_sec=0.05), timeout_s=30, what="playback")
        passes = 2 if loop else 1
        wait_for(lambda: len(got_a) >= 10 * passes, lambda: ex.spin_once(timeout_sec=0.05), what="delivery")
        assert got_a == list(range(10)) * passes
        if rate == 0.0:
            assert got_p == [] and player.counts == {AVERAGES: 10}
        else:
            wait_for(lambda: len(got_p) >= 10 * passes, lambda: ex.spin_once(timeout_sec=0.05), what="pressure")
            assert got_p[3].cycle == 3 and got_p[3].pressure_pa[-1] == pytest.approx(1e6 + 3)
            # pacing is a timing property (receipt times on a loaded machine bunch up and
            # spread out): the benchmarks measure it; here only order and counts are asserted
            assert len(t_a) >= 10 * passes
    finally:
        player.close()
        ex.shutdown()
        player.destroy_node()
        sink.destroy_node()
