"""rgf_estimator: the on-line residual estimator per window, off the executor thread.

Subscribes /rgf/window (CycleWindow). A good window goes to a worker process
(or thread) that runs ``estimate/`` for every configured cylinder, warm-started
from that cylinder's previous estimate; the callback only hands it over, so it
never blocks. When the worker is busy, the newest window waits and an older
waiting one is dropped (counted as ``estimator_busy``): on-line estimation
wants the latest data. Publishes /rgf/estimate: one ResidualEstimate per
cylinder plus the engine mean (cylinder 0). A rejected window, or one that
fails, is published as failed: converged = false, NaN rgf, status = reason.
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

from ..ingest.records import RejectCounter
from ..window.builder import EnsembleWindow
from . import estimator_worker as worker
from .common import (ESTIMATE, WINDOW, Diagnostics, LatencyStats, NodeStartError, RateMeter, RgfNodeMixin,
                     data_qos, guarded, make_node_kwargs, reject_values, run_single_node, sub_dict)
from .convert import from_msg, to_msg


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
        if not w.ok:
            reason = w.status.split(":")[0] or "window_rejected"
            self.counter.add(reason, w.status)
            self._publish_failed(w, f"window rejected: {w.status}")
            return
        with self._lock:
            if self._busy:
                if self._pending and self.p["skip_when_busy"]:
                    old = self._pending.pop(0)[0]
                    self.counter.add("estimator_busy", f"window {old.first_cycle}..{old.last_cycle} skipped: "
                                                       f"estimator still busy")
                    self._publish_failed(old, "skipped: estimator busy with an earlier window")
                self._pending.append((w, t_in))
                return
            self._busy = True
        self._submit(w, t_in)

    def _submit(self, w: EnsembleWindow, t_in: float) -> None:
        if self._closed:
            return
        try:
            fut = self.pool.submit(worker.estimate_window, w, self.n_cyl, self.cylinders)
        except RuntimeError:  # pool shut down
            return
        fut.add_done_callback(lambda f, w=w, t=t_in: self._done(f, w, t))

    def _done(self, fut: cf.Future, w: EnsembleWindow, t_in: float) -> None:
        try:
            res: worker.WindowResult = fut.result()
        except Exception as exc:
            self.counter.add("worker_error", f"{type(exc).__name__}: {exc}")
            self._publish_failed(w, f"estimator worker error: {type(exc).__name__}: {exc}")
        else:
            self.solve.add(res.elapsed_s)
            results = list(res.results)
            results.append(worker.engine_mean(res.results, res.first_cycle, res.last_cycle))
            for r in results:
                self._publish(w, r.estimate)
            self.windows_estimated += 1
            self.latency.add(time.monotonic() - t_in)
        with self._lock:
            nxt = self._pending.pop(0) if self._pending else None
            self._busy = nxt is not None
        if nxt is not None:
            self._submit(*nxt)

    # -- output ---------------------------------------------------------------------------
    def _to_msg(self, e):
        return to_msg(e, frame_id=str(self.p["frame_id"]), stamp_ns=time.time_ns())

    def _publish(self, w: EnsembleWindow, e) -> None:
        m = self._to_msg(e)
        m.converged = bool(e.converged) and math.isfinite(m.rgf)
        m.status = e.status if m.converged else (e.status or "not converged")
        if not m.converged:
            m.rgf = math.nan  # never a number that is not good
            self.estimates_failed += 1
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
            self.pub.publish(self._to_msg(worker.failed_estimate(w.first_cycle, w.last_cycle, cyl, status)))

    def idle(self) -> bool:
        """No window being estimated or waiting."""
        return not self._busy and not self._pending

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.pool.shutdown(wait=True, cancel_futures=True)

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
            **reject_values(self.counter, "failed"),
        }
        if self.estimates_failed or self.counter.total():
            return Diagnostics.WARN, f"{self.estimates_failed} failed estimate(s)", vals
        return Diagnostics.OK, "ok", vals


def main(argv=None) -> int:
    return run_single_node(EstimatorNode, "estimator", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
