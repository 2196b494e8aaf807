"""Serialized project messages for the record/replay tests (real CDR from rclpy's serializer)."""

from __future__ import annotations

import numpy as np


def pressure_cdr(cycle: int, cyl: int, n: int = 1440) -> bytes:
    from rclpy.serialization import serialize_message

    from residual_estimator_ros.ingest.records import PressureCycle
    from residual_estimator_ros.nodes.convert import to_msg

    pc = PressureCycle(cycle=cycle, cylinder=cyl, engine_speed_rpm=1400.0, theta_start_deg=-360.0,
                       theta_step_deg=720.0 / n, pressure_pa=np.linspace(0.0, 1.0, n) * 1e6 + cycle,
                       sensor_id=f"ch{cyl}")
    return serialize_message(to_msg(pc, frame_id="cell"))


def averages_cdr(cycle: int) -> bytes:
    from rclpy.serialization import serialize_message

    from residual_estimator_ros.ingest.records import Averages
    from residual_estimator_ros.nodes.convert import to_msg

    vals = dict.fromkeys(Averages.value_fields(), 0.0)  # speed and MAP are what the tests read
    vals.update(engine_speed_rpm=1400.0, intake_manifold_pressure_pa=0.9e5 + cycle)
    return serialize_message(to_msg(Averages(cycle=cycle, **vals)))


PRESSURE_T = "residual_estimator_msgs/msg/CylinderPressureCycle"
AVERAGES_T = "residual_estimator_msgs/msg/CycleAverages"
