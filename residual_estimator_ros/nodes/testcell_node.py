"""rgf_testcell: publishes what a test cell records, from the simulated test cell.

Per engine cycle: one CylinderPressureCycle per cylinder on /rgf/pressure and
one CycleAverages on /rgf/averages, at real engine timing (120/rpm s per cycle)
or ``speedup`` times faster (0 = as fast as possible). The operating-point
schedule (steady points, cam-phaser sweeps as phase staircases, load steps as
MAP steps) comes from parameters. The test cell needs seconds per operating
point, so a worker process simulates the points ahead (``testcell_worker``)
and caches them as .npz; the node streams each point's converged cycles, which
carry the sensor layer's cycle-to-cycle noise (replayed round-robin when a step
is longer than the simulated cycles). ``records`` streams saved TestCellRecord
files instead of simulating.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import threading
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node

from ..ingest.records import Averages, PressureCycle
from ..paths import work_dir
from . import testcell_worker as tw
from .common import (AVERAGES, PRESSURE, Diagnostics, NodeStartError, RateMeter, RgfNodeMixin, data_qos,
                     make_node_kwargs, run_single_node)
from .convert import to_msg


class TestCellNode(RgfNodeMixin, Node):
    __test__ = False  # not a pytest test class
    NODE_NAME = "rgf_testcell"
    DEFAULTS: dict[str, Any] = {
        "engine": "gm42_l6",
        "records": [""],                   # saved TestCellRecord .npz files to stream instead ([""] = simulate)
        "schedule.case": ["8"],            # case name per step (config/cases/<engine>.yaml)
        "schedule.intake_phase_deg": [math.nan],   # per step, crank deg advance; NaN = the case's
        "schedule.exhaust_phase_deg": [math.nan],  # per step, crank deg retard; NaN = the case's
        "schedule.map_pa": [math.nan],     # per step, Pa; NaN = the case's (load steps)
        "schedule.duration_s": [10.0],     # per step, s of engine time
        "schedule.rpm": [math.nan],        # per step, rev/min; set (with p_exh_pa) = a DOE step (`rgf doe`)
        "schedule.p_exh_pa": [math.nan],   # per step, Pa: the exhaust back-pressure target of a DOE step
        "loop_schedule": False,            # start the schedule again at the end
        "precompute_all": False,           # simulate every point before streaming
                                           # (else stream while the next converges)
        "n_record_cycles": 20,             # distinct cycles simulated per point, dimensionless
        "step_deg": 0.5,                   # crank-angle resolution of the traces, deg
        "speedup": 1.0,                    # 1 = real engine timing, k = k times faster, 0 = as fast as possible
        "wait_for_subscribers": 1,         # matched subscriptions on /rgf/pressure before streaming
        "wait_for_averages_subscribers": 0,  # ... on /rgf/averages (0 = wait_for_subscribers)
        "wait_timeout_s": 10.0,            # ... at most, s
        "cache_dir": "",                   # "" = out/cache/testcell in the checkout
        "sensors": "",                     # SensorConfig keyword arguments as a YAML mapping ("" = defaults)
        "first_cycle": 1,                  # cycle number of the first published cycle
        "exit_when_done": True,            # standalone: end after the schedule
        "frame_id": "testcell",
        "sensor_id_prefix": "sim-piezo-",
        "diagnostics_period_s": 1.0,
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        import yaml

        self.sensors = yaml.safe_load(self.p["sensors"]) if self.p["sensors"] else {}
        self.records = [r for r in self.p["records"] if r]
        try:
            self.steps = [] if self.records else tw.schedule_from_params(self.p)
        except ValueError as exc:
            raise NodeStartError(f"bad schedule: {exc}")
        cache = Path(self.p["cache_dir"]) if self.p["cache_dir"] else work_dir() / "out" / "cache" / "testcell"
        self.cache_dir = cache
        self.pool: cf.ProcessPoolExecutor | None = None
        self.futures: list[cf.Future] = []
        if self.records:
            missing = [r for r in self.records if not Path(r).is_file()]
            if missing:
                raise NodeStartError(f"record file(s) not found: {missing}")
        else:
            self._check_testcell()
            # one worker: the points are simulated in schedule order, ahead of the stream
            from ..workers import ignore_sigint

            self.pool = cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"), initializer=ignore_sigint)
            for s in self.steps:
                self.futures.append(self.pool.submit(tw.simulate_point, str(self.p["engine"]), s,
                                                     int(self.p["n_record_cycles"]), float(self.p["step_deg"]),
                                                     self.sensors, str(cache)))
        from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

        self.pub_p = self.create_publisher(CylinderPressureCycle, PRESSURE, data_qos(500))
        self.pub_a = self.create_publisher(CycleAverages, AVERAGES, data_qos(100))
        self.rate = RateMeter()
        self.cycles_published = 0
        self.cycle = int(self.p["first_cycle"])
        self.state = "simulating" if self.pool else "loading records"
        self.step_index = -1
        self.truth: dict[int, float] = {}     # step index -> true engine RGF
        self.step_first_cycle: dict[int, int] = {}
        self.behind_s_max = 0.0
        self.error = ""
        self._stop = threading.Event()
        self.done = threading.Event()
        self.guard_topics([PRESSURE, AVERAGES], [])
        self.diag = Diagnostics(self, "test cell", self._collect, float(self.p["diagnostics_period_s"]),
                                hardware_id=str(self.p["frame_id"]))
        self._thread = threading.Thread(target=self._run, name="rgf_testcell", daemon=True)
        self._thread.start()

    @staticmethod
    def _check_testcell() -> None:
        try:
            from ..testcell.engine import MultiCylinderEngine  # noqa: F401
            from ..testcell.sensors import SensorConfig, TestCellRecord  # noqa: F401
        except ImportError as exc:
            raise NodeStartError(f"the simulated test cell (residual_estimator_ros.testcell) is not available: "
                                 f"{exc}; stream saved records with parameter 'records' instead")

    def finished(self) -> bool:
        return bool(self.p["exit_when_done"]) and self.done.is_set()

    # -- streaming --------------------------------------------------------------------------
    def _points(self):
        """(index, StreamPoint, duration_s or None) in schedule order; waits for the worker."""
        while True:
            if self.records:
                for i, r in enumerate(self.records):
                    yield i, tw.load_point(r), None
            else:
                for i, (s, fut) in enumerate(zip(self.steps, self.futures)):
                    self.state = f"simulating step {i} (case {s.case})"
                    while not fut.done():
                        if self._stop.wait(0.1):
                            return
                    path, _wall, _cached = fut.result()
                    yield i, tw.load_point(path), s.duration_s
            if not self.p["loop_schedule"]:
                return

    def _run(self) -> None:
        try:
            if self.p["precompute_all"] and self.futures:
                for i, fut in enumerate(self.futures):
                    self.state = f"simulating step {i} of {len(self.futures)} (all before streaming)"
                    while not fut.done():
                        if self._stop.wait(0.1):
                            return
                    fut.result()  # raises the worker's error, if any
            self._wait_subscribers()
            speed = float(self.p["speedup"])
            t_next = time.monotonic()
            for i, pt, dur in self._points():
                if self._stop.is_set():
                    break
                self.step_index = i
                self.truth[i] = pt.rgf_true
                self.step_first_cycle[i] = self.cycle
                rpm = float(pt.averages["engine_speed_rpm"].mean())
                n = pt.n_cycles if dur is None else max(1, int(round(dur * rpm / 120.0)))
                self.state = f"streaming step {i}"
                for k in range(n):
                    if self._stop.is_set():
                        break
                    j = k % pt.n_cycles
                    period = 120.0 / float(pt.averages["engine_speed_rpm"][j])
                    if speed > 0:
                        t_next += period / speed
                        wait = t_next - time.monotonic()
                        if wait > 0:
                            if self._stop.wait(wait):
                                break
                        else:
                            self.behind_s_max = max(self.behind_s_max, -wait)
                            if -wait > 1.0:
                                t_next = time.monotonic()  # far behind (e.g. waited for the simulation): resync
                    self._publish_cycle(pt, j)
            self.state = "stopped" if self._stop.is_set() else "done"
        except Exception as exc:
            self.error = f"{type(exc).__name__}: {exc}"
            self.state = f"failed: {self.error}"
            self.get_logger().error(f"test cell failed: {self.error}")
        finally:
            self.done.set()

    def _wait_subscribers(self) -> None:
        need = int(self.p["wait_for_subscribers"])
        need_a = int(self.p["wait_for_averages_subscribers"]) or need
        t_end = time.monotonic() + float(self.p["wait_timeout_s"])
        while (need > 0 or need_a > 0) and not self._stop.is_set() and time.monotonic() < t_end:
            if self.pub_p.get_subscription_count() >= need and self.pub_a.get_subscription_count() >= need_a:
                return
            self._stop.wait(0.02)

    def _publish_cycle(self, pt: tw.StreamPoint, j: int) -> None:
        now = time.time_ns()
        rpm = float(pt.averages["engine_speed_rpm"][j])
        frame = str(self.p["frame_id"])
        for c in range(pt.pressure_pa.shape[1]):
            pc = PressureCycle(cycle=self.cycle, cylinder=c + 1, engine_speed_rpm=rpm,
                               theta_start_deg=pt.theta_start_deg, theta_step_deg=pt.theta_step_deg,
                               pressure_pa=pt.pressure_pa[j, c], pegged=False,
                               sensor_id=f"{self.p['sensor_id_prefix']}{c + 1}", stamp_ns=now)
            self.pub_p.publish(to_msg(pc, frame_id=frame))
        av = Averages(cycle=self.cycle, stamp_ns=time.time_ns(), **{f: float(arr[j]) for f, arr in pt.averages.items()})
        self.pub_a.publish(to_msg(av, frame_id=frame))
        self.cycle += 1
        self.cycles_published += 1
        self.rate.tick()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self.pool is not None:
            # a point still converging would hold the process for a minute: end the worker
            # (only finished points are in the cache, so nothing half-written is kept)
            procs = list(getattr(self.pool, "_processes", {}).values())
            self.pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                if proc.is_alive():
                    proc.terminate()
            self.pool = None

    def _collect(self):
        vals = {"state": self.state, "cycles_published": self.cycles_published, "cycle": self.cycle,
                "cycle_rate_hz": self.rate.rate_hz(), "step": self.step_index,
                "steps": len(self.records) or len(self.steps), "speedup": self.p["speedup"],
                "behind_max_ms": self.behind_s_max * 1e3}
        if self.step_index in self.truth:
            vals["rgf_true_step"] = self.truth[self.step_index]
        if self.error:
            return Diagnostics.ERROR, self.state, vals
        return Diagnostics.OK, self.state, vals


def main(argv=None) -> int:
    return run_single_node(TestCellNode, "testcell", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
