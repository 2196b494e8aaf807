"""Fuzz of the cycle-ordering nodes themselves (rgf_rtmodel, rgf_estimator): every counter
discontinuity and bad-averages kind, fed straight into the subscription callbacks (no DDS
timing involved), each asserting the node keeps publishing, counts the reason and never
marks an output from bad input as good. The estimator's worker is replaced by a counting
stand-in (thread mode) so that the queue, shutdown and ordering logic is tested, not the
physics (that is test/estimate/ and test/estimate/test_plausibility.py).
"""

from __future__ import annotations

import copy

import dataclasses
import math
import threading

import pytest

from helpers.rosutil import tiny_rtmodel
from helpers.synth import averages


def averages_msg(av):
    """A CycleAverages message from a record, stamped now (source time)."""
    import time

    from residual_estimator_ros.nodes.convert import to_msg

    av.stamp_ns = time.time_ns()
    return to_msg(av)

pytestmark = pytest.mark.ros


class _Pub:
    """Stands in for a publisher: keeps what the node published."""

    def __init__(self):
        self.msgs = []

    def publish(self, m):
        # a copy: rclpy serializes at publish, and the real-time node reuses its message object
        self.msgs.append(copy.deepcopy(m))

    def get_subscription_count(self):
        return 1


# ---------------------------------------------------------------- rtmodel
def _rt_node(ctx):
    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode

    node = RtModelNode(context=ctx, model=tiny_rtmodel(), params={"diagnostics_period_s": 100.0})
    node.pub = _Pub()
    return node


def _feed_rt(node, cycles, **changes):
    for c in cycles:
        av = dataclasses.replace(averages(c), **changes)
        node._on_averages(averages_msg(av), {})


RT_COUNTER = {   # cycle sequence after 5000..5009 -> expected reason, cycles that must come out valid
    "uint64_max_single": ([2 ** 64 - 1] + list(range(5010, 5020)), "cycle_outlier", range(5010, 5020)),
    "plus_200_single": ([5209] + list(range(5010, 5020)), "cycle_outlier", range(5010, 5020)),
    "bit_flip_single": ([5010 ^ (1 << 40)] + list(range(5010, 5020)), "cycle_outlier", range(5010, 5020)),
    "restart_to_1": (list(range(1, 11)), "cycle_counter_reset", range(2, 11)),
    "back_500": (list(range(4510, 4520)), "cycle_counter_reset", range(4511, 4520)),
    "back_20": (list(range(4990, 5000)), "cycle_counter_reset", range(4991, 5000)),
    "wrap": ([0, 1, 2, 3], "cycle_counter_reset", range(1, 4)),
    "forward_200": (list(range(5210, 5220)), "cycle_jump", range(5211, 5220)),
    "old_message_once": ([4000] + list(range(5010, 5015)), "cycle_outlier", range(5010, 5015)),
    "late_message_once": ([4990] + list(range(5010, 5015)), "out_of_order", range(5010, 5015)),
}


@pytest.mark.parametrize("kind", sorted(RT_COUNTER))
def test_rtmodel_cycle_counter(ros_context, kind):
    seq, reason, valid_after = RT_COUNTER[kind]
    node = _rt_node(ros_context)
    try:
        _feed_rt(node, range(5000, 5010))
        _feed_rt(node, seq)
        out = node.pub.msgs
        assert all(m.valid for m in out[:10])
        assert node.counter.counts[reason] >= 1, dict(node.counter.counts)
        if reason != "out_of_order":
            assert node.counter.counts.get("out_of_order", 0) == 0
        valid = {m.cycle for m in out[10:] if m.valid}
        # recovered within one cycle; the wild / first unconfirmed message is never valid
        assert set(valid_after) <= valid, (kind, sorted(valid))
        assert all(not m.valid and math.isnan(m.rgf) and m.reason for m in out[10:] if m.cycle not in valid_after)
        st, summary, vals = node._collect()
        assert reason in summary or f"invalid.{reason}" in vals
    finally:
        node.destroy_node()


