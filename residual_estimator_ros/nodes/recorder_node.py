"""rgf_recorder: records project topics as raw CDR into a rosbag2-format MCAP bag.

Raw subscriptions (``raw=True``) hand over the wire bytes, which go into the bag
unchanged (no deserialization, no re-encoding), so an invalid message is
recorded exactly as it was sent. Topics: the configured list is subscribed at
start (known project types), and every further topic matching
``discover_prefixes`` is picked up by a graph scan. The channel's offered QoS
and type hash come from the publishers discovered at the first message. The bag
is closed by ``close()`` (on shutdown, SIGINT/SIGTERM); a SIGKILL loses at most
the open chunk (see record/bag_writer.py).
"""

from __future__ import annotations

import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..paths import work_dir
from ..record.bag_writer import BagWriter
from ..record.msgdef import qos_to_v9
from .common import (DIAGNOSTICS, TOPIC_TYPES, Diagnostics, NodeStartError, RateMeter, RgfNodeMixin,
                     make_node_kwargs, msg_class, run_single_node)


def default_bag_dir() -> Path:
    """bags/tmp below paths.work_dir(): the checkout's (gitignored), RGF_WORK_DIR's or the current directory's."""
    return work_dir() / "bags" / "tmp"


class RecorderNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_recorder"
    DEFAULTS: dict[str, Any] = {
        "output_dir": "",              # directory for bags; "" = bags/tmp of the checkout
        "bag_name": "",                # "" = rgf_<UTC date>_<time>
        "topics": list(TOPIC_TYPES),   # subscribed at start
        "discover_prefixes": ["/rgf/"],  # further topics picked up by the graph scan
        "discover_period_s": 0.5,
        "record_diagnostics": True,
        "queue_depth": 2000,           # per-topic subscription depth, messages
        "chunk_bytes": 262144,         # open-chunk size before it is written, bytes
        "chunk_interval_s": 0.5,       # ... or age, s (the most a SIGKILL can lose)
        "max_file_bytes": 0,           # split size, bytes (0 = no split)
        "max_file_duration_s": 0.0,    # split duration, s (0 = no split)
        "zstd": False,
        "diagnostics_period_s": 1.0,
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        out = Path(self.p["output_dir"]) if self.p["output_dir"] else default_bag_dir()
        bag_name = self.p["bag_name"] or datetime.now(timezone.utc).strftime("rgf_%Y%m%d_%H%M%S")
        self.bag_dir = out / bag_name
        if self.bag_dir.exists():
            raise NodeStartError(f"bag {self.bag_dir} exists already; choose another bag_name")
        out.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(self.bag_dir, chunk_bytes=int(self.p["chunk_bytes"]),
                                chunk_interval_s=float(self.p["chunk_interval_s"]),
                                max_file_bytes=int(self.p["max_file_bytes"]),
                                max_file_duration_s=float(self.p["max_file_duration_s"]), zstd=bool(self.p["zstd"]))
        self._lock = threading.Lock()
        self._subs: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self.rates: dict[str, RateMeter] = {}
        self._t0 = time.monotonic()
        self.errors = 0
        for topic in self.p["topics"]:
            if topic == DIAGNOSTICS and not self.p["record_diagnostics"]:
                continue
            if topic in TOPIC_TYPES:
                self._subscribe(topic, TOPIC_TYPES[topic], None)
        self.create_timer(float(self.p["discover_period_s"]), self._discover)
        self.create_timer(max(0.05, float(self.p["chunk_interval_s"]) / 2), self.writer.tick)
        self.diag = Diagnostics(self, "recorder", self._collect, float(self.p["diagnostics_period_s"]))
        self.get_logger().info(f"recording to {self.bag_dir}")

    # -- subscriptions ---------------------------------------------------------------------
    def _subscribe(self, topic: str, type_name: str, reliable: bool | None) -> None:
        # A reliable subscription does not match best-effort publishers: follow what is offered.
        rel = ReliabilityPolicy.BEST_EFFORT if reliable is False else ReliabilityPolicy.RELIABLE
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.p["queue_depth"]), reliability=rel,
                         durability=DurabilityPolicy.VOLATILE)
        try:
            cls = msg_class(type_name)
        except (ImportError, AttributeError) as exc:
            self.get_logger().warning(f"cannot record {topic} ({type_name}): {exc}")
            return
        self._types[topic] = type_name
        self.rates[topic] = RateMeter()
        self._subs[topic] = self.create_subscription(cls, topic, lambda raw, info, t=topic: self._on_raw(t, raw, info),
                                                     qos, raw=True)

    def _discover(self) -> None:
        # topics subscribed but still silent: register them once a publisher shows up, so the
        # bag lists them (with their QoS) even when they never carry a message
        for topic in list(self._subs):
            if not self.writer.has_topic(topic) and self.count_publishers(topic):
                self._register(topic)
        prefixes = list(self.p["discover_prefixes"])
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or not any(topic.startswith(p) for p in prefixes) or not types:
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
        try:
            if not self.writer.has_topic(topic):
                self._register(topic)
            self.writer.write(topic, raw, recv, src)
            self.rates[topic].tick()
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
            self.writer.add_topic(topic, self._types[topic], qos, h if h.startswith("RIHS") else None)

    def close(self) -> None:
        """Close the bag (summary, statistics, metadata record, metadata.yaml)."""
        if not self.writer.closed:
            self.writer.close()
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
            "topics": len(self._subs),
            "write_errors": self.errors,
        }
        for t, n in self.writer.topic_counts().items():
            vals[f"messages.{t}"] = n
            vals[f"rate_hz.{t}"] = self.rates[t].rate_hz() if t in self.rates else 0.0
        return (Diagnostics.OK if not self.errors else Diagnostics.WARN), "recording", vals


def main(argv=None) -> int:
    return run_single_node(RecorderNode, "recorder", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
