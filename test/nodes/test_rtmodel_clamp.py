"""Bad input contract of rgf_rtmodel: a clamped input gives in_range = false, and the message
says which inputs were clamped and the values the model used; an in-range input says none; a
model RGF above the calibration's output limit is flagged as "rgf" and published unclamped."""

import dataclasses
import math
import time

import numpy as np
import pytest

from residual_estimator_ros.nodes.common import AVERAGES, REALTIME, ExecutorKind, data_qos, make_executor
from residual_estimator_ros.nodes.convert import to_msg

from helpers.rosutil import Collector, spin_nodes, tiny_rtmodel, wait_discovered, wait_for
from helpers.synth import averages

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("kind", list(ExecutorKind), ids=[k.value for k in ExecutorKind])
def test_realtime_message_names_the_clamped_inputs(ros_context, kind):
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, RealTimeRgf

    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode

    # output limit 0.095: the model reads 0.072 at MAP 0.9 bar, 0.099 at 0.3 bar, 0.117 at the clamped 0.2 bar
    model = dataclasses.replace(tiny_rtmodel(), p_int_min_pa=np.full((2, 2, 2), 2.0e4), rgf_max=0.095,
                                calibration_id="")
    node = RtModelNode(context=ros_context, params={"diagnostics_period_s": 0.2}, model=model)
    feeder = Node("clamp_feeder", context=ros_context)
    pub = feeder.create_publisher(CycleAverages, AVERAGES, data_qos(50))
    rts = Collector(feeder, RealTimeRgf, REALTIME)
    ex = make_executor(kind, ros_context)
    spin = spin_nodes(ex, node, feeder)
    try:
        wait_discovered(spin, pub, node.pub)
        cases = {1: averages(1),                                     # in range
                 2: averages(2, rpm=2500.0),                         # speed above the calibrated range
                 3: averages(3, map_pa=1.5e4, intake_phase=-5.0),    # MAP and intake phase below
                 4: averages(4, map_pa=math.nan),                    # invalid: NaN, not a clamp
                 5: averages(5, map_pa=0.3e5)}                       # inputs in range, RGF above the limit
        for c, a in cases.items():
            pub.publish(to_msg(a, frame_id="cell", stamp_ns=time.time_ns()))
            wait_for(lambda c=c: any(r.cycle == c for r in rts.msgs), spin, what=f"realtime cycle {c}")
    finally:
        ex.remove_node(feeder)
        ex.remove_node(node)
        feeder.destroy_node()
        node.destroy_node()
    by = {r.cycle: r for r in rts.msgs}
    ok = by[1]
    assert ok.valid and ok.in_range and ok.clamped_inputs == ""
    assert (ok.model_engine_speed_rpm, ok.model_intake_pressure_pa) == (1400.0, 0.9e5)
    hi = by[2]
    assert hi.valid and not hi.in_range and hi.clamped_inputs == "engine_speed_rpm"
    assert hi.model_engine_speed_rpm == 2000.0 and hi.engine_speed_rpm == 2500.0
    assert hi.rgf == pytest.approx(model.evaluate(2000.0, 10.0, 5.0, 0.9e5, 1.02e5)[0])
    lo = by[3]
    assert not lo.in_range and lo.clamped_inputs.split(",")[-1] == "rgf"
    assert set(lo.clamped_inputs.split(",")[:-1]) == {"intake_cam_phase_deg", "intake_pressure_pa"}
    assert lo.model_intake_cam_phase_deg == 0.0 and lo.model_intake_pressure_pa == 2.0e4
    limited = by[5]
    assert limited.valid and not limited.in_range and limited.clamped_inputs == "rgf"
    assert limited.rgf == model.evaluate(1400.0, 10.0, 5.0, 0.3e5, 1.02e5)[0] > model.rgf_max  # unclamped
    assert limited.model_intake_pressure_pa == limited.intake_pressure_pa == 0.3e5
    bad = by[4]
    assert not bad.valid and math.isnan(bad.rgf) and math.isnan(bad.model_intake_pressure_pa)
