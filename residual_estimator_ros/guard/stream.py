"""Consumer-side check of one guarded stream (``RealTimeRgf``): publisher identity and sequence.

Every guarded message carries ``publisher_id`` = ``<node name>/<random token per node
start>`` and ``sequence`` = 1, 2, 3 ... A consumer accepts a message only when

- the node name in the id is one it allows (default: ``rgf_rtmodel``);
- it belongs to the stream it follows: the first allowed id it sees; another id is
  taken over only after the followed one has been silent for ``switch_after_s``
  (a restarted publisher), so two interleaved streams are never mixed;
- its sequence is higher than the last accepted one (a repeat or an older number
  is a replayed or duplicated message); a jump forward is accepted and counted as
  a gap, unless it is more than ``max_jump`` while the stream is alive (a copied id
  with a made-up number must not lock the genuine stream out).

This is no cryptography (the PyPI ROS build has no SROS2): a rogue that copies the
id and stays ahead in sequence is caught by the graph check of the rclpy part
(``nodes/stream_guard.py``), which compares the publishers on the topic with the
allowed node names.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass, field
from enum import Enum


class Verdict(Enum):
    """What the guard decided about one message."""

    ACCEPT = "accept"
    FOREIGN = "foreign"              # node name not allowed, or another stream while the followed one lives
    REPLAYED = "replayed"            # sequence not above the last accepted one
    UNSTAMPED = "unstamped"          # no publisher id or sequence 0


def make_publisher_id(node_name: str) -> str:
    """'<node name>/<16 hex digits>': unique per node start."""
    return f"{node_name}/{secrets.token_hex(8)}"


def parse_publisher_id(pid: str) -> tuple[str, str]:
    """'<node>/<token>' -> (node, token); ('', '') when malformed."""
    node, sep, token = pid.rpartition("/")
    if not sep or not node or not token:
        return "", ""
    return node, token


@dataclass
class StreamGuard:
    """Follows one publisher's stream; see the module docstring for the rules."""

    allowed_nodes: frozenset[str] = frozenset({"rgf_rtmodel"})
    switch_after_s: float = 2.0
    max_jump: int = 1000                             # largest sequence jump of a live stream (25 Hz: 40 s)
    current_id: str = ""
    last_sequence: int = 0
    last_accept_s: float = float("-inf")
    gaps: int = 0                                   # sequence numbers skipped in the followed stream
    rejected: dict[str, int] = field(default_factory=dict)   # verdict value -> count
    last_rejected: str = ""                          # "<verdict>: <publisher id> seq <n>"

    def check(self, publisher_id: str, sequence: int, now_s: float) -> Verdict:
        """Decide about one message received at ``now_s`` (monotonic, s)."""
        v = self._verdict(publisher_id, int(sequence), now_s)
        if v is Verdict.ACCEPT:
            if publisher_id != self.current_id:
                self.current_id, self.last_sequence = publisher_id, 0
            if self.last_sequence and sequence > self.last_sequence + 1:
                self.gaps += sequence - self.last_sequence - 1
            self.last_sequence = int(sequence)
            self.last_accept_s = now_s
        else:
            self.rejected[v.value] = self.rejected.get(v.value, 0) + 1
            self.last_rejected = f"{v.value}: {publisher_id or '?'} seq {sequence}"
        return v

    def _verdict(self, pid: str, seq: int, now_s: float) -> Verdict:
        node, _token = parse_publisher_id(pid)
        if not node or seq <= 0:
            return Verdict.UNSTAMPED
        if node not in self.allowed_nodes:
            return Verdict.FOREIGN
        if pid != self.current_id:
            alive = self.current_id and now_s - self.last_accept_s < self.switch_after_s
            return Verdict.FOREIGN if alive else Verdict.ACCEPT
        if seq <= self.last_sequence:
            return Verdict.REPLAYED
        alive = now_s - self.last_accept_s < self.switch_after_s
        return Verdict.FOREIGN if alive and seq > self.last_sequence + self.max_jump else Verdict.ACCEPT

    def rejected_total(self) -> int:
        return sum(self.rejected.values())
