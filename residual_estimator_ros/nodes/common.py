"""Shared ROS glue: topics and QoS, parameter files, diagnostics, spinning (messages: ``convert``).

Only this package (``nodes/``) imports rclpy. Everything computed lives in the
pure layers; this module just moves data between them and ROS.
"""

from __future__ import annotations

import argparse
import inspect
import math
import os
import re
import signal
import sys
import threading
import time
from collections import deque
from enum import Enum
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import yaml

from ..paths import config_dir

# -- topics --------------------------------------------------------------------------------
# Relative names, as rcl resolves them: in the default namespace "/" they are /rgf/pressure
# etc. (the names of the shipped bags); `-r __ns:=/cell7` moves the whole graph to
# /cell7/rgf/pressure, ... Diagnostics are relative too, so two cells do not mix theirs.
PRESSURE = "rgf/pressure"        # CylinderPressureCycle, one per cylinder per cycle
AVERAGES = "rgf/averages"        # CycleAverages, one per cycle
WINDOW = "rgf/window"            # CycleWindow, one per window (ok or rejected)
ESTIMATE = "rgf/estimate"        # ResidualEstimate, per cylinder and engine mean (cylinder 0)
REALTIME = "rgf/realtime"        # RealTimeRgf, one per cycle
DIAGNOSTICS = "diagnostics"      # diagnostic_msgs/DiagnosticArray from every node

TOPIC_TYPES = {
    PRESSURE: "residual_estimator_msgs/msg/CylinderPressureCycle",
    AVERAGES: "residual_estimator_msgs/msg/CycleAverages",
    WINDOW: "residual_estimator_msgs/msg/CycleWindow",
    ESTIMATE: "residual_estimator_msgs/msg/ResidualEstimate",
    REALTIME: "residual_estimator_msgs/msg/RealTimeRgf",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}


# -- names (rcl rules, without rclpy) -----------------------------------------------------
_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def normalize_namespace(namespace: str | None) -> str:
    """'' / None -> '/', 'cell7' or '/cell7/' -> '/cell7'; a token that rcl would refuse
    (empty, leading digit, characters outside [A-Za-z0-9_]) is a ValueError naming it."""
    body = (namespace or "/").strip().strip("/")
    tokens = body.split("/") if body else []
    for t in tokens:
        if not _TOKEN.match(t):
            raise ValueError(f"invalid namespace {namespace!r}: token {t!r} (letters, digits, '_'; "
                             f"no leading digit, no empty token)")
    return "/" + "/".join(tokens)


def qualify(name: str, namespace: str = "/") -> str:
    """Fully-qualified name of a topic or node: absolute names unchanged, relative ones
    expanded in ``namespace`` ('rgf/pressure' in '/cell7' -> '/cell7/rgf/pressure')."""
    if name.startswith("/"):
        return name
    ns = normalize_namespace(namespace)
    return f"{ns.rstrip('/')}/{name}"


def relative_to(name: str, namespace: str) -> str | None:
    """'/cell7/rgf/pressure' relative to '/cell7' -> 'rgf/pressure'; None when the name lies
    outside the namespace. Everything absolute is inside '/'."""
    ns = normalize_namespace(namespace).rstrip("/") + "/"
    return name[len(ns):] if name.startswith(ns) and len(name) > len(ns) else None


def node_key_matches(key: str, node_fqn: str) -> bool:
    """Does a params-file key select the node ``node_fqn`` ('/cell7/rgf_rtmodel')? rcl's rule:
    a key without a leading '/' is taken from the root ('my_rt' = '/my_rt'), '/*' stands for
    one name token and '/**' for any number of them (also none)."""
    k = key if key.startswith("/") else "/" + key
    rx = ""
    for part in re.split(r"(/\*\*|/\*)", k):
        rx += {"/**": r"(/[A-Za-z0-9_]+)*", "/*": r"/[A-Za-z0-9_]+"}.get(part, re.escape(part))
    return re.fullmatch(rx, node_fqn) is not None


