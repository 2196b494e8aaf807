"""Child process: publish every project message type until killed (or 30 s)."""

import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from helpers.msg_samples import samples


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("xproc_publisher")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(type(msg), topic, qos), msg) for topic, msg in samples().items()]
    deadline = time.monotonic() + 150.0   # the parent terminates it once everything arrived
    while time.monotonic() < deadline:
        for pub, msg in pubs:
            if pub.get_subscription_count() > 0:
                pub.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
