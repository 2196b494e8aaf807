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

Namespaces: a bag topic that lies inside the namespace the bag was recorded in
(``bag_namespace``; by default the recorder's, from metadata.yaml custom_data
``rgf.namespace``, else "/") is published under its name relative to it, i.e. in
the player's namespace: /cell1/rgf/pressure of a bag recorded in /cell1 goes to
/cell2/rgf/pressure from a player in /cell2, and the shipped bags' /rgf/pressure
(recorded in "/") to /rgf/pressure in "/" as always, or to /cell7/rgf/pressure
from a player in /cell7. Topics outside that namespace keep their absolute name.

Checks (``replay/checks.py``, ``replay/bag_reader.py``): every topic's type must be
an installed interface whose hash and schema match the bag's, and the first
message of each topic must decode; otherwise the player does not start (one-line
error naming topic and type, exit 1). A truncated or damaged file is played up to
its last intact chunk, with a warning and the count. Messages that do not decode
are skipped and counted. After the last message the player waits (at most
``ack_timeout_s``) until every reliable subscriber has acknowledged everything
and names the topics that were not acknowledged. Exit code of ``rgf_player``:
0 = everything played and acknowledged, 3 = played with losses (truncated or
damaged bag, undecodable messages, not acknowledged), 1 = could not start or
playback failed.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..replay.bag_reader import BagError, BagReader, bag_custom_data
from ..replay.checks import check_topics
from ..replay.timing import ReplayConfig, filtered_counts, schedule
from .common import (Diagnostics, NodeStartError, RateMeter, RgfNodeMixin, make_node_kwargs, msg_class,
                     normalize_namespace, relative_to, run_single_node)
from .recorder_node import NAMESPACE_KEY


