"""window + rtmodel + recorder in one process: good data and every bad-input case end to end."""

import math
import time

import pytest

from residual_estimator_ros.nodes.common import data_qos
from residual_estimator_ros.nodes.convert import to_msg
from residual_estimator_ros.replay import BagReader

from helpers.topics import AVERAGES, DIAGNOSTICS, PRESSURE, REALTIME, WINDOW
from helpers.rosutil import Collector, diag_values, tiny_rtmodel, wait_for
from helpers.synth import averages, pressure_cycle

pytestmark = pytest.mark.ros
NCYL = 2


def bad_cycle(reason: str, c: int):
    """All messages of cycle c, with one of them bad in the way named by reason."""
    good = [(PRESSURE, pressure_cycle(c, cyl)) for cyl in range(1, NCYL + 1)] + [(AVERAGES, averages(c))]
    p = pressure_cycle(c, 1)
    a = averages(c)
    if reason == "nan_or_inf":
        p.pressure_pa[10] = math.nan
    elif reason == "inf":
        p.pressure_pa[10] = math.inf
    elif reason == "wrong_length":
        p.pressure_pa = p.pressure_pa[:-3]
    elif reason == "crank_step_mismatch":
        p = pressure_cycle(c, 1, step_deg=1.0)
    elif reason == "crank_start_mismatch":
        p = pressure_cycle(c, 1, start_deg=-359.0)
    elif reason == "pressure_unit_slip":
        p.pressure_pa = p.pressure_pa / 1e5  # bar sent as Pa
    elif reason == "pressure_out_of_range":
        p.pressure_pa = p.pressure_pa * 1e5  # bar->Pa applied twice
    elif reason == "averages_missing":
        a.air_mass_flow_kg_s = math.nan
        return good[:-1] + [(AVERAGES, a)]
    elif reason == "averages_unit_slip":
        a.intake_manifold_pressure_pa = 0.9  # bar sent as Pa
        return good[:-1] + [(AVERAGES, a)]
    elif reason == "cylinder_out_of_range":
        return [(PRESSURE, pressure_cycle(c, 9))] + good  # an extra, impossible cylinder: the cycle survives
    return [(PRESSURE, p)] + good[1:]


BAD = ["nan_or_inf", "inf", "wrong_length", "crank_step_mismatch", "crank_start_mismatch", "pressure_unit_slip",
       "pressure_out_of_range", "averages_missing", "averages_unit_slip", "cylinder_out_of_range"]


