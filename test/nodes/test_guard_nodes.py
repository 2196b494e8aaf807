"""The control topic is guarded: a rogue /rgf/realtime publisher is reported by the rtmodel (ERROR with
its node name) and never reaches a consumer using the package's helper; parameters are read-only
unless they may change at run time (validated), use_sim_time is not switchable remotely."""

import time
from pathlib import Path

import pytest

from residual_estimator_ros.nodes.common import (AVERAGES, DIAGNOSTICS, REALTIME, ExecutorKind, data_qos,
                                                 join_callbacks, make_executor)

from helpers.rosutil import Collector, tiny_rtmodel, wait_for

pytestmark = pytest.mark.ros


def _averages(cycle):
    from residual_estimator_msgs.msg import CycleAverages

    a = CycleAverages()
    a.cycle = cycle
    a.engine_speed_rpm, a.intake_cam_phase_deg, a.exhaust_cam_phase_deg = 1500.0, 20.0, 20.0
    a.intake_manifold_pressure_pa, a.exhaust_manifold_pressure_pa = 0.6e5, 1.0e5
    a.intake_air_temperature_k, a.exhaust_temperature_k = 300.0, 900.0
    a.air_mass_flow_kg_s, a.fuel_mass_flow_kg_s = 0.03, 0.002
    return a


def _status(diags, prefix):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name.startswith(prefix):
                return st.level[0], st.message, {kv.key: kv.value for kv in st.values}
    return None, "", {}


def test_rogue_realtime_publisher_is_reported_and_rejected(ros_context):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, RealTimeRgf

    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode
    from residual_estimator_ros.nodes.stream_guard import GuardedRealtimeSubscription

    rt = RtModelNode(context=ros_context, params={"guard.period_s": 0.2, "diagnostics_period_s": 0.2},
                     model=tiny_rtmodel())
    cell = Node("rgf_testcell", context=ros_context)
    control = Node("control", context=ros_context)
    accepted = []
    helper = GuardedRealtimeSubscription(control, accepted.append, quarantine_s=0.5)
    diags = Collector(control, DiagnosticArray, DIAGNOSTICS, 100)
    pub = cell.create_publisher(CycleAverages, AVERAGES, data_qos(100))
    ex = MultiThreadedExecutor(4, context=ros_context)
    for n in (rt, cell, control):
        ex.add_node(n)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    rogue = None
    try:
        wait_for(lambda: pub.get_subscription_count() >= 1 and rt.pub.get_subscription_count() >= 1, spin,
                 what="graph")
        for c in range(10):
            pub.publish(_averages(c))
            spin()
        wait_for(lambda: len(accepted) >= 10, spin, what="genuine stream")
        assert [m.sequence for m in accepted] == list(range(1, 11))
        assert {m.publisher_id for m in accepted} == {rt.publisher_id}
        assert rt.publisher_id.startswith("rgf_rtmodel/")
        wait_for(lambda: _status(diags.msgs, "rgf_rtmodel")[0] is not None, spin, what="rtmodel diagnostics")
        assert _status(diags.msgs, "rgf_rtmodel")[0] == 0

        # the rogue: valid messages, rgf 0.95, the real calibration id, even the genuine publisher id
        rogue = Node("evil", context=ros_context)
        rpub = rogue.create_publisher(RealTimeRgf, REALTIME, data_qos(10))
        ex.add_node(rogue)
        wait_for(lambda: rpub.get_subscription_count() >= 1, spin, what="rogue matched")
        # the helper trusts nothing while the graph shows a foreign publisher; messages that arrive
        # before the graph shows it are judged by id and sequence alone (see docs/nodes.md)
        wait_for(lambda: helper.check_graph() == ["/evil"], spin, what="rogue in the consumer's graph")
        n_before = len(accepted)
        for k in range(30):
            m = RealTimeRgf()
            m.rgf, m.valid, m.in_range, m.calibration_id = 0.95, True, True, rt.cal_id
            m.publisher_id = rt.publisher_id if k % 2 else "evil/0123456789abcdef"
            m.sequence = 1000 + k
            rpub.publish(m)
            pub.publish(_averages(10 + k))   # the genuine stream goes on meanwhile
            spin()
        wait_for(lambda: "/evil" in _status(diags.msgs, "rgf_rtmodel")[1], spin, what="rtmodel reports the rogue")
        level, message, vals = _status(diags.msgs, "rgf_rtmodel")
        assert level == 2 and "foreign publisher" in message and vals["foreign_publisher./rgf/realtime"] == "/evil"
        wait_for(lambda: helper.counts()["rejected.foreign_in_graph"] > 0, spin, what="rogue messages rejected")
        assert all(m.rgf != 0.95 for m in accepted)           # nothing of the rogue reached the consumer

        # the rogue leaves: the genuine stream is accepted again, in sequence
        join_callbacks(ex)   # none of the rogue's callbacks still in a worker thread
        ex.remove_node(rogue)
        rogue.destroy_node()
        rogue = None
        wait_for(lambda: not helper.check_graph(), spin, what="rogue gone from the graph")
        n_mid = len(accepted)
        cyc = [40]

        def feed_one():  # the genuine stream goes on; the helper trusts it again after its quarantine
            pub.publish(_averages(cyc[0]))
            cyc[0] += 1
            for _ in range(2):
                spin()

        wait_for(lambda: len(accepted) >= n_mid + 10, feed_one, timeout_s=60,
                 what=lambda: f"genuine stream after the rogue: rtmodel at {rt.sequence}, last accepted "
                              f"{accepted[-1].sequence}, {helper.counts()}, graph {helper.foreign_in_graph}")
        seqs = [m.sequence for m in accepted]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)   # late genuine ones may come first
        assert all(m.publisher_id == rt.publisher_id and m.rgf != 0.95 for m in accepted)
        assert n_before == 10
    finally:
        join_callbacks(ex)
        if rogue is not None:
            rogue.destroy_node()
        ex.shutdown()
        for n in (rt, cell, control):
            n.destroy_node()