class PlayerNode(RgfNodeMixin, Node):
    NODE_NAME = "rgf_player"
    DEFAULTS: dict[str, Any] = {
        "bag": "",                       # bag directory or .mcap file; or MDF4 / "a.csv,c.csv" with channel_map
        "channel_map": "",               # import mode: channel map (path or name in config/exchange/)
        "rate": 1.0,                     # 1 = original timing, 2 = twice as fast, 0 = as fast as possible
        "loop": False,
        "max_loops": 0,                  # passes when looping, 0 = forever
        "topics": [""],                  # include filter (glob patterns); [""] or [] = all
        "exclude_topics": ["*/diagnostics", "/rosout"],  # never replay other nodes' diagnostics by default
        "bag_namespace": "",             # namespace the bag was recorded in; "" = the bag's own (else "/")
        "wait_for_subscribers": 1,       # matched subscriptions per topic before starting
        "wait_timeout_s": 10.0,          # ... at most this long, s
        "queue_depth": 5000,             # publisher depth, messages (deep for rate 0)
        "start_delay_s": 0.0,            # extra delay after subscribers matched, s
        "exit_when_done": False,         # standalone: end the process after the last message
        "ack_timeout_s": 10.0,           # wait at most this long for reliable subscribers' acks at the end, s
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
        topics = [t for t in self.p["topics"] if t]
        try:
            self.cfg = ReplayConfig(rate=float(self.p["rate"]), loop=bool(self.p["loop"]),
                                    max_loops=int(self.p["max_loops"]), topics=topics,
                                    exclude_topics=[t for t in self.p["exclude_topics"] if t])
            self.reader = BagReader(bag)
            self.counts = filtered_counts(self.reader, self.cfg)   # one pass: finds damaged files
        except (BagError, OSError, ValueError) as exc:
            raise NodeStartError(f"cannot read bag {bag}: {exc}") from None
        except Exception as exc:  # anything a malformed file makes the MCAP library raise
            raise NodeStartError(f"cannot read bag {bag}: {type(exc).__name__}: {exc}") from None
        if not self.counts:
            damage = "; ".join(f"{f.name}: {why}" for f, why in self.reader.damaged.items())
            raise NodeStartError(f"bag {bag} has no readable messages on the selected topics"
                                 + (f" ({damage})" if damage else ""))
        infos = self.reader.topics()
        problems = check_topics({t: infos[t] for t in self.counts})
        if problems:
            raise NodeStartError("type check failed: " + "; ".join(str(p) for p in problems))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.p["queue_depth"]),
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        try:
            self.bag_namespace = normalize_namespace(str(self.p["bag_namespace"])
                                                     or bag_custom_data(bag).get(NAMESPACE_KEY, "/"))
        except (BagError, ValueError) as exc:
            raise NodeStartError(f"bag {bag}: {exc}") from exc
        self.classes = {t: msg_class(infos[t].type_name) for t in self.counts}
        self._check_first_messages(infos)
        for f, why in self.reader.damaged.items():
            self.get_logger().warning(f"{f.name}: damaged or truncated, played up to its last intact chunk "
                                      f"({why}); {sum(self.counts.values())} messages readable")
        # a bag topic inside the bag's namespace is published relative to it (into ours)
        self.pubs = {t: self.create_publisher(cls, relative_to(t, self.bag_namespace) or t, qos)
                     for t, cls in self.classes.items()}
        self.names: dict[str, str] = {t: p.topic_name for t, p in self.pubs.items()}  # bag topic -> published as
        self.malformed = 0          # messages that did not decode: skipped
        self.not_acked: list[str] = []
        self.published = 0
        self.rate_meter = RateMeter()
        self.state = "waiting for subscribers"
        self.late_s_max = 0.0
        self._stop = threading.Event()
        self.done = threading.Event()
        self.guard_topics(list(self.names.values()), [])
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

    def _check_first_messages(self, infos) -> None:
        """The first message of every topic must decode as the installed type (garbage bytes do not)."""
        from rclpy.serialization import deserialize_message

        todo = set(self.counts)
        try:
            for m in self.reader.messages(list(todo)):
                if m.topic not in todo:
                    continue
                try:
                    deserialize_message(m.data, self.classes[m.topic])
                except Exception as exc:
                    raise NodeStartError(f"type check failed: topic {m.topic} (type {infos[m.topic].type_name}): "
                                         f"its first message does not decode ({type(exc).__name__}: {exc})") from None
                todo.discard(m.topic)
                if not todo:
                    return
        except NodeStartError:
            raise
        except Exception as exc:
            raise NodeStartError(f"cannot read bag {self.reader.path}: {type(exc).__name__}: {exc}") from None

    def _decodes(self, topic: str, data: bytes) -> bool:
        from rclpy.serialization import deserialize_message

        try:
            deserialize_message(data, self.classes[topic])
            return True
        except Exception:
            return False

    def lost(self) -> int:
        """Reasons for a non-zero exit: damaged files + undecodable messages + unacknowledged topics."""
        return len(self.reader.damaged) + self.malformed + len(self.not_acked)

    def exit_code(self) -> int:
        """0 = all played and acknowledged, 3 = played with losses, 1 = playback failed."""
        if self.state.startswith("failed"):
            return 1
        return 3 if self.lost() else 0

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
                if not self._decodes(s.msg.topic, s.msg.data):
                    self.malformed += 1
                    self.get_logger().warning(f"{s.msg.topic}: message {s.msg.sequence} does not decode; skipped",
                                              throttle_duration_sec=2.0)
                    continue
                self.pubs[s.msg.topic].publish(s.msg.data)  # raw CDR, unchanged
                self.published += 1
                self.rate_meter.tick()
            if not self._stop.is_set():
                self._wait_acked()
            self.state = "stopped" if self._stop.is_set() else self._done_state()
        except Exception as exc:  # keep the node alive and say why playback ended
            self.state = f"failed: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"playback failed: {exc}")
        finally:
            self.done.set()

    def _wait_acked(self) -> None:
        """Block until every reliable subscriber acknowledged everything (at most ack_timeout_s)."""
        from rclpy.duration import Duration

        self.state = "waiting for acknowledgements"
        t_end = time.monotonic() + float(self.p["ack_timeout_s"])
        for topic, pub in self.pubs.items():
            left = max(0.0, t_end - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.not_acked.append(topic)
        if self.not_acked:
            self.get_logger().error(f"not acknowledged by every reliable subscriber within "
                                    f"{self.p['ack_timeout_s']} s: {', '.join(self.not_acked)}")

    def _done_state(self) -> str:
        parts = []
        if self.reader.damaged:
            parts.append(f"{len(self.reader.damaged)} damaged/truncated file(s) played up to the last intact chunk")
        if self.malformed:
            parts.append(f"{self.malformed} undecodable message(s) skipped")
        if self.not_acked:
            parts.append(f"not acknowledged on {', '.join(self.not_acked)}")
        return "done" + (": " + "; ".join(parts) if parts else "")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self._import_dir is not None:
            self._import_dir.cleanup()
            self._import_dir = None

    def _collect(self):
        vals = {"bag": str(self.reader.path), "state": self.state, "published": self.published,
                "bag_namespace": self.bag_namespace,
                **{f"topic.{t}": n for t, n in self.names.items() if t != n},
                "rate_hz": self.rate_meter.rate_hz(), "replay_rate": self.cfg.rate,
                "late_max_ms": self.late_s_max * 1e3, "malformed": self.malformed,
                "damaged_files": len(self.reader.damaged), "not_acked": ",".join(self.not_acked),
                **{f"bag_messages.{t}": n for t, n in self.counts.items()}}
        level = (Diagnostics.ERROR if self.state.startswith("failed") or self.not_acked
                 else Diagnostics.WARN if self.lost() else Diagnostics.OK)
        return level, self.state, vals


def main(argv=None) -> int:
    return run_single_node(PlayerNode, "player", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