def node_identity(default_name: str, ros_args: Sequence[str]) -> tuple[str, str]:
    """(node name, namespace) after the ``--ros-args -r __node:=NAME -r __ns:=/NS`` remaps that
    rcl would apply to a node created as ``default_name`` (also 'node:__ns:=' rules for that
    node; the first matching rule wins, as in rcl)."""
    name: str | None = None
    ns: str | None = None
    in_ros = False
    args = list(ros_args)
    i = 0
    while i < len(args):
        a = args[i]
        i += 1
        if a == "--ros-args":
            in_ros = True
            continue
        if a == "--":
            in_ros = False
            continue
        if not in_ros:
            continue
        if a in ("-r", "--remap") and i < len(args):
            rule = args[i]
            i += 1
        elif a.startswith("--remap="):
            rule = a[len("--remap="):]
        else:
            continue
        lhs, sep, rhs = rule.partition(":=")
        if not sep:
            continue
        node, _, what = lhs.rpartition(":")
        if node and node != default_name:
            continue
        if what in ("__node", "__name") and name is None:
            name = rhs
        elif what == "__ns" and ns is None:
            ns = rhs
    return name or default_name, normalize_namespace(ns)
# Who the graph expects on each topic (the topic guard's default for input topics). Topics and
# node names are relative: the guard resolves both in the guarded node's namespace, so the
# window in /cell7 expects /cell7/rgf_testcell on /cell7/rgf/pressure (fully-qualified names).
EXPECTED_PUBLISHERS = {
    PRESSURE: ["rgf_testcell", "rgf_player"],
    AVERAGES: ["rgf_testcell", "rgf_player"],
    WINDOW: ["rgf_window", "rgf_player"],
    ESTIMATE: ["rgf_estimator", "rgf_player"],
    REALTIME: ["rgf_rtmodel", "rgf_player"],
}


