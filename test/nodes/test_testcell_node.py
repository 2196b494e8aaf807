"""Test-cell node: streams a saved TestCellRecord at engine timing (scaled), cycle numbering, values."""

import time

import numpy as np
import pytest

from residual_estimator_ros.nodes.common import AVERAGES, PRESSURE, data_qos

from helpers.rosutil import wait_for
from helpers.synth import trace

pytestmark = pytest.mark.ros


def make_record(path, n_cycles=4, ncyl=3, rpm=1500.0):
    """A TestCellRecord (testcell/sensors.py) filled with synthetic arrays, saved as .npz."""
    from residual_estimator_ros.testcell.sensors import RECORD_ARRAYS, TestCellRecord

    nsamp = 1440
    dims = {"c": n_cycles, "n": ncyl, "s": nsamp}
    arrays = {k: np.zeros([dims[d] for d in v]) for k, v in RECORD_ARRAYS.items()}
    arrays["cycle"] = np.arange(n_cycles, dtype=np.int64)
    arrays["pressure_pa"] = np.stack([[trace(p_ivc_pa=0.9e5 + 1e3 * i + 10 * c) for c in range(ncyl)]
                                      for i in range(n_cycles)])
    arrays["rpm"] = np.full(n_cycles, rpm)
    arrays["map_pa"] = 0.9e5 + np.arange(n_cycles)
    arrays["pexh_pa"] = np.full(n_cycles, 1.02e5)
    arrays["t_int_k"] = np.full(n_cycles, 298.0)
    arrays["t_exh_tc_k"] = np.full(n_cycles, 880.0)
    arrays["airflow_kg_s"] = np.full(n_cycles, 0.03)
    arrays["fuel_flow_kg_s"] = np.full(n_cycles, 0.002)
    arrays["intake_phase_deg"] = np.full(n_cycles, 20.0)
    arrays["exhaust_phase_deg"] = np.full(n_cycles, 10.0)
    arrays["rgf_true"] = np.full(n_cycles, 0.2)
    rec = TestCellRecord(engine="test", case="synthetic", n_cylinders=ncyl, theta_start_deg=-360.0,
                         theta_step_deg=0.5, fuel="gasoline", afr=14.5, arrays=arrays)
    return rec.save(path)


def test_testcell_streams_record(ros_context, tmp_path):
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

    from residual_estimator_ros.nodes.testcell_node import TestCellNode

    f = make_record(tmp_path / "rec.npz")
    sink = Node("sink", context=ros_context)
    got_p, got_a = [], []
    sink.create_subscription(CylinderPressureCycle, PRESSURE, got_p.append, data_qos(500))
    sink.create_subscription(CycleAverages, AVERAGES, got_a.append, data_qos(100))
    # 1500 rpm = 80 ms per cycle; speedup 2 -> 40 ms
    t_start_s = time.time()
    node = TestCellNode(context=ros_context, params={"records": [str(f)], "speedup": 2.0, "first_cycle": 100,
                                                     "loop_schedule": False})
    ex = MultiThreadedExecutor(3, context=ros_context)
    ex.add_node(node)
    ex.add_node(sink)
    try:
        wait_for(node.done.is_set, lambda: ex.spin_once(timeout_sec=0.05), what="stream done")
        wait_for(lambda: len(got_a) == 4 and len(got_p) == 12, lambda: ex.spin_once(timeout_sec=0.05),
                 what="delivery")
        assert [m.cycle for m in got_a] == [100, 101, 102, 103]
        assert sorted((m.cycle, m.cylinder) for m in got_p) == [(c, k) for c in range(100, 104) for k in (1, 2, 3)]
        assert got_a[2].intake_manifold_pressure_pa == pytest.approx(0.9e5 + 2)
        assert got_a[0].exhaust_temperature_k == pytest.approx(880.0)
        p = next(m for m in got_p if m.cycle == 101 and m.cylinder == 3)
        np.testing.assert_allclose(p.pressure_pa, trace(p_ivc_pa=0.9e5 + 1e3 + 20))
        assert p.theta_step_deg == 0.5 and not p.pegged and p.engine_speed_rpm == 1500.0
        assert node.truth[0] == pytest.approx(0.2) and node.cycles_published == 4
        # paced at 80 ms / speedup 2 = 40 ms per cycle on an absolute schedule: the 4th cycle cannot
        # be stamped before 4 x 40 ms after the node started (load only delays it; arrival gaps
        # are not checked, delivery may bunch up on a loaded machine)
        last = got_a[-1].header.stamp.sec + 1e-9 * got_a[-1].header.stamp.nanosec
        assert last - t_start_s >= 4 * 0.040
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        sink.destroy_node()


def test_testcell_bad_schedule_is_a_clear_error(ros_context):
    from residual_estimator_ros.nodes.common import NodeStartError
    from residual_estimator_ros.nodes.testcell_node import TestCellNode

    with pytest.raises(NodeStartError, match="schedule"):
        TestCellNode(context=ros_context, params={"schedule.case": ["8", "8"], "schedule.duration_s": [1.0, 2.0, 3.0]})
    with pytest.raises(NodeStartError, match="not found"):
        TestCellNode(context=ros_context, params={"records": ["/nonexistent.npz"]})
