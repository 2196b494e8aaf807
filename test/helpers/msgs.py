"""Serialized project messages and small bags for the record/replay/player tests (real CDR from rclpy's serializer)."""

from __future__ import annotations

import numpy as np

from residual_estimator_ros.record import BagWriter
from helpers.topics import AVERAGES, PRESSURE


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

SPACING_NS = 50_000_000  # 50 ms between recorded cycles of make_bag


def write_bag(bag, n=20, **kw):
    """n cycles of 2 pressure traces + averages at 1400 rpm timing; BagWriter options in kw."""
    w = BagWriter(bag, **kw)
    w.add_topic("/rgf/pressure", PRESSURE_T, [{"history": "keep_last", "depth": 10}])
    w.add_topic("/rgf/averages", AVERAGES_T)
    t = 1_700_000_000_000_000_000
    for c in range(n):
        for cyl in (1, 2):
            w.write("/rgf/pressure", pressure_cdr(c, cyl), t + cyl, t)
        w.write("/rgf/averages", averages_cdr(c), t + 5, t + 5)
        t += 85_714_286  # one cycle at 1400 rpm
    w.close()
    return w


def make_bag(path, n=10):
    """n cycles of 1 pressure trace + averages, SPACING_NS apart."""
    w = BagWriter(path)
    w.add_topic(PRESSURE, PRESSURE_T)
    w.add_topic(AVERAGES, AVERAGES_T)
    t = 1_000_000_000
    for c in range(n):
        w.write(PRESSURE, pressure_cdr(c, 1), t, t)
        w.write(AVERAGES, averages_cdr(c), t + 1000, t + 1000)
        t += SPACING_NS
    w.close()
