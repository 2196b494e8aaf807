"""Graph.close (and the node executables' spin) joins the callbacks the MultiThreadedExecutor's
worker threads are still running before their nodes are destroyed (a callback finishing on a
destroyed node printed an InvalidHandle traceback: test_launch_sigint_closes_bag[single] failed 2
of 6 runs). Deterministic: the callback is known to be running when close() starts and sleeps far
longer than close() needs without the join."""

import threading
import time

import pytest

from residual_estimator_ros.nodes.common import join_callbacks

pytestmark = pytest.mark.ros
CALLBACK_S = 0.5   # how long the callback runs after it has started


def _slow_node(context):
    from rclpy.node import Node

    class SlowNode(Node):
        """A timer callback that runs CALLBACK_S once; records whether it had finished when the
        node was destroyed."""

        def __init__(self):
            super().__init__("rgf_test_slow_callback", context=context)
            self.started = threading.Event()
            self.finished = False
            self.finished_at_destroy: bool | None = None
            self.closed_while_running = None
            self.create_timer(0.01, self._tick)

        def _tick(self):
            if self.started.is_set():
                return
            self.started.set()
            time.sleep(CALLBACK_S)
            self.finished = True

        def close(self):
            self.closed_while_running = not self.finished

        def destroy_node(self):
            self.finished_at_destroy = self.finished
            return super().destroy_node()

    return SlowNode()


def _spin_until_started(graph, node) -> None:
    ex = graph._executor()
    t_end = time.monotonic() + 30.0      # hang guard only
    while not node.started.is_set() and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    assert node.started.is_set()


def test_close_waits_for_a_running_callback(ros_context):
    from residual_estimator_ros.nodes.graph import Graph

    g = Graph(ros_context, [], {})
    node = _slow_node(ros_context)
    g.nodes["window"] = node           # a processing node: closed and destroyed in STOP_ORDER
    _spin_until_started(g, node)
    g.close()
    assert node.finished_at_destroy is True
    assert node.closed_while_running is False
    assert g.nodes == {}


def test_join_callbacks_without_executor_work(ros_context):
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    assert join_callbacks(SingleThreadedExecutor(context=ros_context))
    ex = MultiThreadedExecutor(num_threads=2, context=ros_context)
    assert join_callbacks(ex)
    ex.shutdown(timeout_sec=1.0)


def test_join_callbacks_gives_up_after_its_timeout(ros_context):
    from residual_estimator_ros.nodes.graph import Graph

    g = Graph(ros_context, [], {})
    node = _slow_node(ros_context)
    g.nodes["window"] = node
    _spin_until_started(g, node)
    assert join_callbacks(g._executor(), timeout_s=0.0) is False
    assert join_callbacks(g._executor(), timeout_s=30.0) is True and node.finished
    g.close()


def test_single_node_spin_returns_after_its_running_callbacks(ros_context):
    """The node executables' spin (run_single_node: close and destroy follow it) joins too."""
    from residual_estimator_ros.nodes.common import ExecutorKind, spin

    node = _slow_node(ros_context)
    try:
        spin([node], ros_context, until=node.started.is_set, threads=4, executor=ExecutorKind.MULTI)
        assert node.finished
    finally:
        node.destroy_node()
