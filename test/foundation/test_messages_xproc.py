"""Every project message type crosses a process boundary intact (isolated DDS domain, loopback)."""

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import child_env
from helpers.msg_samples import samples

pytestmark = pytest.mark.ros


def _fields_equal(a, b) -> bool:
    for name in a.get_fields_and_field_types():
        va, vb = getattr(a, name), getattr(b, name)
        if hasattr(va, "get_fields_and_field_types"):
            if not _fields_equal(va, vb):
                return False
        elif isinstance(va, float) and math.isnan(va):
            if not math.isnan(vb):
                return False
        elif hasattr(va, "__len__") and not isinstance(va, str):
            if not np.array_equal(np.asarray(va), np.asarray(vb)):
                return False
        elif va != vb:
            return False
    return True


def test_every_message_type_across_processes(ros_context):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    expected = samples()
    node = rclpy.create_node("xproc_subscriber", context=ros_context)
    received: dict[str, object] = {}
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    for topic, msg in expected.items():
        node.create_subscription(type(msg), topic, lambda m, t=topic: received.setdefault(t, m), qos)
    child = subprocess.Popen([sys.executable, "-m", "helpers.xproc_publisher"], env=child_env())
    try:
        executor = rclpy.executors.SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        # hang guard only (generous: on a loaded machine the child needs seconds to import rclpy);
        # discovery itself is typically < 0.3 s
        deadline = time.monotonic() + 120.0
        while len(received) < len(expected) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            assert child.poll() is None, "publisher child died"
    finally:
        child.terminate()
        try:
            child.wait(timeout=60)
        except subprocess.TimeoutExpired:   # a child stuck in start-up under load: kill it
            child.kill()
            child.wait(timeout=60)
    missing = sorted(set(expected) - set(received))
    assert not missing, f"not received within 120 s: {missing}"
    for topic, msg in expected.items():
        assert _fields_equal(msg, received[topic]), topic
    node.destroy_node()