def test_graph_good_and_bad_inputs(ros_context, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleWindow, RealTimeRgf

    from residual_estimator_ros.nodes.graph import Graph

    params = {
        "rgf_window": {"ingest.n_cylinders": NCYL, "window.n_cycles": 2, "window.max_pending_cycles": 2,
                       "diagnostics_period_s": 0.2},
        "rgf_rtmodel": {"diagnostics_period_s": 0.2},
        "rgf_recorder": {"output_dir": str(tmp_path), "bag_name": "session", "diagnostics_period_s": 0.2,
                         "chunk_interval_s": 0.1},
    }
    g = Graph(ros_context, ["window", "rtmodel", "recorder"], params, {"rtmodel": {"model": tiny_rtmodel()}})
    feeder = Node("feeder", context=ros_context)
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

    pub_p = feeder.create_publisher(CylinderPressureCycle, PRESSURE, data_qos(500))
    pub_a = feeder.create_publisher(CycleAverages, AVERAGES, data_qos(100))
    wins = Collector(feeder, CycleWindow, WINDOW)
    rts = Collector(feeder, RealTimeRgf, REALTIME)
    diags = Collector(feeder, DiagnosticArray, DIAGNOSTICS)
    ex = g._executor()
    ex.add_node(feeder)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    try:
        # window node, rtmodel and recorder subscribe both topics: 3 + 2 subscriptions
        wait_for(lambda: pub_p.get_subscription_count() >= 2 and pub_a.get_subscription_count() >= 3, spin,
                 what="discovery")
        sent = 0

        def send(topic, item):
            nonlocal sent
            (pub_p if topic == PRESSURE else pub_a).publish(to_msg(item, frame_id="cell", stamp_ns=time.time_ns()))
            sent += 1

        wn = g["window"].pipeline

        def settle():
            # topics are not ordered with respect to each other; a real test cell spaces cycles
            # by tens of ms, so let the window node take each cycle before the next one
            wait_for(lambda: wn.received_pressure + wn.received_averages >= sent, spin, what="window input")

        def good_cycle(c, **akw):
            for cyl in range(1, NCYL + 1):
                send(PRESSURE, pressure_cycle(c, cyl))
            send(AVERAGES, averages(c, **akw))
            settle()

        for c in range(1, 5):
            good_cycle(c)
        wait_for(lambda: len(wins.msgs) >= 2, spin, what="2 good windows")
        assert all(w.ok for w in wins.msgs) and len(wins.msgs[0].pressure_pa) == NCYL * 1440
        for c, reason in enumerate(BAD, start=5):           # cycles 5..14, one bad message each
            for topic, item in bad_cycle(reason, c):
                send(topic, item)
            settle()
        good_cycle(15)                                     # window 14..15 (14 only had an extra cylinder 9)
        good_cycle(16)
        send(PRESSURE, pressure_cycle(16, 1))              # duplicate
        send(PRESSURE, pressure_cycle(2, 1))               # out of order (old cycle)
        settle()
        good_cycle(17)
        for c in (20, 21):                                 # gap 18..19
            good_cycle(c)
        for cyl in range(1, NCYL + 1):                     # cycle 22 without averages
            send(PRESSURE, pressure_cycle(22, cyl))
        settle()
        good_cycle(23)
        good_cycle(24)
        # messages on different topics are not ordered with respect to each other: make sure
        # cycle 22 was given up before its averages arrive
        wait_for(lambda: any(w.last_cycle == 24 for w in wins.msgs), spin, what="window 23..24")
        send(AVERAGES, averages(22))                       # stale: cycle 22 was given up
        good_cycle(25, intake_phase=10.0)
        good_cycle(26, intake_phase=16.0)                  # cam moved inside the window 25..26
        good_cycle(27)
        good_cycle(28)
        wait_for(lambda: any(w.last_cycle == 28 for w in wins.msgs), spin, what="window 27..28")
        expected_reasons = (set(BAD) - {"inf"}) | {"cycle_has_rejected_input",
            "duplicate", "out_of_order", "gap", "averages_not_received", "averages_stale",
            "operating_point_change"}
        def reported():
            return {k.split(".")[1] for k in diag_values(diags.msgs, "rgf_window")
                    if k.startswith("rejected.") and k.count(".") == 1}
        try:
            wait_for(lambda: expected_reasons <= reported(), spin, what="all reasons on /diagnostics")
        except AssertionError:
            raise AssertionError(f"missing on /diagnostics: {expected_reasons - reported()}") from None
        dv = diag_values(diags.msgs, "rgf_window")
        assert "rejected.nan_or_inf.last" in dv and "NaN/inf" in dv["rejected.nan_or_inf.last"]
        assert int(dv["rejected.nan_or_inf"]) == 2
        rejected = [w for w in wins.msgs if not w.ok]
        assert len(rejected) == 1 and "intake cam phase moved 6.00 deg" in rejected[0].status
        assert len(rejected[0].pressure_pa) == 0
        # no window was built from any cycle that had a bad input
        good_ranges = [(w.first_cycle, w.last_cycle) for w in wins.msgs if w.ok]
        assert good_ranges == [(1, 2), (3, 4), (14, 15), (16, 17), (20, 21), (23, 24), (27, 28)]
        assert int(dv["rejected.cycle_has_rejected_input"]) == 9
        # rtmodel: valid for good averages, invalid (NaN) for the bad ones, keeps running
        wait_for(lambda: any(r.cycle == 28 for r in rts.msgs), spin, what="rtmodel cycle 28")
        bad_rt = [r for r in rts.msgs if not r.valid]
        # cycle 12 lacks air flow, which the real-time model does not use; cycle 13's MAP is in bar
        assert {r.cycle for r in bad_rt} == {13} and all(math.isnan(r.rgf) for r in bad_rt)
        assert {r.cycle for r in rts.msgs} == set(range(1, 29)) - {18, 19, 22}  # 22: averages came late
        good_rt = [r for r in rts.msgs if r.valid]
        model = tiny_rtmodel()
        exp, _ = model.evaluate(1400.0, 10.0, 5.0, 0.9e5, 1.02e5)
        assert good_rt[0].rgf == pytest.approx(exp) and good_rt[0].calibration_id == model.calibration_id
        rd = diag_values(diags.msgs, "rgf_rtmodel")
        # timing figures are reported (their size is the benchmark's business, bench_graph.py):
        # receipt -> publish contains callback entry -> publish
        assert float(rd["compute_p50_ms"]) > 0 and float(rd["latency_p99_ms"]) >= float(rd["compute_p50_ms"])
        # recorder: every message that was sent, bad ones included, raw
        rec = g["recorder"]
        wait_for(lambda: rec.writer.topic_counts().get(PRESSURE, 0) + rec.writer.topic_counts().get(AVERAGES, 0)
                 >= sent, spin, what="recorder caught up")
    finally:
        ex.remove_node(feeder)
        g.close()
        feeder.destroy_node()
    bag = BagReader(tmp_path / "session")
    counts = {t: i.message_count for t, i in bag.topics().items()}
    assert counts[PRESSURE] + counts[AVERAGES] == sent
    assert counts[WINDOW] == len(wins.msgs) and counts[DIAGNOSTICS] > 0
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import CylinderPressureCycle as P
    recorded_nan = [deserialize_message(m.data, P) for m in bag.messages([PRESSURE])]
    nan_msg = next(m for m in recorded_nan if m.cycle == 5 and m.cylinder == 1)
    assert math.isnan(nan_msg.pressure_pa[10])  # the raw bad message is in the bag, unchanged