RT_BAD_AVG = {
    "map_nan": (dict(intake_manifold_pressure_pa=math.nan), "averages_missing"),
    "map_bar": (dict(intake_manifold_pressure_pa=0.9), "averages_unit_slip"),
    "pexh_kpa": (dict(exhaust_manifold_pressure_pa=102.0), "averages_unit_slip"),
    "speed_out": (dict(engine_speed_rpm=1e6), "averages_out_of_range"),
    "speed_nan": (dict(engine_speed_rpm=math.nan), "averages_missing"),
    "cam_nan": (dict(intake_cam_phase_deg=math.nan), "averages_missing"),
    "cam_huge": (dict(exhaust_cam_phase_deg=-400.0), "averages_out_of_range"),
    "map_huge": (dict(intake_manifold_pressure_pa=1e9), "averages_out_of_range"),
}


@pytest.mark.parametrize("kind", sorted(RT_BAD_AVG))
def test_rtmodel_bad_averages(ros_context, kind):
    changes, reason = RT_BAD_AVG[kind]
    node = _rt_node(ros_context)
    try:
        _feed_rt(node, range(1, 4))
        _feed_rt(node, [4], **changes)
        _feed_rt(node, range(5, 8))
        out = {m.cycle: m for m in node.pub.msgs}
        assert not out[4].valid and math.isnan(out[4].rgf) and out[4].reason == reason
        assert all(out[c].valid for c in (1, 2, 3, 5, 6, 7))
        assert node.counter.counts[reason] == 1
        # freshness: every output carries its input's stamp and the source -> publish latency
        m = out[5]
        assert (m.input_stamp.sec, m.input_stamp.nanosec) != (0, 0) and m.input_to_publish_latency_s >= 0.0
    finally:
        node.destroy_node()


def test_rtmodel_gap_counted_as_lost_messages(ros_context):
    node = _rt_node(ros_context)
    try:
        _feed_rt(node, [1, 2, 3, 7, 8])
        assert node.counter.counts["gap"] == 1 and node.messages_lost == 3
        assert node._collect()[2]["messages_lost"] == 3
    finally:
        node.destroy_node()


# ---------------------------------------------------------------- estimator
class _FakeWorker:
    """Counting stand-in for estimator_worker.estimate_window; blocks until released."""

    def __init__(self):
        self.gate = threading.Event()
        self.calls = []

    def __call__(self, w, n_cyl, cylinders, reset_warm=False):
        from residual_estimator_ros.nodes.estimator_worker import CylResult, WindowResult, failed_estimate

        self.calls.append((w.first_cycle, w.last_cycle, reset_warm))
        assert self.gate.wait(60.0), "hang guard"

        def good(c):
            e = failed_estimate(w.first_cycle, w.last_cycle, c, "ok")
            return dataclasses.replace(e, converged=True, rgf=0.2, rgf_sigma=0.01, iterations=1)
        return WindowResult(w.first_cycle, w.last_cycle, [CylResult(good(c)) for c in cylinders])


@pytest.fixture
def est_node(ros_context, monkeypatch):
    from residual_estimator_ros.nodes import estimator_node, estimator_worker

    fake = _FakeWorker()
    monkeypatch.setattr(estimator_worker, "init_worker", lambda *a, **k: None)
    monkeypatch.setattr(estimator_worker, "ping", lambda: "fake")
    monkeypatch.setattr(estimator_worker, "estimate_window", fake)
    nodes = []

    def make(**params):
        node = estimator_node.EstimatorNode(context=ros_context, params={
            "worker": "thread", "n_cylinders": 1, "diagnostics_period_s": 100.0, **params})
        node.pub = _Pub()
        nodes.append(node)
        return node, fake

    yield make
    fake.gate.set()
    for n in nodes:
        n.close()
        n.destroy_node()


