"""rgf_player: republishes a rosbag2 MCAP bag (ours or any with our types) as raw CDR.

Timing (``replay/timing.py``): original (rate 1), scaled (rate r), or as fast
as possible (rate 0). Before it starts, the player waits until every topic it
publishes has at least ``wait_for_subscribers`` matched subscriptions (timeout
``wait_timeout_s``), so nothing is lost to discovery; with rate 0 it publishes
on reliable, deep queues. ``loop`` / ``max_loops`` and include/exclude topic
filters. Playback runs on its own thread, never in an executor callback.

Import mode: ``bag`` may instead name a test-cell file (MDF4, or ``angle.csv,cycle.csv``)
with ``channel_map`` set; it is converted (``rgf import``, exchange/) into a temporary bag
that is played and removed when the node closes.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..replay.bag_reader import BagReader
from ..replay.timing import ReplayConfig, filtered_counts, schedule
from .common import (Diagnostics, NodeStartError, RateMeter, RgfNodeMixin, make_node_kwargs, msg_class,
                     run_single_node)


class PlayerNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_player"
    DEFAULTS: dict[str, Any] = {
        "bag": "",                       # bag directory or .mcap file; or MDF4 / "a.csv,c.csv" with channel_map
        "channel_map": "",               # import mode: channel map (path or name in config/exchange/)
        "rate": 1.0,                     # 1 = original timing, 2 = twice as fast, 0 = as fast as possible
        "loop": False,
        "max_loops": 0,                  # passes when looping, 0 = forever
        "topics": [""],                  # include filter (glob patterns); [""] or [] = all
        "exclude_topics": ["/diagnostics", "/rosout"],  # never replay other nodes' diagnostics by default
        "wait_for_subscribers": 1,       # matched subscriptions per topic before starting
        "wait_timeout_s": 10.0,          # ... at most this long, s
        "queue_depth": 5000,             # publisher depth, messages (deep for rate 0)
        "start_delay_s": 0.0,            # extra delay after subscribers matched, s
        "exit_when_done": False,         # standalone: end the process after the last message
        "diagnostics_period_s": 1.0,
    }

    def __init__(self, context=None, params: dict[str, Any] | None = None, name: str | None = None):
        params = params or {}
        super().__init__(name or self.NODE_NAME, context=context, **make_node_kwargs(params, self.DEFAULTS))
        self.p = self._init_params(params)
        bag = str(self.p["bag"])
        self._import_dir = None
        if bag and self.p["channel_map"]:
            bag = self._import(bag, str(self.p["channel_map"]))
        if not bag or not Path(bag).exists():
            raise NodeStartError(f"bag {bag!r} not found (parameter 'bag')")
        self.reader = BagReader(bag)
        topics = [t for t in self.p["topics"] if t]
        self.cfg = ReplayConfig(rate=float(self.p["rate"]), loop=bool(self.p["loop"]),
                                max_loops=int(self.p["max_loops"]), topics=topics,
                                exclude_topics=[t for t in self.p["exclude_topics"] if t])
        self.counts = filtered_counts(self.reader, self.cfg)
        if not self.counts:
            raise NodeStartError(f"bag {bag} has no messages on the selected topics")
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.p["queue_depth"]),
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        infos = self.reader.topics()
        self.pubs = {}
        for t in self.counts:
            try:
                self.pubs[t] = self.create_publisher(msg_class(infos[t].type_name), t, qos)
            except (ImportError, AttributeError, ValueError) as exc:
                raise NodeStartError(f"cannot publish {t}: type {infos[t].type_name!r} not installed ({exc})")
        self.published = 0
        self.rate_meter = RateMeter()
        self.state = "waiting for subscribers"
        self.late_s_max = 0.0
        self._stop = threading.Event()
        self.done = threading.Event()
        self.diag = Diagnostics(self, "player", self._collect, float(self.p["diagnostics_period_s"]))
        self._thread = threading.Thread(target=self._play, name="rgf_player", daemon=True)
        self._thread.start()

    def _import(self, files: str, channel_map: str) -> str:
        """Import mode: convert the test-cell file(s) into a temporary bag; returns its path."""
        import tempfile

        from ..exchange.errors import ExchangeError
        from .exchange_cli import read_files, record_to_bag

        try:
            rec = read_files([f for f in files.split(",") if f], channel_map)
            self._import_dir = tempfile.TemporaryDirectory(prefix="rgf_player_import_")
            bag = record_to_bag(rec, Path(self._import_dir.name) / "import", "testcell")
        except ExchangeError as exc:
            raise NodeStartError(f"import of {files} failed: {exc}")
        self.get_logger().info(f"imported {len(rec.averages)} cycles x {rec.n_cylinders} cylinders from {files}")
        return str(bag)

    def finished(self) -> bool:
        """For the standalone executable: stop spinning when done and exit_when_done is set."""
        return bool(self.p["exit_when_done"]) and self.done.is_set()

    def _play(self) -> None:
        try:
            need = int(self.p["wait_for_subscribers"])
            t_end = time.monotonic() + float(self.p["wait_timeout_s"])
            while need > 0 and not self._stop.is_set():
                if all(p.get_subscription_count() >= need for p in self.pubs.values()):
                    break
                if time.monotonic() > t_end:
                    missing = [t for t, p in self.pubs.items() if p.get_subscription_count() < need]
                    self.get_logger().warning(f"starting without subscribers on {missing}")
                    break
                self._stop.wait(0.02)
            if self.p["start_delay_s"]:
                self._stop.wait(float(self.p["start_delay_s"]))
            self.state = "playing"
            for s in schedule(self.reader, self.cfg):
                if self._stop.is_set():
                    break
                if s.due_s is not None:
                    wait = s.due_s - time.monotonic()
                    if wait > 0 and self._stop.wait(wait):
                        break
                    self.late_s_max = max(self.late_s_max, -wait)
                self.pubs[s.msg.topic].publish(s.msg.data)  # raw CDR, unchanged
                self.published += 1
                self.rate_meter.tick()
            self.state = "stopped" if self._stop.is_set() else "done"
        except Exception as exc:  # keep the node alive and say why playback ended
            self.state = f"failed: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"playback failed: {exc}")
        finally:
            self.done.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self._import_dir is not None:
            self._import_dir.cleanup()
            self._import_dir = None

    def _collect(self):
        vals = {"bag": str(self.reader.path), "state": self.state, "published": self.published,
                "rate_hz": self.rate_meter.rate_hz(), "replay_rate": self.cfg.rate,
                "late_max_ms": self.late_s_max * 1e3,
                **{f"bag_messages.{t}": n for t, n in self.counts.items()}}
        level = Diagnostics.ERROR if self.state.startswith("failed") else Diagnostics.OK
        return level, self.state, vals


def main(argv=None) -> int:
    return run_single_node(PlayerNode, "player", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
