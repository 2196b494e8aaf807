"""Child for the recorder kill test: publishes CycleAverages at 100 Hz (cycle = 0, 1, 2 ...)."""

import sys
import time

import rclpy
from residual_estimator_msgs.msg import CycleAverages

from residual_estimator_ros.nodes.common import AVERAGES, data_qos

n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node("rgf_testcell")
pub = node.create_publisher(CycleAverages, AVERAGES, data_qos(1000))
while pub.get_subscription_count() < 1:
    time.sleep(0.05)
for c in range(n):
    m = CycleAverages()
    m.cycle = c
    m.engine_speed_rpm = 1400.0
    pub.publish(m)
    time.sleep(0.01)
time.sleep(600)