def msg_class(type_name: str):
    """'pkg/msg/Type' -> the generated Python class.

    Only a valid name of an installed interface package is imported (names come from bags and
    the live graph): anything else raises ``record.names.UnsafeNameError`` (a ValueError).
    """
    import importlib

    from ..record.names import installed_msg_file

    installed_msg_file(type_name)
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def data_qos(depth: int = 200):
    """Reliable, volatile, keep-last: every data topic of the project."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


# -- parameters ----------------------------------------------------------------------------
def node_config_file(name: str) -> Path:
    """config/nodes/<name>.yaml."""
    return config_dir() / "nodes" / f"{name}.yaml"


def load_params(node: str, files: Iterable[str | os.PathLike]) -> dict[str, Any]:
    """Parameters of a node from ROS-layout YAML files (``key: ros__parameters: ...``).

    ``node`` is the node's fully-qualified name ('/cell7/rgf_rtmodel'; a bare name means the
    root namespace). Keys select nodes as in rcl (``node_key_matches``): 'rgf_rtmodel' and
    '/rgf_rtmodel' the node in '/', '/cell7/rgf_rtmodel' the node in /cell7, '/**/rgf_rtmodel'
    that name in any namespace, '/**' every node. Matching blocks apply in file order, later
    ones (and later files) override earlier ones. Nested dicts are flattened with '.' like ROS.
    A block for the node's bare name that does not match because the node is namespaced is
    reported on stderr (the usual slip: use '/**/name' or '/ns/name').
    """
    fqn = qualify(node, "/")
    out: dict[str, Any] = {}
    for f in files:
        data = yaml.safe_load(Path(f).read_text()) or {}
        for key, block in data.items():
            if not (isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict)):
                continue
            if node_key_matches(str(key), fqn):
                out.update(_flatten(block["ros__parameters"]))
            elif str(key).lstrip("/") == fqn.rsplit("/", 1)[-1]:
                print(f"{f}: block {key!r} is for /{str(key).lstrip('/')}, not {fqn} "
                      f"(use '/**/{str(key).lstrip('/')}' or '{fqn}')", file=sys.stderr)
    return out


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def overrides(params: dict[str, Any]) -> list:
    """rclpy Parameter overrides from a flat dict."""
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in params.items()]


def sub_dict(params: dict[str, Any], prefix: str) -> dict[str, Any]:
    """{'ingest.n_cylinders': 6, ...} -> {'n_cylinders': 6, ...} for one prefix."""
    p = prefix + "."
    return {k[len(p):]: v for k, v in params.items() if k.startswith(p)}


# -- callbacks -------------------------------------------------------------------------
def guarded(node, counter, fn: Callable) -> Callable:
    """Wrap a subscription callback: an unexpected exception is logged and counted
    (``internal_error``) instead of killing the executor, so one odd message cannot stop a node."""
    import traceback

    def call(*args):
        try:
            return fn(*args)
        except Exception as exc:
            counter.add("internal_error", f"{type(exc).__name__}: {exc}")
            node.get_logger().error(f"{fn.__name__} failed: {type(exc).__name__}: {exc}\n"
                                    f"{traceback.format_exc(limit=3)}", throttle_duration_sec=5.0)

    return with_arity_of(fn, call)


def with_arity_of(fn: Callable, call: Callable) -> Callable:
    """``call`` behind a callback taking the arguments ``fn`` requires: rclpy passes the message
    info only to callbacks that require two arguments."""
    required = [p for p in inspect.signature(fn).parameters.values() if p.default is inspect.Parameter.empty]
    if len(required) >= 2:
        return MessageInfoCallback(call)
    return lambda msg: call(msg)


class MessageInfoCallback:
    """A (msg, info) subscription callback that works on every executor of ``ExecutorKind``.

    rclpy sees two required parameters (``__signature__``) and so takes the message info. The
    SingleThreadedExecutor and MultiThreadedExecutor then call ``f(msg, info)``; the EventsExecutor
    of rclpy 7.1 calls ``f((msg, info))``, one tuple (a plain two-argument function raises there),
    so one argument is unpacked."""

    __signature__ = inspect.Signature([inspect.Parameter("msg", inspect.Parameter.POSITIONAL_ONLY),
                                       inspect.Parameter("info", inspect.Parameter.POSITIONAL_ONLY)])

    def __init__(self, call: Callable):
        self.call = call

    def __call__(self, *args):
        if len(args) == 1:    # the EventsExecutor's (msg, info) tuple
            args = args[0]
        return self.call(*args)


# -- diagnostics ---------------------------------------------------------------------------
class RateMeter:
    """Message rate over a sliding time span (Hz) and a total count."""

    def __init__(self, span_s: float = 5.0):
        self.span_s = span_s
        self._t: deque[float] = deque()
        self.count = 0

    def tick(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        self._t.append(now)
        self.count += 1
        while self._t and now - self._t[0] > self.span_s:
            self._t.popleft()

    def rate_hz(self, now: float | None = None) -> float:
        now = time.monotonic() if now is None else now
        while self._t and now - self._t[0] > self.span_s:
            self._t.popleft()
        if len(self._t) < 2:
            return 0.0
        return (len(self._t) - 1) / max(self._t[-1] - self._t[0], 1e-9)


class LatencyStats:
    """Recent latencies (s) with percentiles.

    A preallocated ring buffer (not a deque): the diagnostics timer that reads the percentiles
    runs on the real-time node's executor, and every cycle arriving meanwhile waits behind it, so
    the read must not copy a deque into an array and pay numpy's generic percentile set-up."""

    def __init__(self, keep: int = 10000):
        self._buf = np.empty(max(int(keep), 1))
        self._n = 0  # values added so far (the ring holds the last min(_n, keep))

    def add(self, seconds: float) -> None:
        self._buf[self._n % self._buf.size] = seconds
        self._n += 1

    def __len__(self) -> int:
        return min(self._n, self._buf.size)

    def percentile_ms(self, q: float) -> float:
        return self.percentiles_ms((q,))[0]

    def percentiles_ms(self, qs: Sequence[float]) -> list[float]:
        """Several percentiles (numpy's default linear method, same values) in one partition."""
        if not self._n:
            return [math.nan] * len(qs)
        return [v * 1e3 for v in percentiles_linear(self._buf[:len(self)], qs)]

    def values(self) -> np.ndarray:
        """The kept values, oldest first."""
        n, k = self._n, self._buf.size
        if n <= k:
            return self._buf[:n].copy()
        i = n % k
        return np.concatenate([self._buf[i:], self._buf[:i]])


def percentiles_linear(a: np.ndarray, qs: Sequence[float]) -> list[float]:
    """``np.percentile(a, qs)`` (method "linear") for a 1-D array, bit for bit, by one
    ``np.partition`` instead of numpy's general machinery (~10x less time for a few percentiles
    of a few thousand values). Non-finite values: numpy itself."""
    n = a.size
    if n == 0 or not np.isfinite(a).all():
        return [float(v) for v in np.percentile(a, qs)]
    pos = [(n - 1) * (float(q) / 100.0) for q in qs]
    lo = [min(int(math.floor(p)), n - 1) for p in pos]
    hi = [min(i + 1, n - 1) for i in lo]
    part = np.partition(a, sorted(set(lo + hi)))
    out = []
    for p, i, j in zip(pos, lo, hi):
        va, vb, g = float(part[i]), float(part[j]), p - i
        d = vb - va
        out.append(vb - d * (1.0 - g) if g >= 0.5 else va + d * g)  # numpy's _lerp, both branches
    return out


