"""rgf demo: the whole graph on the simulated test cell, with a live table and a session bag.

Starts test cell, window, estimator, real-time model and recorder in one
process (config/nodes/demo.yaml: an operating-point schedule that moves the
intake cam phaser), prints one table row per estimated window (cycle, real-time
RGF, estimated RGF +/- 1 sigma, converged, the test cell's true RGF), then
stops the graph, closes the bag, prints its path and a one-line summary.
Exit code 0 on success; 1 with the reason when the graph could not run or
produced no converged estimate.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

from .common import (ESTIMATE, REALTIME, NodeStartError, data_qos, discovery_defaults, install_signal_handlers,
                     interrupted_status, load_params)
from .graph import Graph, node_class
from .launch import read_launch

NODES = ["testcell", "window", "estimator", "rtmodel", "recorder"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="demo.yaml", help="launch/parameter file (default config/nodes/demo.yaml)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="seconds of streaming after the first cycle (default: the schedule's length)")
    parser.add_argument("--out", default=None, metavar="DIR", help="bag directory parent (default bags/tmp)")
    parser.add_argument("--speedup", type=float, default=None, help="test-cell speed-up over real time")
    parser.add_argument("--no-liveview", action="store_true",
                        help="no Foxglove live view (rgf_liveview, ws://127.0.0.1:8765 by default)")


class _Monitor:
    """Collects the real-time and estimated RGF and prints the live table."""

    def __init__(self, node, testcell, stream=sys.stdout):
        from residual_estimator_msgs.msg import RealTimeRgf, ResidualEstimate

        self.testcell = testcell
        self.stream = stream
        self.rt: dict[int, Any] = {}
        self.rows: list[dict[str, Any]] = []
        self.n_rt = 0
        self.lock = threading.Lock()
        node.create_subscription(RealTimeRgf, REALTIME, self._on_rt, data_qos(200))
        node.create_subscription(ResidualEstimate, ESTIMATE, self._on_est, data_qos(200))
        self._header()

    def _header(self) -> None:
        print(f"{'cycles':>13} {'intake':>7} {'RT RGF':>7} {'est. RGF +/- 1 sigma':>21} {'conv':>5} "
              f"{'true':>6}  status", file=self.stream)
        print(f"{'':>13} {'deg':>7} {'%':>7} {'%':>21} {'':>5} {'%':>6}", file=self.stream, flush=True)

    def _on_rt(self, m) -> None:
        with self.lock:
            self.rt[int(m.cycle)] = m
            self.n_rt += 1
            for old in [c for c in self.rt if c < int(m.cycle) - 2000]:
                del self.rt[old]

    def _step(self, cycle: int) -> int:
        """Schedule step of a cycle (-1 before the first)."""
        steps = sorted(self.testcell.step_first_cycle.items(), key=lambda kv: kv[1])
        step = -1
        for i, first in steps:
            if cycle >= first:
                step = i
        return step

    def _truth(self, cycle: int) -> float:
        return self.testcell.truth.get(self._step(cycle), math.nan)

    def _on_est(self, m) -> None:
        if m.cylinder != 0:
            return
        with self.lock:
            rts = [self.rt[c] for c in range(int(m.first_cycle), int(m.last_cycle) + 1)
                   if c in self.rt and self.rt[c].valid]
        rt = sum(r.rgf for r in rts) / len(rts) if rts else math.nan
        ip = rts[-1].intake_cam_phase_deg if rts else math.nan
        truth = self._truth(int(m.last_cycle))
        row = {"first": int(m.first_cycle), "last": int(m.last_cycle), "rt": rt, "rgf": m.rgf,
               "rgf_burned": m.rgf_burned,
               "sigma": m.rgf_sigma, "converged": bool(m.converged), "truth": truth, "status": m.status,
               "intake": ip, "step": self._step(int(m.last_cycle))}
        self.rows.append(row)
        est = f"{100 * m.rgf:8.2f} +/- {100 * m.rgf_sigma:5.2f}" if m.converged else f"{'--':>21}"
        status = "ok" if m.converged else m.status[:60]
        print(f"{m.first_cycle:>6}-{m.last_cycle:<6} {ip:7.1f} {100 * rt:7.2f} {est:>21} "
              f"{'yes' if m.converged else 'no':>5} {100 * truth:6.2f}  {status}", file=self.stream, flush=True)


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs) if xs else math.nan


def truth_table(rows: list[dict[str, Any]]) -> list[str]:
    """Summary lines: real-time minus truth next to estimate (burned gas) minus truth, per
    schedule step (phaser point) and overall, over converged windows with a known truth."""
    good = [r for r in rows if r["converged"] and math.isfinite(r["truth"]) and math.isfinite(r["rt"])]
    if not good:
        return []
    out = ["rgf demo: against the test cell's truth (converged windows; % RGF; mean, max abs):",
           f"{'step':>6} {'intake':>7} {'windows':>8} {'true':>6} {'real-time - truth':>20} {'estimate - truth':>20}"]

    def line(label: str, intake: float, rs: list[dict[str, Any]]) -> str:
        rt = [100 * (r["rt"] - r["truth"]) for r in rs]
        est = [100 * (r["rgf_burned"] - r["truth"]) for r in rs]
        truth = _mean([100 * r["truth"] for r in rs])
        return (f"{label:>6} {intake:7.1f} {len(rs):8d} {truth:6.2f} {_mean(rt):+9.2f} {max(map(abs, rt)):9.2f}"
                f"  {_mean(est):+9.2f} {max(map(abs, est)):9.2f}")

    for step in sorted({r["step"] for r in good}):
        rs = [r for r in good if r["step"] == step]
        out.append(line(str(step), _mean([r["intake"] for r in rs]), rs))
    out.append(line("all", math.nan, good))
    return out


def run(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    try:
        spec, files = read_launch(args.config)
    except (FileNotFoundError, ValueError) as exc:
        print(f"rgf demo: {exc}", file=sys.stderr)
        return 1
    names = [n for n in (spec.get("nodes") or NODES) if not (args.no_liveview and n == "liveview")]
    params = {node_class(n).NODE_NAME: load_params(node_class(n).NODE_NAME, files) for n in names}
    if args.out:
        params.setdefault("rgf_recorder", {})["output_dir"] = args.out
    if args.speedup is not None:
        params.setdefault("rgf_testcell", {})["speedup"] = args.speedup
    duration = args.duration if args.duration is not None else float(spec.get("duration_s", 0) or 0)
    ctx = rclpy.Context()
    discovery_defaults("rgf demo")
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    install_signal_handlers(stop)
    graph = None
    mon_node = None
    t_start = time.monotonic()
    try:
        print("rgf demo: starting the graph (the estimator worker compiles numba kernels on its first run; "
              "the test cell simulates each operating point once, then caches it under out/cache/)",
              file=sys.stderr, flush=True)
        graph = Graph(ctx, names, params)
        tc = graph.nodes["testcell"]
        rec = graph.nodes.get("recorder")
        mon_node = Node("rgf_demo_monitor", context=ctx)
        mon = _Monitor(mon_node, tc)
        ex = graph._executor()
        ex.add_node(mon_node)
        last_state = ""
        t_first = None
        while not stop.is_set() and ctx.ok():
            ex.spin_once(timeout_sec=0.05)
            if tc.state != last_state and not tc.state.startswith("streaming"):
                print(f"rgf demo: test cell {tc.state}", file=sys.stderr, flush=True)
            last_state = tc.state
            if t_first is None and tc.cycles_published:
                t_first = time.monotonic()
            if tc.done.is_set():
                break
            if duration and t_first is not None and time.monotonic() - t_first > duration:
                break
        # let the last window reach the estimator and its result come back (to the monitor too:
        # it is on the graph's executor)
        graph.drain(stop)
        ex.remove_node(mon_node)
        if tc.error:
            print(f"rgf demo: the test cell failed: {tc.error}", file=sys.stderr)
            return 1
        bag = rec.bag_dir if rec is not None else None
        graph.close()
        graph = None
        rows = mon.rows
        conv = [r for r in rows if r["converged"]]
        # the test cell's truth counts burned gas at IVC: compare like with like
        errs = [r["rgf_burned"] - r["truth"] for r in conv if math.isfinite(r["truth"])]
        rt_err = [r["rt"] - r["rgf"] for r in conv if math.isfinite(r["rt"])]
        size = sum(f.stat().st_size for f in Path(bag).glob("*.mcap")) / 1e6 if bag else 0.0
        print(f"rgf demo: bag {bag}")
        summary = (f"rgf demo: {tc.cycles_published} cycles in {time.monotonic() - t_start:.0f} s, "
                   f"{mon.n_rt} real-time RGF, {len(rows)} windows, {len(conv)} converged")
        if errs:
            summary += (f", estimate (burned gas) - truth {100 * sum(errs) / len(errs):+.2f} % RGF mean, "
                        f"{100 * max(abs(e) for e in errs):.2f} max")
        if rt_err:
            summary += f", real-time - estimate {100 * sum(rt_err) / len(rt_err):+.2f} % RGF mean"
        summary += f", bag {size:.1f} MB"
        for ln in truth_table(rows):
            print(ln)
        print(summary)
        if stop.is_set():
            print("rgf demo: interrupted (graph stopped in order, bag closed)", file=sys.stderr)
            return interrupted_status(stop)
        if tc.cycles_published == 0:
            print("rgf demo: FAILED: the test cell published no cycles", file=sys.stderr)
            return 1
        if not conv:
            print("rgf demo: FAILED: no window produced a converged estimate", file=sys.stderr)
            return 1
        return 0
    except NodeStartError as exc:
        if stop.is_set():
            print(f"rgf demo: interrupted ({exc})", file=sys.stderr)
            return interrupted_status(stop)
        print(f"rgf demo: FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if graph is not None:
            graph.close()
        if mon_node is not None:
            mon_node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
