"""rgf doe: record a design-of-experiments session for calibrating the real-time model.

Runs test cell, window, estimator and recorder in one process (config/nodes/doe.yaml)
with the test cell's schedule taken from a DOE plan (``rtmodel/doe.py``): each operating
point is simulated to cyclic convergence (cached under out/cache/testcell), then held for
``hold_s`` s of engine time while the graph estimates RGF window by window and the recorder
writes every message to a bag. Prints the bag path and a summary; fit it with
``rgf rtmodel fit --from-bags BAG --grid GRID.yaml``. Exit 0 when the session produced at
least one converged estimate, 1 otherwise (with the reason).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Any

from .common import ESTIMATE, NodeStartError, data_qos, install_signal_handlers, load_params
from .graph import Graph, node_class
from .launch import read_launch


# the queued windows of a session are estimated after the last point (minutes on a loaded
# machine); a hang guard, not a deadline
DRAIN_MAX_S = 1800.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plan", required=True, help="DOE plan YAML (config/doe/*.yaml)")
    parser.add_argument("--config", default="doe.yaml", help="launch/parameter file (default config/nodes/doe.yaml)")
    parser.add_argument("--out", default=None, metavar="DIR", help="bag directory parent (default bags/tmp)")
    parser.add_argument("--bag-name", default=None, help="bag directory name (default rgf_<date>_<time>)")
    parser.add_argument("--speedup", type=float, default=None, help="test-cell speed-up over real time")
    parser.add_argument("--cache-dir", default=None, help="test-cell cache (default out/cache/testcell)")


def node_params(args: argparse.Namespace) -> tuple[list[str], dict[str, dict[str, Any]]]:
    """Node names and parameters of the session: the launch file's, the plan's schedule, the options."""
    from ..rtmodel.doe import DoePlan

    plan = DoePlan.load(args.plan)
    spec, files = read_launch(args.config)
    names = list(spec["nodes"])
    if "testcell" not in names or "recorder" not in names:
        raise ValueError(f"{args.config}: a DOE session needs the testcell and recorder nodes")
    params = {node_class(n).NODE_NAME: load_params(node_class(n).NODE_NAME, files) for n in names}
    tc = params["rgf_testcell"]
    tc.update(plan.schedule_params())
    if args.speedup is not None:
        tc["speedup"] = args.speedup
    if args.cache_dir:
        tc["cache_dir"] = args.cache_dir
    if args.out:
        params["rgf_recorder"]["output_dir"] = args.out
    if args.bag_name:
        params["rgf_recorder"]["bag_name"] = args.bag_name
    return names, params


def run(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from residual_estimator_msgs.msg import ResidualEstimate

    try:
        names, params = node_params(args)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        print(f"rgf doe: {exc}", file=sys.stderr)
        return 1
    n_points = len(params["rgf_testcell"]["schedule.case"])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    install_signal_handlers(stop)
    graph = mon = None
    seen = {"windows": 0, "converged": 0}

    def on_est(m) -> None:
        if m.cylinder == 0:
            seen["windows"] += 1
            seen["converged"] += bool(m.converged)

    t0 = time.monotonic()
    try:
        print(f"rgf doe: {n_points} operating points; the test cell simulates each once (cached), "
              "then holds it while the graph records", file=sys.stderr, flush=True)
        graph = Graph(ctx, names, params)
        tc, rec = graph.nodes["testcell"], graph.nodes["recorder"]
        mon = Node("rgf_doe_monitor", context=ctx)
        mon.create_subscription(ResidualEstimate, ESTIMATE, on_est, data_qos(200))
        ex = graph._executor()
        ex.add_node(mon)
        last_state = ""
        while not stop.is_set() and ctx.ok() and not tc.done.is_set():
            ex.spin_once(timeout_sec=0.05)
            if tc.state != last_state:
                print(f"rgf doe: test cell {tc.state} ({seen['converged']} converged windows so far)",
                      file=sys.stderr, flush=True)
                last_state = tc.state
        if not stop.is_set():
            print("rgf doe: the plan is done; estimating the windows still queued ...", file=sys.stderr, flush=True)
        graph.drain(stop, max_s=DRAIN_MAX_S)
        ex.remove_node(mon)
        if tc.error:
            print(f"rgf doe: the test cell failed: {tc.error}", file=sys.stderr)
            return 1
        bag = rec.bag_dir
        graph.close()
        graph = None
        print(f"rgf doe: bag {bag}")
        print(f"rgf doe: {n_points} points, {tc.cycles_published} cycles in {time.monotonic() - t0:.0f} s, "
              f"{seen['windows']} engine-mean windows, {seen['converged']} converged")
        if not seen["converged"]:
            print("rgf doe: FAILED: no window produced a converged estimate", file=sys.stderr)
            return 1
        return 0
    except NodeStartError as exc:
        print(f"rgf doe: FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if graph is not None:
            graph.close()
        if mon is not None:
            mon.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
