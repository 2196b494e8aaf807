"""rgf_rtmodel: the real-time RGF model, one RealTimeRgf per cycle from CycleAverages.

Subscribes /rgf/averages (reliable, shallow queue: latency matters more than
history), evaluates the calibrated table model (``rtmodel/``) and publishes
/rgf/realtime at once. Invalid inputs give ``valid = false`` and NaN, counted
by reason; duplicate and out-of-order cycles are dropped, gaps are counted (as
events, ``gap``, and as lost messages, ``messages_lost``). The cycle counter is
tracked by ``ingest.cycle_counter``: a wild cycle number is published as
invalid and quarantined, a restart / wrap / jump is adopted once the next cycle
confirms it (``cycle_counter_reset`` / ``cycle_jump``), so the node recovers
within one cycle.
Latency is measured from the middleware's receipt of the CycleAverages
(``received_timestamp`` of the message info) to the return of publish(), so it
includes waiting in the executor; ``compute_*`` is callback entry to publish, ``wait_*``
receipt to callback entry (the middleware's hand-over, the executor's wake-up, take and
deserialisation; with compute it makes up the latency).
The rgf_rtmodel executable freezes its start-up objects and runs Python's garbage collection
after the publish instead of at an arbitrary allocation (``gc_after_publish``, ``slack_gc``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node

from ..guard.params import ParamRule
from ..guard.stream import make_publisher_id
from ..ingest.checks import IngestConfig, check_averages
from ..ingest.cycle_counter import OUTLIER, CycleCounterConfig, CycleCounterTracker, CycleVerdict
from ..ingest.records import RejectCounter
from ..paths import config_dir
from ..rtmodel.model import RtResult
from .common import (AVERAGES, REALTIME, Diagnostics, ExecutorKind, LatencyStats, NodeStartError, RateMeter,
                     RgfNodeMixin, data_qos, guarded, make_node_kwargs, reject_values, run_single_node, worst_reason)
from .convert import from_msg, stamp_ns, to_msg
from .slack_gc import SlackCollector, freeze_startup_objects

RT_REQUIRED = ["engine_speed_rpm", "intake_manifold_pressure_pa", "exhaust_manifold_pressure_pa",
               "intake_cam_phase_deg", "exhaust_cam_phase_deg"]


def load_rtmodel(calibration: str):
    """Adapter to rtmodel/: the calibration by path, or by name in config/calibration/."""
    try:
        from ..rtmodel.model import RtModel
    except ImportError as exc:  # pragma: no cover - only with a broken install
        raise NodeStartError(f"the real-time model (residual_estimator_ros.rtmodel) is not available: {exc}")
    p = Path(calibration)
    if not p.is_file():
        cand = config_dir() / "calibration" / calibration
        for c in (cand, cand.with_suffix(".json")):
            if c.is_file():
                p = c
                break
        else:
            raise NodeStartError(f"calibration {calibration!r} not found (looked for {p} and {cand}[.json]); "
                                 f"set parameter 'calibration' to a file made by `rgf rtmodel fit`")
    try:
        return RtModel.load(p)
    except Exception as exc:
        raise NodeStartError(f"cannot load calibration {p}: {type(exc).__name__}: {exc}") from exc


class RtModelNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_rtmodel"
    DEFAULTS: dict[str, Any] = {
        "calibration": "gm42_l6_demo.json",   # file, or name in config/calibration/
        "frame_id": "testcell",
        "queue_depth": 500,                   # averages subscription depth, messages (catch up, never lose)
        "cycle_max_jump_cycles": 8,           # larger cycle-number steps need confirmation by the next cycle
        "diagnostics_period_s": 1.0,
        "log_throttle_s": 2.0,
        "stats_window": 2000,                 # cycles the latency percentiles cover (80 s at 25 cycles/s)
        "gc_after_publish": True,             # executable only: garbage collection after publish, not on the path
    }
    RUNTIME_PARAMS = {"log_throttle_s": ParamRule(float, 0.0, 3600.0)}

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None,
                 model=None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        self.model = model if model is not None else load_rtmodel(str(self.p["calibration"]))
        self.cal_id = str(getattr(self.model, "calibration_id", ""))
        self.ingest = IngestConfig(required_averages=tuple(RT_REQUIRED))
        from residual_estimator_msgs.msg import CycleAverages, RealTimeRgf

        self.pub = self.create_publisher(RealTimeRgf, REALTIME, data_qos(10))
        self._msg = RealTimeRgf()  # reused per cycle (to_msg sets every field): saves the constructor
        self.counter = RejectCounter()
        self.create_subscription(CycleAverages, AVERAGES, guarded(self, self.counter, self._on_averages),
                                 data_qos(int(self.p["queue_depth"])))
        self.rate = RateMeter()
        keep = int(self.p["stats_window"])  # bounded: the diagnostics timer's cost grows with it
        self.latency = LatencyStats(keep)
        self.compute = LatencyStats(keep)
        self.transport = LatencyStats(keep)
        self.wait = LatencyStats(keep)        # receipt -> callback entry
        self.slack_gc: SlackCollector | None = None   # set by the executable's node (gc_after_publish)
        self.published = 0
        self.out_of_range = 0
        n_jump = int(self.p["cycle_max_jump_cycles"])
        self.track = CycleCounterTracker(CycleCounterConfig(max_forward_cycles=n_jump, max_back_cycles=n_jump,
                                                            discard_after=2), "averages")
        self.messages_lost = 0
        self.publisher_id = make_publisher_id(self.get_name())   # RealTimeRgf.publisher_id
        self.sequence = 0                                          # RealTimeRgf.sequence of the last message
        self.guard_topics([REALTIME], [AVERAGES])
        self.diag = Diagnostics(self, "realtime model", self._collect, float(self.p["diagnostics_period_s"]),
                                hardware_id=str(self.p["frame_id"]))

    def _on_averages(self, msg, info) -> None:
        t_in = time.perf_counter()
        now_ns = time.time_ns()
        recv_ns = int(info.get("received_timestamp", 0)) if info else 0
        self.rate.tick(t_in)
        sent = stamp_ns(msg.header)
        if sent:
            self.transport.add((now_ns - sent) * 1e-9)
        cyc = int(msg.cycle)
        reason = self._order(cyc)
        if reason in ("duplicate", "out_of_order"):
            return
        av = from_msg(msg)
        out = RtResult(cycle=cyc, engine_speed_rpm=av.engine_speed_rpm, intake_cam_phase_deg=av.intake_cam_phase_deg,
                       exhaust_cam_phase_deg=av.exhaust_cam_phase_deg,
                       intake_pressure_pa=av.intake_manifold_pressure_pa,
                       exhaust_pressure_pa=av.exhaust_manifold_pressure_pa, calibration_id=self.cal_id,
                       publisher_id=self.publisher_id, sequence=self.sequence + 1,
                       frame_id=msg.header.frame_id or str(self.p["frame_id"]), input_stamp_ns=sent)
        self.sequence += 1
        chk = check_averages(av, self.ingest)
        if reason:       # quarantined cycle number: never a valid value
            out.rgf, out.in_range, out.valid, out.reason = math.nan, False, False, reason
        elif chk.ok:
            rgf, in_range = self.model.evaluate(av.engine_speed_rpm, av.intake_cam_phase_deg,
                                                av.exhaust_cam_phase_deg, av.intake_manifold_pressure_pa,
                                                av.exhaust_manifold_pressure_pa)
            out.rgf = float(rgf)
            out.in_range = bool(in_range)
            out.valid = math.isfinite(out.rgf)
            if not out.valid:
                self.counter.add("model_nan", f"cycle {cyc}: model returned NaN")
                out.reason = "model_nan"
            elif not in_range:
                self.out_of_range += 1
                self._say_clamped(out)
            else:
                out.model_engine_speed_rpm = out.engine_speed_rpm
                out.model_intake_cam_phase_deg = out.intake_cam_phase_deg
                out.model_exhaust_cam_phase_deg = out.exhaust_cam_phase_deg
                out.model_intake_pressure_pa = out.intake_pressure_pa
                out.model_exhaust_pressure_pa = out.exhaust_pressure_pa
        else:
            out.reason = chk.reason
            self.counter.add(chk.reason, chk.detail)
            self.get_logger().warning(f"invalid averages [{chk.reason}] {chk.detail}",
                                      throttle_duration_sec=float(self.p["log_throttle_s"]))
        out.stamp_ns = time.time_ns()
        out.input_to_publish_latency_s = (out.stamp_ns - sent) * 1e-9 if sent else math.nan
        self.pub.publish(to_msg(out, self._msg))  # filled in place: publish() serializes it at once
        self.published += 1
        t_done = time.perf_counter()
        self.compute.add(t_done - t_in)
        # receipt -> publish: the rmw receive stamp is on the system clock
        if recv_ns:
            self.wait.add((now_ns - recv_ns) * 1e-9)
        self.latency.add((now_ns - recv_ns) * 1e-9 + (t_done - t_in) if recv_ns else t_done - t_in)
        if self.slack_gc is not None:   # after the publish: a collection here delays no result
            self.slack_gc.step()

    def _say_clamped(self, out: RtResult) -> None:
        """Which inputs were clamped and the inputs the model used (only on the out-of-range path)."""
        clamps, used = self.model.clamps(out.engine_speed_rpm, out.intake_cam_phase_deg, out.exhaust_cam_phase_deg,
                                         out.intake_pressure_pa, out.exhaust_pressure_pa)
        out.clamped_inputs = ",".join(c.name for c in clamps)
        (out.model_engine_speed_rpm, out.model_intake_cam_phase_deg, out.model_exhaust_cam_phase_deg,
         out.model_intake_pressure_pa, out.model_exhaust_pressure_pa) = used

    def _order(self, cyc: int) -> str:
        """Cycle-order verdict: "" (use it), "duplicate"/"out_of_order" (drop), or the
        quarantine reason (publish as invalid). Counts every case."""
        ref = self.track.reference
        res = self.track.observe(cyc)
        if res.discarded:
            self.counter.add(res.discarded_reason,
                             f"{len(res.discarded)} message(s) with a cycle number the stream never "
                             f"confirmed (published invalid)", n=len(res.discarded))
        if res.verdict is CycleVerdict.QUARANTINED:
            return OUTLIER
        if res.verdict is CycleVerdict.ADOPTED:
            self.counter.add(res.reason, res.detail)
            return ""
        if ref is not None and cyc == ref:
            self.counter.add("duplicate", f"cycle {cyc} received twice")
            return "duplicate"
        if ref is not None and cyc < ref:
            self.counter.add("out_of_order", f"cycle {cyc} after {ref}")
            return "out_of_order"
        if res.gap_cycles:
            self.counter.add("gap", f"cycles {ref + 1}..{cyc - 1} missing")
            self.messages_lost += res.gap_cycles
        return ""

    def _collect(self):
        if self.slack_gc is not None:   # the diagnostics timer is an idle moment too (no input, no collection)
            self.slack_gc.step()
        lat50, lat99, lat100 = self.latency.percentiles_ms((50, 99, 100))
        c50, c99 = self.compute.percentiles_ms((50, 99))
        w50, w99 = self.wait.percentiles_ms((50, 99))
        vals = {
            "calibration_id": self.cal_id,
            "publisher_id": self.publisher_id,
            "averages_received": self.rate.count,
            "averages_rate_hz": self.rate.rate_hz(),
            "published": self.published,
            "messages_lost": self.messages_lost,
            "cycles_quarantined": self.track.quarantined,
            "out_of_calibrated_range": self.out_of_range,
            "latency_p50_ms": lat50,
            "latency_p99_ms": lat99,
            "latency_max_ms": lat100,
            "compute_p50_ms": c50,
            "compute_p99_ms": c99,
            "wait_p50_ms": w50,
            "wait_p99_ms": w99,
            "transport_latency_p50_ms": self.transport.percentiles_ms((50,))[0],
            **reject_values(self.counter, "invalid"),
        }
        if self.slack_gc is not None:
            vals["gc_collections"] = sum(self.slack_gc.collections)
            vals["gc_max_ms"] = self.slack_gc.max_s * 1e3
        if self.counter.total():
            return (Diagnostics.WARN,
                    f"{self.counter.total()} invalid/dropped input(s), {worst_reason(self.counter)}", vals)
        return Diagnostics.OK, "ok", vals


class _FrozenHeapRtModelNode(RtModelNode):
    """The node of the rgf_rtmodel executable: after start-up its objects (rclpy, numpy, the
    calibration: ~36k objects, a 70 ms full collection) move to the permanent generation, so a
    cyclic-GC pass does not walk them; with ``gc_after_publish`` (default) the process's automatic
    collections are off and the node runs them after its publish and on the diagnostics timer
    (``SlackCollector``), so none falls between an input's receipt and its result's publish."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._collect()  # first-call costs (numpy percentile set-up) before the first cycle, not on it
        if bool(self.p["gc_after_publish"]):
            self.slack_gc = SlackCollector()
            self.slack_gc.install()
        else:
            freeze_startup_objects()

    def close(self) -> None:
        if self.slack_gc is not None:
            self.slack_gc.uninstall()
        super().close()


def main(argv=None) -> int:
    # one subscription and two timers on one thread; the EventsExecutor (no wait-set rebuild in
    # Python per wake) measured p50 0.15 ms lower and a third less process CPU than the
    # SingleThreadedExecutor, p99 not worse (docs/results/rtmodel_latency.md); --executor single keeps the old one
    return run_single_node(_FrozenHeapRtModelNode, "rtmodel", argv, __doc__.splitlines()[0], threads=1,
                           executor=ExecutorKind.EVENTS)


if __name__ == "__main__":
    raise SystemExit(main())
