"""Helpers for the ROS node tests: a feeder node, collectors, waiting with timeouts (no fixed sleeps)."""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np


def wait_for(pred: Callable[[], bool], spin_once: Callable[[], None], timeout_s: float = 15.0,
             what: str = "condition") -> None:
    t_end = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > t_end:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what() if callable(what) else what}")
        spin_once()


def spin_nodes(executor, *nodes) -> Callable[[], None]:
    """Add nodes to an executor; return its short spin_once for wait_for."""
    for n in nodes:
        executor.add_node(n)
    return lambda: executor.spin_once(timeout_sec=0.05)


def wait_discovered(spin_once: Callable[[], None], *publishers) -> None:
    """Wait until every publisher has at least one subscription (DDS discovery done)."""
    wait_for(lambda: all(p.get_subscription_count() >= 1 for p in publishers), spin_once, what="discovery")


class Collector:
    """Subscribes a topic and keeps every message."""

    def __init__(self, node, msg_type, topic, qos=None):
        from residual_estimator_ros.nodes.common import data_qos

        self.msgs: list[Any] = []
        self.sub = node.create_subscription(msg_type, topic, self.msgs.append, qos or data_qos(1000))


def diag_values(diag_msgs, node_name: str) -> dict[str, str]:
    """Key/values of the newest DiagnosticStatus whose name starts with node_name."""
    for arr in reversed(diag_msgs):
        for st in arr.status:
            if st.name.startswith(node_name):
                return {kv.key: kv.value for kv in st.values}
    return {}


def tiny_rtmodel():
    """A real RtModel (rtmodel/) on a small grid with hand-set coefficients (values not judged here)."""
    from residual_estimator_ros.rtmodel.model import RtModel

    coef = np.zeros((2, 2, 2, 3))
    coef[..., 0] = 0.05
    coef[..., 1] = 0.02
    return RtModel(form="fox", rpm=np.array([1000.0, 2000.0]), intake_phase_deg=np.array([0.0, 40.0]),
                   exhaust_phase_deg=np.array([0.0, 40.0]), coef=coef, p_int_range_pa=(2.0e4, 1.1e5),
                   p_exh_range_pa=(9.0e4, 1.3e5), engine="test")