class Diagnostics:
    """Publishes one DiagnosticStatus per node on /diagnostics every ``period_s``.

    ``collect()`` returns (level, message, {key: value}); values are stringified.
    """

    OK, WARN, ERROR = 0, 1, 2

    def __init__(self, node, name: str, collect: Callable[[], tuple[int, str, dict[str, Any]]],
                 period_s: float = 1.0, hardware_id: str = ""):
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = node
        self.name = name
        self.collect = collect
        self.hardware_id = hardware_id
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.timer = node.create_timer(period_s, self.publish) if period_s > 0 else None

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        level, message, values = self.collect()
        guard = getattr(self.node, "topic_guard", None)
        if guard is not None:  # a foreign publisher on the node's topics makes it ERROR
            level, message, values = guard.merge(level, message, values)
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus()
        st.level = bytes([int(level)])
        st.name = f"{self.node.get_name()}: {self.name}"
        st.message = message
        st.hardware_id = self.hardware_id
        st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
        arr.status = [st]
        self.pub.publish(arr)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def reject_values(counter, prefix: str = "rejected") -> dict[str, Any]:
    """Diagnostic key/values for a RejectCounter: total, per reason, last detail per reason."""
    out: dict[str, Any] = {f"{prefix}_total": counter.total()}
    for reason, n in counter.as_dict().items():
        out[f"{prefix}.{reason}"] = n
        if reason in counter.last_detail:
            out[f"{prefix}.{reason}.last"] = counter.last_detail[reason]
    return out


def worst_reason(counter) -> str:
    """Summary naming the most frequent reason and, when different, the latest one."""
    if not counter.total():
        return "none"
    most = max(counter.counts, key=counter.counts.get)
    txt = f"most: {most} ({int(counter.counts[most])})"
    last = getattr(counter, "last_reason", "")
    if last and last != most:
        txt += f", latest: {last}"
    return txt


# -- running ---------------------------------------------------------------------------
def add_common_arguments(parser: argparse.ArgumentParser, default_name: str) -> None:
    parser.add_argument("--params-file", action="append", default=None, metavar="YAML",
                        help=f"ROS parameter file(s) (node: ros__parameters:); default "
                             f"config/nodes/{default_name}.yaml")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                        help="override one parameter (YAML value), like ros2 run's -p")


def params_from_args(node_name: str, default_file: str, args: argparse.Namespace) -> dict[str, Any]:
    """Parameters for the node ``node_name`` (fully-qualified after remaps) from --params-file
    (default config/nodes/<default_file>.yaml) and -p overrides."""
    files = args.params_file if args.params_file else [node_config_file(default_file)]
    params = load_params(node_name, files)
    for item in args.param:
        if ":=" not in item:
            raise SystemExit(f"--param expects NAME:=VALUE, got {item!r}")
        k, v = item.split(":=", 1)
        params[k] = yaml.safe_load(v)
    return params


class ExecutorKind(str, Enum):
    """How a node process runs its callbacks (``--executor`` of every node executable)."""

    SINGLE = "single"  # rclpy SingleThreadedExecutor: one thread, rebuilds its wait set in Python per wake
    MULTI = "multi"    # MultiThreadedExecutor (``threads``): callbacks of one node may overlap
    EVENTS = "events"  # rclpy.experimental.EventsExecutor: one thread, C++ event queue, no wait-set rebuild


def make_executor(kind: ExecutorKind, context, threads: int = 4):
    """A new rclpy executor of ``kind`` on ``context``."""
    kind = ExecutorKind(kind)
    if kind is ExecutorKind.EVENTS:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    if kind is ExecutorKind.SINGLE:
        return SingleThreadedExecutor(context=context)
    return MultiThreadedExecutor(num_threads=threads, context=context)


