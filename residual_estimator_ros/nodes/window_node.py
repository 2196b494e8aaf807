"""rgf_window: checks and aligns pressure traces and averages, publishes windows of N cycles.

Subscribes /rgf/pressure (CylinderPressureCycle) and /rgf/averages
(CycleAverages); publishes /rgf/window (CycleWindow, ok or rejected with the
reason) and /diagnostics. All logic is in ``ingest/`` and ``window/``.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from ..ingest.checks import IngestConfig
from ..window.builder import WindowConfig
from ..window.pipeline import WindowPipeline
from .common import (AVERAGES, PRESSURE, WINDOW, Diagnostics, RateMeter, RgfNodeMixin, data_qos, guarded,
                     make_node_kwargs, reject_values, run_single_node, sub_dict, worst_reason)
from .convert import from_msg, to_msg

_ING = IngestConfig()
_WIN = WindowConfig()


class WindowNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_window"
    DEFAULTS: dict[str, Any] = {
        "frame_id": "testcell",
        "diagnostics_period_s": 1.0,
        "log_throttle_s": 2.0,
        **{f"ingest.{k}": (list(v) if isinstance(v, tuple) else v) for k, v in vars(_ING).items()},
        **{f"window.{k}": v for k, v in vars(_WIN).items()},
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        self.pipeline = WindowPipeline(IngestConfig.from_dict(sub_dict(self.p, "ingest")),
                                       WindowConfig.from_dict(sub_dict(self.p, "window")))
        from residual_estimator_msgs.msg import CycleAverages, CycleWindow, CylinderPressureCycle

        # One callback group per topic (so a busy trace stream cannot starve the averages in the
        # executor's ready list) and one lock around the pipeline, which is sequential by design.
        self._lock = threading.Lock()
        self.pub = self.create_publisher(CycleWindow, WINDOW, data_qos(50))
        c = self.pipeline.counter
        self.create_subscription(CylinderPressureCycle, PRESSURE, guarded(self, c, self._on_pressure),
                                 data_qos(1000), callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(CycleAverages, AVERAGES, guarded(self, c, self._on_averages), data_qos(200),
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.rate_p, self.rate_a = RateMeter(), RateMeter()
        self.published_ok = 0
        self.published_rejected = 0
        self.guard_topics([WINDOW], [PRESSURE, AVERAGES])
        self.diag = Diagnostics(self, "window", self._collect, float(self.p["diagnostics_period_s"]),
                                hardware_id=str(self.p["frame_id"]))

    def _on_pressure(self, msg) -> None:
        pc = from_msg(msg)
        with self._lock:
            self.rate_p.tick()
            self._handle(self.pipeline.add_pressure(pc))

    def _on_averages(self, msg) -> None:
        av = from_msg(msg)
        with self._lock:
            self.rate_a.tick()
            self._handle(self.pipeline.add_averages(av))

    def _handle(self, outcome) -> None:
        if not outcome.check.ok:
            self.get_logger().warning(f"rejected input [{outcome.check.reason}] {outcome.check.detail}",
                                      throttle_duration_sec=float(self.p["log_throttle_s"]))
        for w in outcome.windows:
            self.pub.publish(to_msg(w, frame_id=str(self.p["frame_id"]), stamp_ns=time.time_ns()))
            if w.ok:
                self.published_ok += 1
            else:
                self.published_rejected += 1
                self.get_logger().warning(f"window rejected: {w.status}",
                                          throttle_duration_sec=float(self.p["log_throttle_s"]))

    def _collect(self):
        with self._lock:
            return self._collect_locked()

    def _collect_locked(self):
        c = self.pipeline.counter
        vals = {
            "pressure_received": self.pipeline.received_pressure,
            "pressure_rate_hz": self.rate_p.rate_hz(),
            "averages_received": self.pipeline.received_averages,
            "averages_rate_hz": self.rate_a.rate_hz(),
            "cycles_aligned": self.pipeline.aligner.released_count,
            "messages_lost": self.pipeline.aligner.lost_messages,
            "windows_ok": self.published_ok,
            "windows_rejected": self.published_rejected,
            "window_cycles": self.pipeline.window.n_cycles,
            **reject_values(c),
        }
        if self.rate_p.count == 0 and self.rate_a.count == 0:
            return Diagnostics.WARN, "no input yet", vals
        if c.total():
            return Diagnostics.WARN, f"{c.total()} input problem(s), {worst_reason(c)}", vals
        return Diagnostics.OK, "ok", vals


def main(argv=None) -> int:
    return run_single_node(WindowNode, "window", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
