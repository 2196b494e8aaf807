"""Estimator node: worker process, warm start, failed windows published as failed, never as a number."""

import math

import pytest

from residual_estimator_ros.nodes.common import DIAGNOSTICS, ESTIMATE, WINDOW, data_qos
from residual_estimator_ros.nodes.convert import to_msg
from residual_estimator_ros.window.builder import EnsembleWindow

from helpers.rosutil import Collector, diag_values, spin_nodes, wait_discovered, wait_for

pytestmark = pytest.mark.ros


def test_estimator_node(ros_context):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleWindow, ResidualEstimate

    from residual_estimator_ros.nodes.estimator_node import EstimatorNode

    from helpers.physwin import case6_window

    good, truth = case6_window(1)
    node = EstimatorNode(context=ros_context, params={"engine": "gm42_l6", "n_cylinders": 1, "worker": "process",
                                                      "diagnostics_period_s": 0.2,
                                                      "estimator.compute_sigma": True})
    feeder = Node("feeder", context=ros_context)
    pub = feeder.create_publisher(CycleWindow, WINDOW, data_qos(50))
    est = Collector(feeder, ResidualEstimate, ESTIMATE)
    diags = Collector(feeder, DiagnosticArray, DIAGNOSTICS)
    ex = MultiThreadedExecutor(4, context=ros_context)
    spin = spin_nodes(ex, node, feeder)
    try:
        wait_discovered(spin, pub, node.pub)
        rejected = EnsembleWindow(first_cycle=11, last_cycle=20, n_cycles=10, ok=False,
                                  status="operating_point_change: cycles 11..20: intake cam phase moved 4.00 deg")
        pub.publish(to_msg(rejected, frame_id="cell", stamp_ns=0))
        pub.publish(to_msg(good, frame_id="cell", stamp_ns=0))
        wait_for(lambda: len(est.msgs) >= 4, spin, timeout_s=120.0, what="estimates")
        by = {(m.first_cycle, m.cylinder): m for m in est.msgs}
        for cyl in (1, 0):
            f = by[(11, cyl)]
            assert not f.converged and math.isnan(f.rgf) and "intake cam phase moved" in f.status
            g = by[(1, cyl)]
            assert g.converged and g.status.startswith("ok"), g.status  # "ok" or "ok; <note>" (e.g. 1-sigma re-solved)
            assert abs(g.rgf - truth) < 0.005 and 0 < g.rgf_sigma < 0.05
        assert by[(1, 0)].rgf == pytest.approx(by[(1, 1)].rgf)  # one cylinder: engine mean = that cylinder
        # a second, slightly different window warm-starts from the first
        good2 = EnsembleWindow(**{**good.__dict__, "first_cycle": 21, "last_cycle": 30})
        pub.publish(to_msg(good2, frame_id="cell", stamp_ns=0))
        wait_for(lambda: any(m.first_cycle == 21 for m in est.msgs if m.cylinder == 0), spin, timeout_s=60.0,
                 what="second estimate")
        w2 = next(m for m in est.msgs if m.first_cycle == 21 and m.cylinder == 0)
        assert w2.converged and w2.iterations <= by[(1, 1)].iterations
        wait_for(lambda: diag_values(diags.msgs, "rgf_estimator").get("windows_estimated") == "2", spin,
                 what="diagnostics")
        d = diag_values(diags.msgs, "rgf_estimator")
        assert int(d["failed.operating_point_change"]) == 1 and float(d["solve_s_p50"]) > 0
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        feeder.destroy_node()