def spin(nodes: Sequence, context, stop: threading.Event | None = None, threads: int = 4,
         until: Callable[[], bool] | None = None, executor: ExecutorKind | None = None) -> None:
    """Spin nodes until SIGINT/SIGTERM, ``stop`` or ``until()`` on an ``executor``; without one,
    threads = 1 is the SingleThreadedExecutor, else a MultiThreadedExecutor of ``threads``."""
    from rclpy.executors import ExternalShutdownException

    kind = executor or (ExecutorKind.SINGLE if threads == 1 else ExecutorKind.MULTI)
    ex = make_executor(kind, context, threads if threads > 1 else 4)
    for n in nodes:
        ex.add_node(n)
    stop = stop or threading.Event()
    try:
        while context.ok() and not stop.is_set() and not (until and until()):
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        join_callbacks(ex)
        ex.shutdown(timeout_sec=2.0)


def join_callbacks(executor, timeout_s: float = 10.0, poll_s: float = 0.002) -> bool:
    """Wait until the callbacks a MultiThreadedExecutor handed to its worker threads have finished,
    at most ``timeout_s``; True when none is left running.

    Call it after the last ``spin_once`` and before a node is closed or destroyed (or the executor
    shut down): ``spin_once`` returns as soon as it has submitted a callback, which may still run
    in a worker thread and would then use a destroyed publisher or guard condition. The executors
    that run callbacks in the spinning thread have none in flight. An exception of a joined
    callback is printed (``spin_once`` would have raised it at its next call), not left for
    rclpy to report as "never retrieved"."""
    import traceback

    futures = getattr(executor, "_futures", None)   # rclpy's MultiThreadedExecutor: submitted, not yet reaped
    if not futures:
        return True
    t_end = time.monotonic() + timeout_s
    while not all(f.done() for f in futures):
        if time.monotonic() > t_end:
            return False
        time.sleep(poll_s)
    done, futures[:] = list(futures), []
    for f in done:
        exc = f.exception()
        if exc is not None:
            print("a callback that finished at shutdown failed:\n"
                  + "".join(traceback.format_exception(exc)), file=sys.stderr)
    return True


# Set by the signal handlers below: long start-up waits (the estimator worker's warm-up)
# poll it so that Ctrl-C during set-up stops at once instead of after the warm-up.
SHUTDOWN_REQUESTED = threading.Event()


def install_signal_handlers(stop: threading.Event) -> None:
    """SIGINT/SIGTERM set ``stop`` (and SHUTDOWN_REQUESTED) so the caller can close bags and shut
    down in order (the signal number is kept for :func:`interrupted_status`)."""
    SHUTDOWN_REQUESTED.clear()

    def handler(signum, frame):
        stop.signum = signum  # type: ignore[attr-defined]
        stop.set()
        SHUTDOWN_REQUESTED.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def interrupted_status(stop: threading.Event, default: int = 0) -> int:
    """Exit status of a run: 128 + the signal number when a signal stopped it (130 for Ctrl-C,
    143 for SIGTERM, as shells report them), else ``default``."""
    signum = getattr(stop, "signum", None)
    return 128 + int(signum) if stop.is_set() and signum else default


