"""The graph's counting publisher (nodes/common.py): counts what it published, and a publish on a
publisher destroyed while the graph closes (a callback still running in an executor worker thread)
is dropped without a traceback and not counted; any other error still raises."""

import pytest
from rclpy._rclpy_pybind11 import InvalidHandle

from residual_estimator_ros.nodes.common import _CountingPublisher


class _Pub:
    topic_name = "/rgf/realtime"

    def __init__(self, error=None):
        self.sent, self.error = [], error

    def publish(self, msg):
        if self.error is not None:
            raise self.error
        self.sent.append(msg)


def test_counts_what_it_published():
    counts = {}
    p = _CountingPublisher(_Pub(), counts)
    assert counts == {"/rgf/realtime": 0}
    p.publish(1)
    p.publish(2)
    assert counts["/rgf/realtime"] == 2 and p.sent == [1, 2]


def test_publish_after_destruction_is_dropped_and_not_counted():
    counts = {}
    p = _CountingPublisher(_Pub(InvalidHandle("cannot use Destroyable because destruction was requested")), counts)
    p.publish(1)
    assert counts["/rgf/realtime"] == 0


def test_other_errors_still_raise():
    p = _CountingPublisher(_Pub(TypeError("wrong message type")), {})
    with pytest.raises(TypeError):
        p.publish(1)
