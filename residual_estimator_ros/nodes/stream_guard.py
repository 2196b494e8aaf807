"""Thin rclpy part of the topic guard (``guard/``): foreign publishers in the graph, guarded consumers.

``TopicGuard`` (one per node, made by ``RgfNodeMixin.guard_topics``): every
``guard.period_s`` it lists the publishers on the node's output topics (allowed:
the node itself plus ``guard.allowed_output_publishers``) and input topics
(allowed: ``guard.allowed_input_publishers``, default the graph's expected
publishers of that topic); a foreign one makes the node's /diagnostics ERROR
with the topic and the publisher's node name.

``GuardedRealtimeSubscription`` is the consumer-side helper for control nodes:
it subscribes ``/rgf/realtime`` and calls back only with messages of the
followed rtmodel stream (``guard.stream.StreamGuard``: publisher id, sequence),
and only while no foreign publisher is in the graph on the topic (checked at
every message, and for ``quarantine_s`` after it left, so its queued messages
are dropped too: a control loop then gets nothing rather than a mixed stream);
everything else is counted by reason.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Iterable

from ..guard.publishers import PublisherRef, foreign_publishers
from ..guard.stream import StreamGuard, Verdict
from .common import REALTIME, data_qos


UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"   # the graph knows the endpoint but not yet its node's name


def _refs(node, topic: str) -> list[PublisherRef]:
    return [PublisherRef(i.node_name, i.node_namespace) for i in node.get_publishers_info_by_topic(topic)]


class TopicGuard:
    """Foreign publishers on a node's own output and input topics, for its diagnostics."""

    def __init__(self, node, outputs: Iterable[str], inputs: dict[str, list[str]],
                 allowed_outputs: Iterable[str] = (), period_s: float = 1.0, unknown_grace_s: float = 5.0):
        self.node = node
        self.outputs = list(outputs)
        self.inputs = dict(inputs)
        self.namespace = node.get_namespace()   # relative allowed names are nodes in it
        self.allowed_outputs = [node.get_fully_qualified_name(), *[a for a in allowed_outputs if a]]
        self.foreign: dict[str, list[str]] = {}      # topic -> foreign publisher fqns (current)
        self.seen_total = 0                           # foreign (topic, publisher) pairs ever seen
        self._seen: set[tuple[str, str]] = set()
        # a publisher whose node name discovery has not delivered yet is foreign only when it stays
        # unnamed this long (under load the name arrives seconds after the endpoint)
        self.unknown_grace_s = unknown_grace_s
        self._unknown_since: dict[str, float] = {}
        self.timer = node.create_timer(period_s, self.check) if period_s > 0 else None

    def check(self) -> dict[str, list[str]]:
        """Scan the graph now; returns topic -> foreign publishers."""
        found: dict[str, list[str]] = {}
        for topic, allowed in [(t, self.allowed_outputs) for t in self.outputs] + list(self.inputs.items()):
            bad = foreign_publishers(self._named(topic), allowed, self.namespace)
            if bad:
                found[topic] = sorted(set(found.get(topic, [])) | set(bad))
        for topic, names in found.items():
            for n in names:
                if (topic, n) not in self._seen:
                    self._seen.add((topic, n))
                    self.seen_total += 1
                    self.node.get_logger().error(f"foreign publisher {n} on {topic} "
                                                 f"(not in the graph's allowed publishers)")
        self.foreign = found
        return found

    def _named(self, topic: str) -> list[PublisherRef]:
        """Publishers on the topic; unnamed ones only after unknown_grace_s."""
        refs = _refs(self.node, topic)
        if not any(r.node_name == UNKNOWN_NODE for r in refs):
            self._unknown_since.pop(topic, None)
            return refs
        t0 = self._unknown_since.setdefault(topic, time.monotonic())
        if time.monotonic() - t0 >= self.unknown_grace_s:
            return refs
        return [r for r in refs if r.node_name != UNKNOWN_NODE]

    def merge(self, level: int, message: str, values: dict[str, Any]) -> tuple[int, str, dict[str, Any]]:
        """Diagnostics with the guard's findings: ERROR naming topic and node while one is present."""
        values = dict(values)
        values["foreign_publishers_seen"] = self.seen_total
        if not self.foreign:
            return level, message, values
        for topic, names in self.foreign.items():
            values[f"foreign_publisher.{topic}"] = ",".join(names)
        text = "; ".join(f"{t}: {', '.join(n)}" for t, n in self.foreign.items())
        return 2, f"foreign publisher(s) {text}" + (f" | {message}" if message else ""), values


class GuardedRealtimeSubscription:
    """Subscribe /rgf/realtime and deliver only the genuine rtmodel stream to ``callback(msg)``."""

    def __init__(self, node, callback: Callable[[Any], None], allowed_nodes: Iterable[str] = ("rgf_rtmodel",),
                 depth: int = 10, switch_after_s: float = 2.0, quarantine_s: float = 2.0):
        from residual_estimator_msgs.msg import RealTimeRgf

        self.node = node
        self.callback = callback
        self.allowed = frozenset(allowed_nodes)
        self.guard = StreamGuard(allowed_nodes=self.allowed, switch_after_s=switch_after_s)
        self.accepted = 0
        self.foreign_in_graph: list[str] = []
        self.rejected_graph = 0          # messages dropped while a foreign publisher was on the topic
        self.quarantine_s = quarantine_s  # ... and this long after it left (its queued messages)
        self._foreign_until = float("-inf")
        self.sub = node.create_subscription(RealTimeRgf, REALTIME, self._on_msg, data_qos(depth))

    def check_graph(self) -> list[str]:
        """Foreign publishers on rgf/realtime (in this node's namespace) now (their messages can carry a copied id)."""
        self.foreign_in_graph = foreign_publishers(_refs(self.node, REALTIME), self.allowed,
                                                   self.node.get_namespace())
        return self.foreign_in_graph

    def _on_msg(self, msg) -> None:
        now = time.monotonic()
        if self.check_graph():
            self._foreign_until = now + self.quarantine_s
        if now < self._foreign_until:
            # someone else publishes here and may copy the id: nothing is trusted (and the followed
            # stream's state is not touched, so a copied id with a high sequence cannot lock it out)
            self.rejected_graph += 1
            return
        if self.guard.check(str(msg.publisher_id), int(msg.sequence), now) is not Verdict.ACCEPT:
            return
        self.accepted += 1
        self.callback(msg)

    def counts(self) -> dict[str, int]:
        """accepted, rejected per verdict, dropped because of a foreign publisher in the graph, gaps."""
        return {"accepted": self.accepted, **{f"rejected.{k}": n for k, n in self.guard.rejected.items()},
                "rejected.foreign_in_graph": self.rejected_graph, "gaps": self.guard.gaps}
