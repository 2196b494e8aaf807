"""rgf_estimator: the on-line residual estimator per window, off the executor thread.

Subscribes /rgf/window (CycleWindow). A good window goes to a worker process
(or thread) that runs ``estimate/`` for every configured cylinder, warm-started
from that cylinder's previous estimate; the callback only hands it over, so it
never blocks. When the worker is busy, the newest window waits and an older
waiting one is dropped (counted as ``estimator_busy``): on-line estimation
wants the latest data. With ``skip_when_busy: false`` (replays) every window
is queued, up to ``max_queued_windows``; beyond that the oldest waiting window
is dropped (``queue_full``). Every dropped window is published as failed and
counted; at shutdown the windows still waiting are counted
(``dropped_at_shutdown``), never lost silently. Windows are ordered by their
last cycle through ``ingest.cycle_counter``: a window with a wild cycle number
is published as failed (``cycle_outlier``); a confirmed restart / jump of the
counter (``cycle_counter_reset`` / ``cycle_jump``) drops the warm starts.
Publishes /rgf/estimate: one ResidualEstimate per cylinder plus the engine mean
(cylinder 0). A rejected window, or one that fails (also a plausibility check,
``estimate/plausibility.py``), is published as failed: converged = false, NaN
rgf, status = reason.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import sys
import threading
import time
from typing import Any

from rclpy.node import Node

from ..ingest.cycle_counter import OUTLIER, CycleCounterConfig, CycleCounterTracker, CycleVerdict
from ..ingest.records import RejectCounter
from ..window.builder import EnsembleWindow
from . import estimator_worker as worker
from .common import (ESTIMATE, WINDOW, Diagnostics, LatencyStats, NodeStartError, RateMeter, RgfNodeMixin,
                     data_qos, guarded, make_node_kwargs, reject_values, run_single_node, sub_dict, worst_reason)
from .convert import from_msg, stamp_ns, to_msg


class EstimatorNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_estimator"
    DEFAULTS: dict[str, Any] = {
        "engine": "gm42_l6",           # engine file name in config/engines (or a path)
        "n_cylinders": 6,              # cylinders of the engine (air and fuel flow split), dimensionless
        "cylinders": [0],              # cylinders to estimate; [0] = all 1..n_cylinders
        "intake_cam": "",              # intake cam lobe fitted (engine file name), "" = the engine's default
        "exhaust_cam": "",             # exhaust cam lobe fitted, "" = the engine's default
        "worker": "process",           # "process" (default) or "thread"
        "skip_when_busy": True,        # on-line: keep only the newest waiting window; false = queue all (replay)
        "max_queued_windows": 8,       # bound of the waiting queue with skip_when_busy false, windows
        "latency_warn_s": 30.0,        # /diagnostics WARN when a window waited longer (receipt -> publish), s
        "cycle_max_jump_cycles": 1000, # larger steps (either way) of the window cycle numbers need confirmation, cycles
        "startup_timeout_s": 120.0,    # worker initialisation (numba compile on first use), s
        "frame_id": "testcell",
        "diagnostics_period_s": 1.0,
        "log_throttle_s": 2.0,
        "estimator.resid_mode": "bc",  # EstimatorConfig fields, see estimate/estimator.py
        "estimator.pegging": "polyc",
        "estimator.compute_sigma": True,
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        # EstimatorConfig has many fields: accept any 'estimator.*' key and let the worker validate it.
        self.DEFAULTS = {**type(self).DEFAULTS, **{k: v for k, v in params.items() if k.startswith("estimator.")}}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        self.n_cyl = int(self.p["n_cylinders"])
        cyls = [int(c) for c in self.p["cylinders"] if int(c) > 0]
        self.cylinders = cyls or list(range(1, self.n_cyl + 1))
        bad = [c for c in self.cylinders if not 1 <= c <= self.n_cyl]
        if bad:
            raise NodeStartError(f"cylinders {bad} not in 1..{self.n_cyl}")
        est_cfg = sub_dict(self.p, "estimator")
        args = (str(self.p["engine"]), est_cfg, str(self.p["intake_cam"]), str(self.p["exhaust_cam"]))
        if self.p["worker"] == "thread":
            self.pool: cf.Executor = cf.ThreadPoolExecutor(1, initializer=worker.init_worker, initargs=args)
        elif self.p["worker"] == "process":
            self.pool = cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"),
                                               initializer=worker.init_worker, initargs=args)
        else:
            raise NodeStartError(f"worker must be 'process' or 'thread', got {self.p['worker']!r}")
        try:
            self._wait_for_worker(self.pool.submit(worker.ping), float(self.p["startup_timeout_s"]))
        except NodeStartError:  # interrupted: the warm-up is pure computation, end it now
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                proc.terminate()
            self.pool.shutdown(wait=True, cancel_futures=True)
            raise
        except Exception as exc:
            self.pool.shutdown(wait=False, cancel_futures=True)
            cause = exc.__cause__ or exc
            raise NodeStartError(f"estimator worker failed to start: {type(cause).__name__}: {cause}") from exc
        from residual_estimator_msgs.msg import CycleWindow, ResidualEstimate

        from ..estimate import estimator  # noqa: F401 - the record of failed estimates, loaded now, not in a callback

        self.pub = self.create_publisher(ResidualEstimate, ESTIMATE, data_qos(100))
        self._lock = threading.Lock()
        self._busy = False
        self._pending: list[tuple[EnsembleWindow, float]] = []
        self.counter = RejectCounter()
        self.track = CycleCounterTracker(CycleCounterConfig(max_forward_cycles=int(self.p["cycle_max_jump_cycles"]),
                                                            max_back_cycles=int(self.p["cycle_max_jump_cycles"]),
                                                            discard_after=2), "windows")
        self._reset_warm = False
        self.dropped = 0
        self.create_subscription(CycleWindow, WINDOW, guarded(self, self.counter, self._on_window), data_qos(50))
        self.rate = RateMeter()
        self.latency = LatencyStats(1000)
        self.solve = LatencyStats(1000)
        self.windows_estimated = 0
        self.estimates_converged = 0
        self.estimates_failed = 0
        self.last_rgf = math.nan
        self._closed = False
        self.guard_topics([ESTIMATE], [WINDOW])
        self.diag = Diagnostics(self, "estimator", self._collect, float(self.p["diagnostics_period_s"]),
                                hardware_id=str(self.p["frame_id"]))

    def _wait_for_worker(self, fut: cf.Future, timeout_s: float) -> None:
        """Wait for the worker's warm-up, saying every 10 s that it is still going (a first run compiles);
        a Ctrl-C meanwhile (common.SHUTDOWN_REQUESTED) ends the wait with NodeStartError."""
        from .common import SHUTDOWN_REQUESTED

        t0 = time.monotonic()
        t_said = t0
        while True:
            try:
                fut.result(timeout=0.2)
                return
            except cf.TimeoutError:
                now = time.monotonic()
                if SHUTDOWN_REQUESTED.is_set():
                    raise NodeStartError("interrupted during the estimator worker's warm-up")
                if now - t0 >= timeout_s:
                    raise
                if now - t_said < 10.0:
                    continue
                t_said = now
                print(f"rgf_estimator: worker still warming up ({time.monotonic() - t0:.0f} s of at most "
                      f"{timeout_s:.0f} s)", file=sys.stderr, flush=True)

    # -- input ----------------------------------------------------------------------------
    def _on_window(self, msg) -> None:
        t_in = time.monotonic()
        self.rate.tick(t_in)
        w = from_msg(msg)
        w.stamp_ns = stamp_ns(msg.averages.header) if w.ok else 0
        if not self._in_order(w):
            return
        if not w.ok:
            reason = w.status.split(":")[0] or "window_rejected"
            self.counter.add(reason, w.status)
            self._publish_failed(w, f"window rejected: {w.status}")
            return
        with self._lock:
            if self._busy:
                limit = 1 if self.p["skip_when_busy"] else max(1, int(self.p["max_queued_windows"]))
                while len(self._pending) >= limit:
                    old = self._pending.pop(0)[0]
                    self.dropped += 1
                    if self.p["skip_when_busy"]:
                        self.counter.add("estimator_busy", f"window {old.first_cycle}..{old.last_cycle} skipped: "
                                                           f"estimator still busy")
                        self._publish_failed(old, "skipped: estimator busy with an earlier window")
                    else:
                        self.counter.add("queue_full", f"window {old.first_cycle}..{old.last_cycle} dropped: "
                                                       f"{limit} windows already waiting")
                        self._publish_failed(old, f"dropped: estimator queue full ({limit} waiting)")
                self._pending.append((w, t_in))
                return
            self._busy = True
        self._submit(w, t_in)

    def _in_order(self, w: EnsembleWindow) -> bool:
        """Cycle-order check of the window stream; False = published as failed here."""
        ref = self.track.reference
        res = self.track.observe(int(w.last_cycle))
        if res.discarded:
            self.counter.add(res.discarded_reason,
                             f"{len(res.discarded)} window(s) with a cycle number the stream never confirmed",
                             n=len(res.discarded))
        if res.verdict is CycleVerdict.QUARANTINED:
            self._publish_failed(w, f"{OUTLIER}: {res.detail}")
            return False
        if res.verdict is CycleVerdict.ADOPTED:
            self.counter.add(res.reason, res.detail)
            self._reset_warm = True     # the warm starts belong to another run of the cell
        elif ref is not None and int(w.last_cycle) == ref:
            self.counter.add("duplicate", f"window {w.first_cycle}..{w.last_cycle} received twice")
            self._publish_failed(w, "duplicate: window received twice")
            return False
        return True

    def _submit(self, w: EnsembleWindow, t_in: float) -> None:
        if self._closed:
            return
        reset, self._reset_warm = self._reset_warm, False
        try:
            fut = self.pool.submit(worker.estimate_window, w, self.n_cyl, self.cylinders, reset)
        except RuntimeError:  # pool shut down
            return
        fut.add_done_callback(lambda f, w=w, t=t_in: self._done(f, w, t))

    def _done(self, fut: cf.Future, w: EnsembleWindow, t_in: float) -> None:
        try:
            self._publish_result(fut, w, t_in)
        except Exception as exc:
            self.counter.add("internal_error", f"publishing window {w.first_cycle}..{w.last_cycle}: "
                                               f"{type(exc).__name__}: {exc}")
        finally:
            with self._lock:
                nxt = self._pending.pop(0) if self._pending else None
                self._busy = nxt is not None
            if nxt is not None:
                self._submit(*nxt)

    def _publish_result(self, fut: cf.Future, w: EnsembleWindow, t_in: float) -> None:
        try:
            res: worker.WindowResult = fut.result()
        except Exception as exc:
            self.counter.add("worker_error", f"{type(exc).__name__}: {exc}")
            self._publish_failed(w, f"estimator worker error: {type(exc).__name__}: {exc}")
            return
        self.solve.add(res.elapsed_s)
        results = list(res.results)
        results.append(worker.engine_mean(res.results, res.first_cycle, res.last_cycle))
        for r in results:
            self._publish(w, r.estimate)
        self.windows_estimated += 1
        self.latency.add(time.monotonic() - t_in)

    # -- output ---------------------------------------------------------------------------
    def _to_msg(self, e, w: EnsembleWindow | None = None):
        now = time.time_ns()
        src = int(getattr(w, "stamp_ns", 0) or 0) if w is not None else 0
        if src:   # freshness: the stamp of the newest input and its age at publication
            e.input_stamp_ns, e.input_age_s = src, (now - src) * 1e-9
        return to_msg(e, frame_id=str(self.p["frame_id"]), stamp_ns=now)

    def _publish(self, w: EnsembleWindow, e) -> None:
        m = self._to_msg(e, w)
        m.converged = bool(e.converged) and math.isfinite(m.rgf)
        m.status = e.status if m.converged else (e.status or "not converged")
        if not m.converged:
            m.rgf = math.nan  # never a number that is not good
            m.rgf_sigma = math.nan
            self.estimates_failed += 1
            if m.suspect:
                self.counter.add("estimate_suspect", f"cycles {w.first_cycle}..{w.last_cycle} cyl {e.cylinder}: "
                                                     f"{m.status}")
            self.counter.add("estimate_failed", f"cycles {w.first_cycle}..{w.last_cycle} cyl {e.cylinder}: {m.status}")
            self.get_logger().warning(f"estimate failed cycles {w.first_cycle}..{w.last_cycle} cyl {e.cylinder}: "
                                      f"{m.status}", throttle_duration_sec=float(self.p["log_throttle_s"]))
        else:
            self.estimates_converged += 1
            if e.cylinder == 0:
                self.last_rgf = m.rgf
        self.pub.publish(m)

    def _publish_failed(self, w: EnsembleWindow, status: str) -> None:
        for cyl in self.cylinders + [0]:
            self.pub.publish(self._to_msg(worker.failed_estimate(w.first_cycle, w.last_cycle, cyl, status), w))

    def idle(self) -> bool:
        """No window being estimated or waiting."""
        return not self._busy and not self._pending

    def close(self) -> None:
        """Stop the worker; windows still waiting are counted (``dropped_at_shutdown``) and
        published as failed while the publisher still exists."""
        if not self._closed:
            self._closed = True
            with self._lock:
                left, self._pending = self._pending, []
            if left:
                self.dropped += len(left)
                self.counter.add("dropped_at_shutdown", f"{len(left)} waiting window(s) not estimated "
                                                        f"at shutdown", n=len(left))
                for w, _t in left:
                    try:
                        self._publish_failed(w, "dropped: estimator shut down before estimating it")
                    except Exception:
                        pass
            # the window in flight (submitted, maybe not started yet) is drained, not cancelled
            self.pool.shutdown(wait=True, cancel_futures=False)

    def _collect(self):
        n = self.estimates_converged + self.estimates_failed
        vals = {
            "engine": self.p["engine"], "cylinders": str(self.cylinders), "worker": self.p["worker"],
            "windows_received": self.rate.count, "windows_rate_hz": self.rate.rate_hz(),
            "windows_estimated": self.windows_estimated,
            "estimates_converged": self.estimates_converged, "estimates_failed": self.estimates_failed,
            "converged_fraction": (self.estimates_converged / n) if n else math.nan,
            "last_engine_rgf": self.last_rgf,
            "solve_s_p50": self.solve.percentile_ms(50) / 1e3, "solve_s_max": self.solve.percentile_ms(100) / 1e3,
            "latency_s_p50": self.latency.percentile_ms(50) / 1e3,
            "latency_s_max": self.latency.percentile_ms(100) / 1e3,
            "busy": self._busy,
            "queued": len(self._pending),
            "max_queued_windows": int(self.p["max_queued_windows"]),
            "windows_dropped": self.dropped,
            **reject_values(self.counter, "failed"),
        }
        lat_max = self.latency.percentile_ms(100) / 1e3
        if math.isfinite(lat_max) and lat_max > float(self.p["latency_warn_s"]):
            return (Diagnostics.WARN, f"latency {lat_max:.1f} s above {float(self.p['latency_warn_s']):g} s, "
                                      f"{len(self._pending)} window(s) queued, {self.dropped} dropped", vals)
        if self.estimates_failed or self.counter.total():
            return (Diagnostics.WARN, f"{self.estimates_failed} failed estimate(s), {worst_reason(self.counter)}",
                    vals)
        return Diagnostics.OK, "ok", vals


def main(argv=None) -> int:
    return run_single_node(EstimatorNode, "estimator", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
