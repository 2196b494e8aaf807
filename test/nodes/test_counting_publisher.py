"""The graph's counting publisher (nodes/common.py): counts what it published; a publish that
fails raises and is not counted. (A callback still running in an executor worker thread when the
graph closes is joined by Graph.close before its node is destroyed: test_graph_close.py.)"""

import pytest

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


def test_a_failed_publish_raises_and_is_not_counted():
    counts = {}
    p = _CountingPublisher(_Pub(TypeError("wrong message type")), counts)
    with pytest.raises(TypeError):
        p.publish(1)
    assert counts["/rgf/realtime"] == 0