def run_single_node(node_cls, default_file: str, argv: Sequence[str] | None = None,
                    description: str = "", threads: int = 4, executor: ExecutorKind | None = None) -> int:
    """main() of a node executable: parse args, load parameters, spin until a signal, close.

    ``executor`` is the node's default (``--executor`` overrides it); None: ``threads`` = 1 is
    the single-threaded executor, more a multi-threaded one."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    parser = argparse.ArgumentParser(prog=f"rgf_{default_file}", description=description)
    add_common_arguments(parser, default_file)
    parser.add_argument("--sched-fifo", type=int, default=0, metavar="PRIO",
                        help="run the process under SCHED_FIFO with this priority (1-99; 0 = normal "
                             "scheduling). For latency-critical nodes on a loaded machine; needs root "
                             "or CAP_SYS_NICE")
    parser.add_argument("--cpu-affinity", default="", metavar="CPUS",
                        help="pin the process (its middleware and executor threads) to these CPUs, e.g. 1 or "
                             "2-3,6 (Linux CPU numbers). Normal scheduling; pays off when the other heavy "
                             "processes are kept off these CPUs (isolcpus, cpusets or their own affinity)")
    default_kind = executor or (ExecutorKind.SINGLE if threads == 1 else ExecutorKind.MULTI)
    parser.add_argument("--executor", choices=[k.value for k in ExecutorKind], default=None,
                        help="rclpy executor: single (SingleThreadedExecutor), multi (MultiThreadedExecutor) or events "
                             f"(rclpy.experimental.EventsExecutor); default: the params file's 'executor', "
                             f"else {default_kind.value}")
    args, ros_args = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    name, ns = node_identity(node_cls.NODE_NAME, ros_args)   # params follow -r __node / __ns
    fqn = qualify(name, ns)
    params = params_from_args(fqn, default_file, args)
    kind = executor_choice(args.executor and ExecutorKind(args.executor), params, default_kind, f"rgf_{default_file}")
    discovery_defaults(f"rgf_{default_file}")
    print(f"rgf_{default_file}: executor {kind.value}", file=sys.stderr, flush=True)
    if args.cpu_affinity:
        set_cpu_affinity(parse_cpu_list(args.cpu_affinity, f"rgf_{default_file}"), f"rgf_{default_file}")
    if args.sched_fifo:
        set_realtime_priority(args.sched_fifo, f"rgf_{default_file}")
    ctx = rclpy.Context()
    rclpy.init(args=["rgf"] + list(ros_args), context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    install_signal_handlers(stop)
    node = None
    try:
        node = node_cls(context=ctx, params=params)
        if node.get_fully_qualified_name() != fqn:
            node.get_logger().warning(f"parameters were selected for {fqn}, but the node is "
                                      f"{node.get_fully_qualified_name()} (remap syntax not understood)")
        spin([node], ctx, stop, threads=threads, until=getattr(node, "finished", None), executor=kind)
        return interrupted_status(stop, int(getattr(node, "exit_code", lambda: 0)()))
    except NodeStartError as exc:
        print(f"rgf_{default_file}: {exc}", file=sys.stderr)
        return interrupted_status(stop, 1)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def executor_choice(cli: ExecutorKind | None, params: dict[str, Any], default: ExecutorKind,
                    who: str) -> ExecutorKind:
    """The executor of a node process: ``--executor``, else the params file's ``executor`` key
    (read by the runner before the node exists, so it is removed from ``params``), else ``default``."""
    value = params.pop("executor", None)
    if cli is not None:
        return cli
    if value is None:
        return default
    try:
        return ExecutorKind(str(value))
    except ValueError:
        raise SystemExit(f"{who}: parameter executor: {value!r} is not one of "
                         f"{', '.join(k.value for k in ExecutorKind)}") from None


DISCOVERY_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def discovery_defaults(who: str, stream=None) -> tuple[str, str]:
    """Loopback DDS discovery unless ROS_AUTOMATIC_DISCOVERY_RANGE is set; log range and domain id.

    Call before rclpy.init (rcl reads the variables there); child processes inherit them.
    Returns (range, domain id).
    """
    explicit = bool(os.environ.get(DISCOVERY_ENV))
    if not explicit:
        os.environ[DISCOVERY_ENV] = "LOCALHOST"
    rng = os.environ[DISCOVERY_ENV]
    dom = os.environ.get("ROS_DOMAIN_ID") or "0"
    how = ("set in the environment" if explicit else
           "default: this machine only; set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET to reach a dyno network")
    print(f"{who}: DDS discovery range {rng} ({how}), ROS domain id {dom}", file=stream or sys.stderr, flush=True)
    return rng, dom


def set_realtime_priority(priority: int, who: str) -> bool:
    """SCHED_FIFO for this process, set before rclpy.init so the DDS and executor threads inherit it.

    Returns False (with a message on stderr, the node still runs) when the system refuses.
    """
    if not 1 <= priority <= 99:
        raise SystemExit(f"{who}: --sched-fifo takes 1..99, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError) as exc:
        print(f"{who}: SCHED_FIFO {priority} refused ({exc}); running with normal scheduling",
              file=sys.stderr)
        return False
    return True


def parse_cpu_list(text: str, who: str) -> set[int]:
    """A Linux CPU list ("1", "0,2", "2-3,6") -> {CPU numbers}; SystemExit naming ``who`` if malformed."""
    cpus: set[int] = set()
    try:
        for part in str(text).split(","):
            lo, sep, hi = part.strip().partition("-")
            first, last = int(lo), int(hi) if sep else int(lo)
            if first < 0 or last < first:
                raise ValueError(part)
            cpus.update(range(first, last + 1))
    except ValueError:
        raise SystemExit(f"{who}: --cpu-affinity takes a CPU list such as 1 or 2-3,6, got {text!r}") from None
    return cpus


def set_cpu_affinity(cpus: set[int], who: str) -> set[int]:
    """Pin this process to ``cpus``: every thread it has (numpy's BLAS pool starts at import) and,
    called before rclpy.init, the middleware and executor threads, which inherit it.

    Returns the affinity now in force; CPUs this machine does not have (or that the process may not
    use) are a SystemExit naming them, a system without sched_setaffinity keeps running unpinned.
    """
    if not hasattr(os, "sched_setaffinity"):
        print(f"{who}: CPU affinity is not available on this system; running unpinned", file=sys.stderr)
        return set()
    allowed = os.sched_getaffinity(0)
    if not cpus <= allowed:
        raise SystemExit(f"{who}: --cpu-affinity: CPU(s) {sorted(cpus - allowed)} not available to this "
                         f"process (allowed: {sorted(allowed)})")
    for tid in _thread_ids():   # the threads already started (numpy's BLAS pool at import) and this one
        try:
            os.sched_setaffinity(tid, cpus)
        except ProcessLookupError:   # a thread that ended meanwhile
            pass
    now = os.sched_getaffinity(0)
    print(f"{who}: pinned to CPU(s) {','.join(map(str, sorted(now)))}", file=sys.stderr, flush=True)
    return now


def _thread_ids() -> list[int]:
    """Kernel ids of this process's threads (this one first); [0] = this thread where /proc is absent."""
    try:
        others = [int(t) for t in os.listdir("/proc/self/task") if int(t) != threading.get_native_id()]
    except OSError:
        others = []
    return [0] + others


class NodeStartError(RuntimeError):
    """A node cannot start (missing dependency, calibration, bag...): the message says why."""


class _CountingPublisher:
    """A publisher that counts what it published (for Graph.drain); everything else delegates."""

    def __init__(self, pub, counts: dict[str, int]):
        self._pub, self._counts = pub, counts
        counts.setdefault(pub.topic_name, 0)

    def publish(self, msg) -> None:
        self._pub.publish(msg)
        self._counts[self._pub.topic_name] += 1

    def __getattr__(self, name):
        return getattr(self._pub, name)


def _counting_callback(fn: Callable, counts: dict[str, int], topic: list[str]) -> Callable:
    """``fn`` counting each message under ``topic[0]`` (set once the subscription exists) once
    the callback has returned (handled, not only taken), with ``fn``'s arity."""
    def call(*args):
        try:
            return fn(*args)
        finally:
            if topic:
                counts[topic[0]] = counts.get(topic[0], 0) + 1
    return with_arity_of(fn, call)


class RgfNodeMixin:
    """Parameter handling shared by every node: defaults, file overrides, unknown-key warning;
    message counts per fully-qualified topic (``published_counts``, ``received_counts``) so that a
    graph can tell when everything published inside it has arrived (Graph.drain).

    Subclasses set ``NODE_NAME`` and ``DEFAULTS`` (flat dict, '.'-separated names)
    and call ``self._init_params(params)`` right after ``Node.__init__``.
    """

    NODE_NAME = ""
    DEFAULTS: dict[str, Any] = {}
    # parameters that may change at run time (name -> guard.params.ParamRule); all others read-only
    RUNTIME_PARAMS: dict[str, Any] = {}
    # parameters every node has (topic guard, use_sim_time switch); fixed at start
    COMMON_DEFAULTS: dict[str, Any] = {
        "guard.allowed_input_publishers": [""],   # node names allowed on input topics (relative: in this
                                                   # node's namespace, or absolute); [""] = the graph's
        "guard.allowed_output_publishers": [""],  # besides this node, on its outputs; [""] = none
        "guard.period_s": 1.0,                     # graph scan for foreign publishers, s (0 = off)
        "allow_sim_time_switch": False,            # rgf launch --allow-sim-time-switch: use_sim_time settable
    }

    def create_publisher(self, msg_type, topic, qos, **kw):
        """Node.create_publisher, counting the messages published."""
        counts = self.__dict__.setdefault("_published_counts", {})
        return _CountingPublisher(super().create_publisher(msg_type, topic, qos, **kw), counts)

    def create_subscription(self, msg_type, topic, callback, qos, **kw):
        """Node.create_subscription, counting the messages handled (after the callback returns)."""
        counts = self.__dict__.setdefault("_received_counts", {})
        name: list[str] = []
        sub = super().create_subscription(msg_type, topic, _counting_callback(callback, counts, name), qos, **kw)
        name.append(sub.topic_name)
        counts.setdefault(sub.topic_name, 0)
        return sub

    def published_counts(self) -> dict[str, int]:
        """Messages published per fully-qualified topic name."""
        return dict(self.__dict__.get("_published_counts", {}))

    def received_counts(self) -> dict[str, int]:
        """Messages handled by this node's subscription callbacks per fully-qualified topic name."""
        return dict(self.__dict__.get("_received_counts", {}))

    def _init_params(self, params: dict[str, Any]) -> dict[str, Any]:
        from rcl_interfaces.msg import ParameterDescriptor

        fixed = ParameterDescriptor(dynamic_typing=True, read_only=True,
                                    description="fixed at start: restart the node to change it")
        live = ParameterDescriptor(dynamic_typing=True, description="may be set at run time (validated)")
        unknown = sorted(set(params) - set(self.DEFAULTS) - set(self.COMMON_DEFAULTS))
        if unknown:
            self.get_logger().warning(f"unknown parameter(s) ignored: {', '.join(unknown)}")
        out = {k: self.declare_parameter(k, v, live if k in self.RUNTIME_PARAMS else fixed).value
               for k, v in self.DEFAULTS.items()}
        for k, v in self.COMMON_DEFAULTS.items():
            out[k] = self.declare_parameter(k, params.get(k, v), fixed).value
        self._live_params = out
        self._guard_remote_sim_time(bool(out["allow_sim_time_switch"]))
        self.add_on_set_parameters_callback(self._validate_runtime_params)
        self.add_post_set_parameters_callback(self._apply_runtime_params)
        return out

    def _guard_remote_sim_time(self, allow: bool) -> None:
        """use_sim_time (declared by rclpy) becomes read-only unless the launch allowed switching it."""
        from rcl_interfaces.msg import ParameterDescriptor, ParameterType

        if not allow:
            self.set_descriptor("use_sim_time", ParameterDescriptor(
                type=ParameterType.PARAMETER_BOOL, read_only=True,
                description="fixed at start; rgf launch --allow-sim-time-switch makes it settable"))

    def _validate_runtime_params(self, plist):
        from rcl_interfaces.msg import SetParametersResult

        for prm in plist:
            rule = self.RUNTIME_PARAMS.get(prm.name)
            if rule is None:
                continue
            why = rule.problem(prm.name, prm.value)
            if why:
                return SetParametersResult(successful=False, reason=why)
        return SetParametersResult(successful=True)

    def _apply_runtime_params(self, plist) -> None:
        for prm in plist:
            if prm.name in self.RUNTIME_PARAMS:
                self._live_params[prm.name] = prm.value
                self.get_logger().info(f"parameter {prm.name} set to {prm.value!r}")

    def guard_topics(self, outputs: Iterable[str], inputs: Iterable[str]):
        """Start the topic guard (``nodes/stream_guard.py``) on this node's output and input topics."""
        from .stream_guard import TopicGuard

        p = self._live_params
        allowed_in = [a for a in p["guard.allowed_input_publishers"] if a]
        # topics compared resolved (relative constants, remaps, a recorder's absolute names);
        # the expected node names are relative: the guard takes them in this node's namespace
        expected = {self.resolve_topic_name(t): names for t, names in EXPECTED_PUBLISHERS.items()}
        ins = {}
        for t in map(self.resolve_topic_name, inputs):
            ins[t] = allowed_in or expected.get(t, ["*"])
        outs = [self.resolve_topic_name(t) for t in outputs]
        self.topic_guard = TopicGuard(self, outs, ins, p["guard.allowed_output_publishers"],
                                      float(p["guard.period_s"]))
        return self.topic_guard

    def close(self) -> None:
        """Release resources (bags, workers) before destroy_node(); idempotent."""


def make_node_kwargs(params: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """Node() keyword arguments carrying the known parameters as overrides."""
    return {"parameter_overrides": overrides({k: v for k, v in params.items() if k in defaults})}
