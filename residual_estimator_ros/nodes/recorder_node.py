"""rgf_recorder: records project topics as raw CDR into a rosbag2-format MCAP bag.

Raw subscriptions (``raw=True``) hand over the wire bytes, which go into the bag
unchanged (no deserialization, no re-encoding), so an invalid message is
recorded exactly as it was sent. Topics: only the configured list by default
(known project types); ``discover_prefixes`` (default empty, ``["/"]`` = all)
opens the graph scan to further topics, whose type must be a valid
``pkg/msg/Name`` of an installed interface package. Names are resolved as rcl
does (relative topics and prefixes in the recorder's namespace, remaps applied)
and recorded fully qualified, as the graph uses them (/cell7/rgf/pressure in
/cell7); the recorder's namespace goes into metadata.yaml (custom_data
``rgf.namespace``) so that the player can move the bag's topics into another
namespace. The channel's offered QoS
and type hash come from the publishers discovered at the first message. The bag
is closed by ``close()`` (on shutdown, SIGINT/SIGTERM); a SIGKILL loses at most
the open chunk (see record/bag_writer.py).

Disk faults (ENOSPC, EIO, the bag directory removed) never leave the callback:
the writer closes what it can, /diagnostics turns ERROR with the reason and the
messages lost, and the node keeps running; ``on_write_error`` = retry starts a
new bag ``<bag_name>_r<k>`` every ``retry_period_s`` until the disk takes it,
``stop`` stays stopped (messages counted as lost).
"""

from __future__ import annotations

import shutil
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..guard.params import ParamRule
from ..paths import work_dir
from ..record.bag_writer import BagWriteError, BagWriter, describe_os_error
from ..record.msgdef import qos_to_v9
from ..record.retention import RetentionPolicy, apply_retention
from ..record.names import UnsafeNameError, is_importable_type, validate_output_name
from .common import (DIAGNOSTICS, TOPIC_TYPES, Diagnostics, NodeStartError, RateMeter, RgfNodeMixin,
                     make_node_kwargs, msg_class, qualify, run_single_node)

NAMESPACE_KEY = "rgf.namespace"  # metadata.yaml custom_data: the namespace the bag was recorded in


def default_bag_dir() -> Path:
    """bags/tmp below paths.work_dir(): the checkout's (gitignored), RGF_WORK_DIR's or the current directory's."""
    return work_dir() / "bags" / "tmp"


class RecorderNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_recorder"
    DEFAULTS: dict[str, Any] = {
        "output_dir": "",              # directory for bags; "" = bags/tmp of the checkout
        "bag_name": "",                # "" = rgf_<UTC date>_<time>
        "topics": list(TOPIC_TYPES),   # subscribed at start; relative names are in the node's namespace
        "discover_prefixes": [""],     # further topics picked up by the graph scan; [""] = none, ["/"] = all
                                       # (relative prefixes are expanded in the node's namespace)
        "discover_period_s": 0.5,
        "record_diagnostics": True,
        "queue_depth": 2000,           # per-topic subscription depth, messages
        "chunk_bytes": 262144,         # open-chunk size before it is written, bytes
        "chunk_interval_s": 0.5,       # ... or age, s (the most a SIGKILL can lose)
        "max_file_bytes": 0,           # split size, bytes (0 = no split)
        "max_file_duration_s": 0.0,    # split duration, s (0 = no split)
        "zstd": True,                  # zstd-compressed MCAP chunks (what ros2 bag users expect of MCAP bags)
        "retention_max_bags": 0,       # complete bags kept in output_dir, oldest deleted first (0 = unlimited)
        "retention_max_bytes": 0,      # ... and their total size at most, bytes (0 = unlimited)
        "on_write_error": "retry",     # disk fault: "retry" (new bag every retry_period_s) or "stop"
        "retry_period_s": 5.0,         # s between attempts to start a new bag after a disk fault
        "diagnostics_period_s": 1.0,
    }
    RUNTIME_PARAMS = {"on_write_error": ParamRule(str, choices=("retry", "stop")),
                      "retry_period_s": ParamRule(float, 0.1, 3600.0)}

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        if self.p["on_write_error"] not in ("retry", "stop"):
            raise NodeStartError(f"on_write_error must be 'retry' or 'stop', got {self.p['on_write_error']!r}")
        self.out_dir = Path(self.p["output_dir"]) if self.p["output_dir"] else default_bag_dir()
        self.bag_name = self.p["bag_name"] or datetime.now(timezone.utc).strftime("rgf_%Y%m%d_%H%M%S")
        try:
            validate_output_name(self.bag_name, "bag_name")
            self.retention = RetentionPolicy(int(self.p["retention_max_bags"]), int(self.p["retention_max_bytes"]))
        except (UnsafeNameError, ValueError) as exc:
            raise NodeStartError(str(exc)) from exc
        self.bag_dir = self.out_dir / self.bag_name
        if self.bag_dir.exists():
            raise NodeStartError(f"bag {self.bag_dir} exists already; choose another bag_name")
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self.writer = self._new_writer(self.bag_dir)
        except OSError as exc:
            raise NodeStartError(f"cannot create bag {self.bag_dir}: {describe_os_error(exc)}") from exc
        self.bags = [self.bag_dir]
        self._apply_retention()
        self.fault: str | None = None        # reason while the writer is stopped by a disk fault
        self.faults = 0
        self.dropped = 0                     # messages that arrived while the writer was stopped
        self._lost_closed = 0                # open-chunk losses of writers already replaced
        self._t_fault = 0.0
        self._lock = threading.Lock()
        self._subs: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self._qos: dict[str, tuple] = {}
        self.rates: dict[str, RateMeter] = {}
        self._t0 = time.monotonic()
        self.errors = 0
        known = {self.resolve_topic_name(t): type_name for t, type_name in TOPIC_TYPES.items()}
        diagnostics = self.resolve_topic_name(DIAGNOSTICS)
        self._prefixes = [qualify(p, self.get_namespace()) for p in self.p["discover_prefixes"] if p]
        for topic in map(self.resolve_topic_name, self.p["topics"]):
            if topic == diagnostics and not self.p["record_diagnostics"]:
                continue
            if topic in known:
                self._subscribe(topic, known[topic], None)
        self.create_timer(float(self.p["discover_period_s"]), self._discover)
        self.create_timer(max(0.05, float(self.p["chunk_interval_s"]) / 2), self._tick)
        self.guard_topics([], [t for t in self._subs if t != diagnostics])
        self.diag = Diagnostics(self, "recorder", self._collect, float(self.p["diagnostics_period_s"]))
        self.get_logger().info(f"recording to {self.bag_dir}")

    def _new_writer(self, bag_dir: Path) -> BagWriter:
        return BagWriter(bag_dir, chunk_bytes=int(self.p["chunk_bytes"]),
                         chunk_interval_s=float(self.p["chunk_interval_s"]),
                         max_file_bytes=int(self.p["max_file_bytes"]),
                         max_file_duration_s=float(self.p["max_file_duration_s"]), zstd=bool(self.p["zstd"]),
                         custom_data={NAMESPACE_KEY: self.get_namespace()})

    def _apply_retention(self) -> None:
        """Delete the oldest complete bags of out_dir beyond the retention limits (never the current one)."""
        res = apply_retention(self.out_dir, self.retention, keep=self.bag_dir)
        for b in res.removed:
            self.get_logger().info(f"retention: removed old bag {b.path} ({b.size_bytes / 1e6:.2f} MB)")
        for e in res.errors:
            self.get_logger().warning(f"retention: could not remove {e}")

    # -- disk faults ---------------------------------------------------------------------
    def _on_fault(self, exc: BagWriteError) -> None:
        with self._lock:
            if self.fault is not None:
                return
            self.fault = exc.reason
            self.faults += 1
            self._t_fault = time.monotonic()
        then = ("retrying every " + str(self.p["retry_period_s"]) + " s" if self.p["on_write_error"] == "retry"
                else "staying stopped (on_write_error=stop)")
        self.get_logger().error(f"bag {self.bag_dir}: write failed ({exc.reason}); recording stopped, {then}")

    def _tick(self) -> None:
        """Flush an old chunk; after a disk fault, retry a new bag when the policy says so."""
        if self.fault is None:
            try:
                self.writer.tick()
            except BagWriteError as exc:
                self._on_fault(exc)
            return
        if self.p["on_write_error"] == "retry" and time.monotonic() - self._t_fault >= float(self.p["retry_period_s"]):
            self._retry()

    def _retry(self) -> None:
        self._t_fault = time.monotonic()
        bag_dir = self.out_dir / f"{self.bag_name}_r{len(self.bags)}"
        existed = bag_dir.exists()
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            writer = self._new_writer(bag_dir)
        except OSError as exc:
            if not existed:
                shutil.rmtree(bag_dir, ignore_errors=True)   # the same name is tried again next time
            why = exc.reason if isinstance(exc, BagWriteError) else describe_os_error(exc)
            self.get_logger().warning(f"new bag {bag_dir} not possible yet: {why}",
                                      throttle_duration_sec=30.0)
            return
        with self._lock:
            old, self.writer = self.writer, writer
            self._lost_closed += old.stats.messages_lost
            old.close()
            self.bags.append(bag_dir)
            self.bag_dir = bag_dir
            self.fault = None
        self._apply_retention()   # a full disk is the usual fault: old bags make room
        self.get_logger().warning(f"recording again to {bag_dir} after a disk fault "
                                  f"({self.messages_lost()} messages lost)")

    def messages_lost(self) -> int:
        """Messages that never reached a disk because of disk faults."""
        return self.dropped + self._lost_closed + self.writer.stats.messages_lost

    # -- subscriptions ---------------------------------------------------------------------
    def _subscribe(self, topic: str, type_name: str, reliable: bool | None) -> None:
        # A reliable subscription does not match best-effort publishers: follow what is offered.
        rel = ReliabilityPolicy.BEST_EFFORT if reliable is False else ReliabilityPolicy.RELIABLE
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.p["queue_depth"]), reliability=rel,
                         durability=DurabilityPolicy.VOLATILE)
        try:
            cls = msg_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self.get_logger().warning(f"cannot record {topic} ({type_name}): {exc}")
            return
        self._types[topic] = type_name
        self.rates[topic] = RateMeter()
        self._subs[topic] = self.create_subscription(cls, topic, lambda raw, info, t=topic: self._on_raw(t, raw, info),
                                                     qos, raw=True)

    def _discover(self) -> None:
        # topics subscribed but still silent: register them once a publisher shows up, so the
        # bag lists them (with their QoS) even when they never carry a message
        for topic, sub in list(self._subs.items()):
            if sub is None or self.fault is not None:
                continue
            if not self.writer.has_topic(topic) and self.count_publishers(topic):
                self._register(topic)
        if not self._prefixes:
            return      # [""] (the default): only the configured topics
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or not any(topic.startswith(p) for p in self._prefixes) or not types:
                continue
            if not is_importable_type(types[0]):
                self._subs[topic] = None   # never again: a type name that is not an installed interface
                self.get_logger().warning(f"not recording {topic}: type {types[0]!r} is not a valid installed "
                                          f"message type")
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            self._subscribe(topic, types[0], reliable)

    # -- writing -----------------------------------------------------------------------------
    def _on_raw(self, topic: str, raw: bytes, info: dict) -> None:
        recv = int(info.get("received_timestamp") or time.time_ns())
        src = int(info.get("source_timestamp") or recv)
        if self.fault is not None:
            self.dropped += 1
            return
        try:
            if not self.writer.has_topic(topic):
                self._register(topic)
            self.writer.write(topic, raw, recv, src)
            self.rates[topic].tick()
        except BagWriteError as exc:  # the writer counts what it lost
            self._on_fault(exc)
        except RuntimeError:
            self.errors += 1  # message after close(): shutting down

    def _register(self, topic: str) -> None:
        """Add the topic to the bag with the offered QoS and type hash of its publishers."""
        with self._lock:
            if self.writer.has_topic(topic) or self.writer.closed:
                return
            pubs = self.get_publishers_info_by_topic(topic)
            qos = [qos_to_v9(p.qos_profile) for p in pubs]
            h = str(pubs[0].topic_type_hash) if pubs else ""
            self._qos[topic] = (qos, h if h.startswith("RIHS") else None)
            self.writer.add_topic(topic, self._types[topic], *self._qos[topic])

    def close(self) -> None:
        """Close the bag (summary, statistics, metadata record, metadata.yaml)."""
        if not self.writer.closed:
            try:
                self.writer.close()
            except BagWriteError as exc:
                self._on_fault(exc)
            s = self.writer.stats
            self.get_logger().info(f"bag closed: {self.bag_dir} ({s.messages} messages, "
                                   f"{s.bytes_payload / 1e6:.2f} MB, {s.files} file(s))")

    def _collect(self):
        s = self.writer.stats
        el = max(time.monotonic() - self._t0, 1e-9)
        vals: dict[str, Any] = {
            "bag": str(self.bag_dir),
            "messages_written": s.messages,
            "bytes_written": s.bytes_payload,
            "mb_per_s_mean": s.bytes_payload / el / 1e6,
            "files": s.files,
            "chunks_flushed": s.chunks_flushed,
            "topics": len([s for s in self._subs.values() if s is not None]),
            "write_errors": self.errors,
            "disk_faults": self.faults,
            "messages_lost": self.messages_lost(),
            "bags": len(self.bags),
        }
        for t, n in self.writer.topic_counts().items():
            vals[f"messages.{t}"] = n
            vals[f"rate_hz.{t}"] = self.rates[t].rate_hz() if t in self.rates else 0.0
        if self.fault is not None:
            vals["fault"] = self.fault
            how = "retrying" if self.p["on_write_error"] == "retry" else "stopped (on_write_error=stop)"
            return (Diagnostics.ERROR, f"disk fault: {self.fault}; {self.messages_lost()} messages lost; {how}",
                    vals)
        if self.faults:
            return (Diagnostics.WARN, f"recording again after {self.faults} disk fault(s); "
                                      f"{self.messages_lost()} messages lost", vals)
        return (Diagnostics.OK if not self.errors else Diagnostics.WARN), "recording", vals


def main(argv=None) -> int:
    return run_single_node(RecorderNode, "recorder", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
