"""rgf launch CONFIG.yaml: start a configured graph of nodes (a stand-in for ros2 launch).

The file holds a ``launch:`` section and, optionally, ROS parameter blocks
(``rgf_window: ros__parameters: ...``) that override the listed parameter files::

    launch:
      nodes: [testcell, window, estimator, rtmodel, recorder]
      mode: single          # single = one process (MultiThreadedExecutor); processes = one per node
      params_files: [window.yaml, recorder.yaml]   # relative to this file, else config/nodes/
      duration_s: 0         # stop after this long, s; 0 = until Ctrl-C or the sources are done
      namespace: /          # the graph's namespace (topics and nodes move with it, e.g. /cell7)
      allow_sim_time_switch: false   # true: use_sim_time may be set remotely (else read-only)

``--namespace /cell7`` (or ``launch.namespace``) puts every node in /cell7, as
``--ros-args -r __ns:=/cell7`` does: topics become /cell7/rgf/pressure, ...
Parameter blocks select nodes by fully-qualified name as in rcl: ``rgf_window:``
is the node in the root namespace only; ``/**/rgf_window:`` (the shipped files)
matches it in any namespace, ``/cell7/rgf_window:`` only in /cell7.

DDS discovery stays on loopback unless ROS_AUTOMATIC_DISCOVERY_RANGE is set;
the effective range and domain id are logged at start.

Ctrl-C (SIGINT) or SIGTERM stops the graph cleanly: sources first, a short
drain, then the processing nodes, the recorder last (its bag is closed).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import yaml

from ..paths import config_dir
from .common import (NodeStartError, discovery_defaults, install_signal_handlers, interrupted_status, load_params,
                     normalize_namespace, qualify)
from .graph import NODES, STOP_ORDER, Graph, node_class

SOURCES = ("testcell", "player")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", help="launch file (YAML with a 'launch:' section)")
    parser.add_argument("--mode", choices=["single", "processes"], default=None,
                        help="override launch.mode: one process, or one process per node")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="override launch.duration_s (0 = until Ctrl-C / sources done)")
    parser.add_argument("--liveview", action="store_true",
                        help="add the Foxglove live view (rgf_liveview, ws://127.0.0.1:8765) to the graph")
    parser.add_argument("--namespace", default=None, metavar="NS",
                        help="override launch.namespace: run the whole graph in NS (e.g. /cell7), "
                             "as -r __ns:=NS does; default /")
    parser.add_argument("--allow-sim-time-switch", action="store_true",
                        help="let other participants set use_sim_time on the nodes (read-only otherwise)")


def read_launch(path: str | os.PathLike) -> tuple[dict[str, Any], list[Path]]:
    """The launch section and the full list of parameter files (the launch file itself last)."""
    p = Path(path)
    if not p.is_file():
        cand = config_dir() / "nodes" / p.name
        if not cand.is_file():
            raise FileNotFoundError(f"launch file {path} not found (also looked at {cand})")
        p = cand
    data = yaml.safe_load(p.read_text()) or {}
    spec = data.get("launch")
    if not isinstance(spec, dict) or not spec.get("nodes"):
        raise ValueError(f"{p}: needs a 'launch:' section with a 'nodes:' list (known: {', '.join(NODES)})")
    unknown = set(spec["nodes"]) - set(NODES)
    if unknown:
        raise ValueError(f"{p}: unknown node(s) {sorted(unknown)}; known: {', '.join(NODES)}")
    files: list[Path] = []
    for f in spec.get("params_files", []) or []:
        for c in (p.parent / f, config_dir() / "nodes" / f):
            if c.is_file():
                files.append(c)
                break
        else:
            raise FileNotFoundError(f"{p}: parameter file {f} not found next to it or in config/nodes/")
    files.append(p)
    return spec, files


def run(args: argparse.Namespace) -> int:
    try:
        spec, files = read_launch(args.config)
    except (FileNotFoundError, ValueError) as exc:
        print(f"rgf launch: {exc}", file=sys.stderr)
        return 2
    mode = args.mode or spec.get("mode", "single")
    duration = float(args.duration if args.duration is not None else spec.get("duration_s", 0) or 0)
    names = list(spec["nodes"])
    if args.liveview and "liveview" not in names:
        names.append("liveview")
        files.insert(0, config_dir() / "nodes" / "liveview.yaml")
    try:
        ns = normalize_namespace(args.namespace if args.namespace is not None else spec.get("namespace", "/"))
    except ValueError as exc:
        print(f"rgf launch: {exc}", file=sys.stderr)
        return 2
    allow_sim = bool(args.allow_sim_time_switch or spec.get("allow_sim_time_switch", False))
    discovery_defaults("rgf launch")
    if mode == "processes":
        return run_processes(names, files, duration, ns, allow_sim)
    return run_single(names, files, duration, ns, allow_sim)


def namespace_args(namespace: str) -> list[str]:
    """ROS arguments that put every node of a process into ``namespace``."""
    return [] if namespace == "/" else ["--ros-args", "-r", f"__ns:={namespace}"]


def run_single(names: list[str], files: list[Path], duration_s: float, namespace: str = "/",
               allow_sim_time_switch: bool = False) -> int:
    """All nodes in this process on one MultiThreadedExecutor."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    params = {node_class(n).NODE_NAME: load_params(qualify(node_class(n).NODE_NAME, namespace), files)
              for n in names}
    if allow_sim_time_switch:
        for p in params.values():
            p["allow_sim_time_switch"] = True
    ctx = rclpy.Context()
    rclpy.init(args=["rgf", *namespace_args(namespace)], context=ctx,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    install_signal_handlers(stop)
    graph = None
    try:
        graph = Graph(ctx, names, params)
        print(f"rgf launch: running {', '.join(graph.nodes)} in one process, namespace {namespace} "
              f"(Ctrl-C stops)", file=sys.stderr)
        srcs = [graph.nodes[s] for s in SOURCES if s in graph.nodes]

        def sources_done() -> bool:
            return bool(srcs) and all(getattr(s, "finished", lambda: False)() for s in srcs)

        graph.spin(stop, until=sources_done, timeout_s=duration_s or None)
        if sources_done() and not stop.is_set():
            graph.drain(stop)      # the last window and its estimate are still on their way
        return interrupted_status(stop)
    except NodeStartError as exc:
        print(f"rgf launch: {exc}", file=sys.stderr)
        return interrupted_status(stop, 1)
    finally:
        if graph is not None:
            graph.close()
            print("rgf launch: stopped", file=sys.stderr)
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def run_processes(names: list[str], files: list[Path], duration_s: float, namespace: str = "/",
                  allow_sim_time_switch: bool = False) -> int:
    """One child process per node (same environment: discovery range and domain are inherited)."""
    stop = threading.Event()
    install_signal_handlers(stop)
    procs: dict[str, subprocess.Popen] = {}
    fargs = [a for f in files for a in ("--params-file", str(f))]
    if allow_sim_time_switch:
        fargs += ["-p", "allow_sim_time_switch:=true"]
    for n in [x for x in NODES if x in names]:
        cmd = [sys.executable, "-m", f"residual_estimator_ros.nodes.{n}_node", *fargs, *namespace_args(namespace)]
        # own process group: a terminal Ctrl-C reaches only us, and we stop the children in order
        procs[n] = subprocess.Popen(cmd, start_new_session=True)
    print(f"rgf launch: started {', '.join(f'{n} (pid {p.pid})' for n, p in procs.items())}", file=sys.stderr)
    rc = 0
    t_end = time.monotonic() + duration_s if duration_s else None
    srcs = [procs[s] for s in SOURCES if s in procs]
    while not stop.is_set():
        if t_end is not None and time.monotonic() > t_end:
            break
        failed = [n for n, p in procs.items() if p.poll() not in (None, 0)]
        if failed:
            print(f"rgf launch: node(s) {failed} exited with an error; stopping the graph", file=sys.stderr)
            rc = 1
            break
        if srcs and all(p.poll() == 0 for p in srcs):
            break  # sources finished their schedule / bag
        stop.wait(0.1)
    for n in STOP_ORDER:
        p = procs.get(n)
        if p is None or p.poll() is not None:
            continue
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=15.0)
        except subprocess.TimeoutExpired:
            print(f"rgf launch: {n} did not stop in 15 s; killing it", file=sys.stderr)
            p.kill()
            p.wait()
        if n in SOURCES:
            time.sleep(0.3)  # let in-flight messages reach the recorder
    # 130 / -SIGINT: the child stopped on the SIGINT we sent it, cleanly
    clean = (0, -signal.SIGINT, 128 + signal.SIGINT)
    bad = {n: p.returncode for n, p in procs.items() if p.returncode not in clean}
    if bad:
        rc = 1
        print(f"rgf launch: exit codes {bad}", file=sys.stderr)
    print("rgf launch: stopped", file=sys.stderr)
    return interrupted_status(stop, rc) if rc == 0 else rc