def test_replayed_realtime_stream_is_rejected(ros_context):
    """A player replaying a recorded /rgf/realtime (old publisher id, old sequence numbers)."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import RealTimeRgf

    from residual_estimator_ros.nodes.stream_guard import GuardedRealtimeSubscription

    replay = Node("rgf_player", context=ros_context)
    control = Node("control", context=ros_context)
    got = []
    helper = GuardedRealtimeSubscription(control, got.append)
    pub = replay.create_publisher(RealTimeRgf, REALTIME, data_qos(10))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(replay)
    ex.add_node(control)
    try:
        wait_for(lambda: pub.get_subscription_count() >= 1, lambda: ex.spin_once(timeout_sec=0.05), what="match")
        for k in range(5):
            m = RealTimeRgf()
            m.publisher_id, m.sequence, m.rgf = "rgf_rtmodel/00000000deadbeef", k + 1, 0.2
            pub.publish(m)
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        assert got == [] and helper.counts()["rejected.foreign_in_graph"] == 5
    finally:
        ex.shutdown()
        replay.destroy_node()
        control.destroy_node()


@pytest.mark.parametrize("kind", [ExecutorKind.SINGLE, ExecutorKind.EVENTS], ids=["single", "events"])
def test_parameters_read_only_validated_and_sim_time(ros_context, kind):
    """Parameter services on the executors the rtmodel executable may use (events: its default)."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode

    rt = RtModelNode(context=ros_context, params={}, model=tiny_rtmodel())
    other = Node("someone", context=ros_context)
    ex = make_executor(kind, ros_context)
    ex.add_node(rt)
    ex.add_node(other)
    client = AsyncParameterClient(other, "rgf_rtmodel")
    try:
        wait_for(lambda: client.services_are_ready(), lambda: ex.spin_once(timeout_sec=0.05), what="services")

        def remote_set(name, value):
            fut = client.set_parameters([Parameter(name, value=value)])
            ex.spin_until_future_complete(fut, timeout_sec=30)
            return fut.result().results[0]

        r = remote_set("calibration", "/etc/passwd")
        assert not r.successful and "read-only" in r.reason
        assert rt.p["calibration"] == "gm42_l6_demo.json"
        r = remote_set("log_throttle_s", -1.0)
        assert not r.successful and "in [0.0, 3600.0]" in r.reason
        r = remote_set("log_throttle_s", "fast")
        assert not r.successful and "must be float" in r.reason
        r = remote_set("log_throttle_s", 5.0)
        assert r.successful and rt.p["log_throttle_s"] == 5.0
        r = remote_set("use_sim_time", True)
        assert not r.successful and "read-only" in r.reason
        assert rt.get_parameter("use_sim_time").value is False
    finally:
        ex.shutdown()
        other.destroy_node()
        rt.destroy_node()
    allowed = RtModelNode(context=ros_context, params={"allow_sim_time_switch": True}, model=tiny_rtmodel())
    try:
        assert allowed.set_parameters([Parameter("use_sim_time", value=True)])[0].successful
    finally:
        allowed.destroy_node()


@pytest.mark.parametrize("name", ["../../x", "/tmp/evil_bag", "a/b", "..", "x/../../y"])
def test_recorder_refuses_bag_names_outside_output_dir(ros_context, tmp_path, name):
    from residual_estimator_ros.nodes.common import NodeStartError
    from residual_estimator_ros.nodes.recorder_node import RecorderNode

    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(NodeStartError, match="bag_name"):
        RecorderNode(context=ros_context, params={"output_dir": str(out), "bag_name": name})
    assert not (tmp_path / "x").exists() and not (tmp_path / "a" / "x").exists()
    assert not Path("/tmp/evil_bag").exists()
