"""rgf_rtmodel on every executor of ``ExecutorKind`` (single, multi, events): each one delivers a
RealTimeRgf for every CycleAverages with the middleware's receipt stamp in the latency, runs the
diagnostics timer, and the executable stops cleanly on SIGINT (exit 130, no traceback)."""

from __future__ import annotations

import inspect
import signal
import subprocess
import sys
import threading
import time

import pytest

from residual_estimator_ros.nodes.common import (AVERAGES, DIAGNOSTICS, REALTIME, ExecutorKind, MessageInfoCallback,
                                                 data_qos, make_executor)
from residual_estimator_ros.nodes.convert import to_msg

from helpers.rosutil import Collector, spin_nodes, tiny_rtmodel, wait_discovered, wait_for
from helpers.synth import averages

KINDS = list(ExecutorKind)


def test_message_info_callback_takes_both_call_conventions():
    got = []
    cb = MessageInfoCallback(lambda msg, info: got.append((msg, info)))
    # rclpy's rule (Subscription.callback): one bindable argument = message only, else two = with info
    with pytest.raises(TypeError):
        inspect.signature(cb).bind(object())
    inspect.signature(cb).bind(object(), object())
    cb("m", {"received_timestamp": 7})      # Single/MultiThreadedExecutor: f(msg, info)
    cb(("m", {"received_timestamp": 8}))    # EventsExecutor of rclpy 7.1: f((msg, info))
    assert got == [("m", {"received_timestamp": 7}), ("m", {"received_timestamp": 8})]


def test_executor_choice_cli_over_params_file_over_default():
    from residual_estimator_ros.nodes.common import executor_choice

    single, events = ExecutorKind.SINGLE, ExecutorKind.EVENTS
    p = {"executor": "single", "calibration": "x.json"}
    assert executor_choice(None, p, events, "rgf_rtmodel") is single
    assert p == {"calibration": "x.json"}          # the runner's key, not a node parameter
    assert executor_choice(events, {"executor": "single"}, single, "rgf_rtmodel") is events
    assert executor_choice(None, {}, events, "rgf_rtmodel") is events
    with pytest.raises(SystemExit, match="executor: 'fast' is not one of single, multi, events"):
        executor_choice(None, {"executor": "fast"}, events, "rgf_rtmodel")


def test_unknown_executor_is_refused(capsys):
    from residual_estimator_ros.nodes.rtmodel_node import main

    with pytest.raises(SystemExit) as exc:
        main(["--executor", "fastest"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


@pytest.mark.ros
@pytest.mark.parametrize("kind", KINDS, ids=[k.value for k in KINDS])
def test_each_executor_delivers_realtime_for_averages(ros_context, kind):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, RealTimeRgf

    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode

    node = RtModelNode(context=ros_context, params={"diagnostics_period_s": 0.2}, model=tiny_rtmodel())
    feeder = Node("exec_feeder", context=ros_context)
    pub = feeder.create_publisher(CycleAverages, AVERAGES, data_qos(50))
    rts = Collector(feeder, RealTimeRgf, REALTIME)
    diags = Collector(feeder, DiagnosticArray, DIAGNOSTICS)
    ex = make_executor(kind, ros_context)
    spin = spin_nodes(ex, node, feeder)
    try:
        wait_discovered(spin, pub, node.pub)
        for c in range(1, 6):
            pub.publish(to_msg(averages(c), frame_id="cell", stamp_ns=time.time_ns()))
            wait_for(lambda c=c: any(r.cycle == c for r in rts.msgs), spin, what=f"realtime cycle {c}")
        mine = lambda: [a for a in diags.msgs if a.status[0].name.startswith("rgf_rtmodel")]  # noqa: E731
        wait_for(lambda: len(mine()) >= 2, spin, what="two diagnostics periods")
    finally:
        ex.shutdown()
        feeder.destroy_node()
        node.destroy_node()
    assert [r.cycle for r in rts.msgs] == [1, 2, 3, 4, 5]
    want = tiny_rtmodel().evaluate(1400.0, 10.0, 5.0, 0.9e5, 1.02e5)[0]
    assert all(r.valid and r.in_range and r.rgf == pytest.approx(want) for r in rts.msgs)
    assert node.counter.total() == 0
    # the message info reached the callback: receipt -> publish is longer than callback entry -> publish
    # (without the receive stamp the node would record the compute time for both)
    lat, comp = node.latency.values(), node.compute.values()
    assert len(lat) == 5 and (lat > comp).all()
    vals = {kv.key: kv.value for kv in mine()[-1].status[0].values}
    assert int(vals["published"]) == 5


def _rtmodel_process(kind: ExecutorKind) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.nodes.rtmodel_node", "--executor",
                             kind.value, "-p", "diagnostics_period_s:=0.5"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.ros
@pytest.mark.parametrize("kind", KINDS, ids=[k.value for k in KINDS])
def test_rtmodel_executable_serves_and_stops_on_sigint(ros_context, kind):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, RealTimeRgf

    proc = _rtmodel_process(kind)
    out: list[str] = []
    reader = threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True)
    reader.start()
    feeder = Node("rgf_testcell", context=ros_context)   # the publisher the rtmodel's topic guard expects
    pub = feeder.create_publisher(CycleAverages, AVERAGES, data_qos(50))
    rts = Collector(feeder, RealTimeRgf, REALTIME)
    diags = Collector(feeder, DiagnosticArray, DIAGNOSTICS)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(feeder)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    alive = lambda: proc.poll() is None or pytest.fail("".join(out))  # noqa: E731
    try:
        # hang guards only: the child imports rclpy and numpy and loads the calibration
        wait_for(lambda: alive() and pub.get_subscription_count() >= 1 and rts.sub.get_publisher_count() >= 1,
                 spin, timeout_s=120, what="the rgf_rtmodel process")
        for c in range(1, 4):
            pub.publish(to_msg(averages(c), frame_id="cell", stamp_ns=time.time_ns()))
            wait_for(lambda c=c: alive() and any(r.cycle == c for r in rts.msgs), spin, timeout_s=60,
                     what=f"realtime cycle {c}")
        wait_for(lambda: alive() and any(a.status[0].name.startswith("rgf_rtmodel") for a in diags.msgs), spin,
                 timeout_s=60, what="rtmodel diagnostics")
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        feeder.destroy_node()
    reader.join(timeout=10)
    text = "".join(out)
    assert rc == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert f"rgf_rtmodel: executor {kind.value}" in text
    assert [r.cycle for r in rts.msgs] == [1, 2, 3]
    assert all(r.valid and r.publisher_id.startswith("rgf_rtmodel/") for r in rts.msgs)