def _window_msg(first, last):
    """A good one-cylinder CycleWindow (values not judged: the worker is a stand-in)."""
    from residual_estimator_ros.nodes.convert import to_msg
    from residual_estimator_ros.window.builder import EnsembleWindow

    from helpers.synth import trace

    w = EnsembleWindow(first_cycle=first, last_cycle=last, n_cycles=last - first + 1, ok=True, status="ok",
                       theta_start_deg=-360.0, theta_step_deg=0.5, pressure_pa={1: trace()}, pressure_cov={1: 0.0},
                       averages=averages(last))
    return to_msg(w, frame_id="cell", stamp_ns=0)


def _wait(pred):
    import time

    t_end = time.monotonic() + 60.0       # hang guard only
    while not pred():
        assert time.monotonic() < t_end, "hang guard"
        time.sleep(0.01)


def test_estimator_queue_is_bounded_and_drops_counted(est_node):
    node, fake = est_node(skip_when_busy=False, max_queued_windows=3)
    for k in range(8):                          # one in the worker, 3 waiting, 4 dropped
        node._on_window(_window_msg(10 * k + 1, 10 * k + 10))
    assert len(node._pending) == 3 and node.dropped == 4
    assert node.counter.counts["queue_full"] == 4
    failed = [m for m in node.pub.msgs if not m.converged]
    assert {m.first_cycle for m in failed} == {11, 21, 31, 41} and all("queue full" in m.status for m in failed)
    fake.gate.set()
    _wait(lambda: node.idle())
    done = {m.first_cycle for m in node.pub.msgs if m.converged}
    assert done == {1, 51, 61, 71}
    vals = node._collect()[2]
    assert vals["windows_dropped"] == 4 and vals["queued"] == 0 and vals["failed.queue_full"] == 4


def test_estimator_shutdown_counts_waiting_windows(est_node):
    node, fake = est_node(skip_when_busy=False, max_queued_windows=10)
    for k in range(4):                          # one in the worker, three waiting
        node._on_window(_window_msg(10 * k + 1, 10 * k + 10))
    closer = threading.Thread(target=node.close)
    closer.start()
    _wait(lambda: node.counter.counts.get("dropped_at_shutdown", 0) == 3)
    fake.gate.set()                             # let the running window finish
    closer.join(60.0)
    assert not closer.is_alive()
    # every window is accounted for: estimated, or published failed and counted at shutdown
    assert {m.first_cycle for m in node.pub.msgs if m.converged} == {1}
    failed = [m for m in node.pub.msgs if not m.converged]
    assert {m.first_cycle for m in failed} == {11, 21, 31} and all("shut down" in m.status for m in failed)


@pytest.mark.parametrize("seq, reason, reset_at", [
    ([(1, 10), (11, 20), (2 ** 64 - 10, 2 ** 64 - 1), (21, 30), (31, 40), (41, 50)], "cycle_outlier", None),
    ([(4991, 5000), (5001, 5010), (1, 10), (11, 20), (21, 30)], "cycle_counter_reset", 11),
    ([(1, 10), (11, 20), (50011, 50020), (50021, 50030)], "cycle_jump", 50021),
])
def test_estimator_window_cycle_order(est_node, seq, reason, reset_at):
    node, fake = est_node()
    fake.gate.set()
    for a, b in seq:
        node._on_window(_window_msg(a, b))
        _wait(lambda: node.idle())
    assert node.counter.counts[reason] >= 1, dict(node.counter.counts)
    resets = [c for c in fake.calls if c[2]]
    if reset_at is None:
        assert resets == [] and all(c[0] < 2 ** 63 for c in fake.calls)
        wild = [m for m in node.pub.msgs if m.first_cycle > 2 ** 63]
        assert wild and all(not m.converged and math.isnan(m.rgf) for m in wild)
    else:
        assert resets and resets[0][0] == reset_at    # warm starts forgotten at the new numbering


def test_estimate_carries_input_stamp(est_node):
    node, fake = est_node()
    fake.gate.set()
    msg = _window_msg(1, 10)
    msg.averages.header.stamp.sec = 1_700_000_000
    node._on_window(msg)
    _wait(lambda: node.idle())
    m = node.pub.msgs[-1]
    assert m.input_stamp.sec == 1_700_000_000 and m.input_age_s > 0.0
