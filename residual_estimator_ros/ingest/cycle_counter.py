"""Cycle-counter tracking of one message stream: jumps, restarts, wraps and wild messages.

Every node that orders its input by engine cycle number (window, rtmodel, estimator)
runs one ``CycleCounterTracker`` per input stream. The tracker keeps a *reference*:
the newest cycle number accepted on that stream. A message whose cycle lies within
``[reference - max_back_cycles, reference + max_forward_cycles]`` is in sequence
(the caller then tells next / gap / late / duplicate apart). Anything else is a
*discontinuity* and is quarantined, never adopted at once: a single wild message
(a bit flip, 2^64-1, a stray publisher) must not move the reference. The candidate
becomes the new reference only when ``confirm_cycles`` later cycle numbers continue
from it (``candidate < c <= candidate + max_forward_cycles``); the quarantined
messages are then handed back to the caller in arrival order, so a genuine restart
loses nothing. A candidate that the stream does not follow is discarded once
``discard_after`` in-sequence messages have arrived; its messages are counted as
``cycle_outlier``.

Reasons (stable strings, counted by the callers on /diagnostics):

``cycle_counter_reset``  the counter was confirmed to have moved backwards (test-cell
                         restart, wrap-around of the counter)
``cycle_jump``           the counter was confirmed to have jumped forwards beyond
                         ``max_forward_cycles``
``cycle_outlier``        a quarantined message whose cycle number the stream never
                         confirmed (discarded, never used)
``out_of_order``         the same, when the discarded message was at most
                         ``late_horizon_cycles`` behind the reference: a late message

The tracker is pure (no ROS); the items it quarantines are opaque to it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any


class CycleVerdict(enum.Enum):
    """What the tracker made of one message."""

    IN_SEQUENCE = "in_sequence"      # within the tolerances of the reference: process it
    QUARANTINED = "quarantined"      # discontinuity, held until confirmed or discarded
    ADOPTED = "adopted"              # this message confirmed a new reference: replay ``released``


RESET = "cycle_counter_reset"
JUMP = "cycle_jump"
OUTLIER = "cycle_outlier"
LATE = "out_of_order"


@dataclass
class CycleCounterConfig:
    """Tolerances of one stream, in engine cycles (dimensionless)."""

    max_forward_cycles: int = 8      # larger forward steps need confirmation
    max_back_cycles: int = 8         # older messages by more than this are a discontinuity
    confirm_cycles: int = 1          # later cycle numbers that must continue from a candidate
    discard_after: int = 3           # in-sequence messages after which a candidate is discarded
    max_quarantined: int = 64        # messages held per candidate (bounded; older ones counted)
    late_horizon_cycles: int = 128   # a discarded message at most this far behind was just late

    def __post_init__(self) -> None:
        if min(self.max_forward_cycles, self.confirm_cycles, self.discard_after, self.max_quarantined) < 1:
            raise ValueError("max_forward_cycles, confirm_cycles, discard_after, max_quarantined must be >= 1")
        if self.max_back_cycles < 0:
            raise ValueError("max_back_cycles must be >= 0")


@dataclass
class TrackResult:
    """Verdict for one message; on ADOPTED the held messages (this one last) and the reason."""

    verdict: CycleVerdict
    reason: str = ""                  # RESET or JUMP on ADOPTED
    detail: str = ""
    released: list[Any] = field(default_factory=list)
    discarded: list[Any] = field(default_factory=list)   # outliers dropped by this call (count them)
    discarded_reason: str = ""        # OUTLIER or LATE for ``discarded``
    gap_cycles: int = 0               # IN_SEQUENCE: cycles skipped ahead of the reference (lost cycles)
    first_cycle: int | None = None    # ADOPTED: the first cycle number of the new reference


@dataclass
class _Candidate:
    first: int                       # cycle number of the first quarantined message
    newest: int
    later: set[int] = field(default_factory=set)
    items: list[Any] = field(default_factory=list)
    dropped: int = 0                 # held messages beyond max_quarantined


class CycleCounterTracker:
    """The reference cycle number of one stream and its quarantine (see module docstring)."""

    def __init__(self, cfg: CycleCounterConfig | None = None, name: str = "stream"):
        self.cfg = cfg or CycleCounterConfig()
        self.name = name
        self.reference: int | None = None
        self._cand: _Candidate | None = None
        self._since_cand = 0
        self.resets = 0
        self.jumps = 0
        self.outliers = 0

    @property
    def quarantined(self) -> int:
        """Messages currently held."""
        return len(self._cand.items) if self._cand else 0

    def _near(self, ref: int, cycle: int) -> bool:
        return ref - self.cfg.max_back_cycles <= cycle <= ref + self.cfg.max_forward_cycles

    def observe(self, cycle: int, item: Any = None) -> TrackResult:
        """Classify one message of this stream by its cycle number (see CycleVerdict)."""
        cycle = int(cycle)
        if self.reference is None:
            self.reference = cycle
            return TrackResult(CycleVerdict.IN_SEQUENCE)
        if self._near(self.reference, cycle):
            return self._in_sequence(cycle)
        return self._discontinuity(cycle, item)

    def _in_sequence(self, cycle: int) -> TrackResult:
        gap = max(0, cycle - self.reference - 1)
        self.reference = max(self.reference, cycle)
        res = TrackResult(CycleVerdict.IN_SEQUENCE, gap_cycles=gap)
        if self._cand is not None:
            self._since_cand += 1
            if self._since_cand >= self.cfg.discard_after:
                res.discarded_reason = self._discard_reason()
                res.discarded = self._discard()
        return res

    def _discontinuity(self, cycle: int, item: Any) -> TrackResult:
        c = self._cand
        if c is not None and c.first - self.cfg.max_back_cycles <= cycle <= c.newest + self.cfg.max_forward_cycles:
            if len(c.items) < self.cfg.max_quarantined:
                c.items.append(item)
            else:
                c.dropped += 1
            if cycle > c.first:
                c.later.add(cycle)
            c.newest = max(c.newest, cycle)
            if len(c.later) >= self.cfg.confirm_cycles:
                return self._adopt()
            return TrackResult(CycleVerdict.QUARANTINED, detail=self._detail(cycle))
        why = self._discard_reason()
        discarded = self._discard() if c is not None else []
        self._cand = _Candidate(cycle, cycle, items=[item])
        self._since_cand = 0
        return TrackResult(CycleVerdict.QUARANTINED, detail=self._detail(cycle), discarded=discarded,
                           discarded_reason=why)

    def _discard_reason(self) -> str:
        c = self._cand
        if c is not None and self.reference - self.cfg.late_horizon_cycles <= c.newest < self.reference:
            return LATE
        return OUTLIER

    def _detail(self, cycle: int) -> str:
        return f"{self.name}: cycle {cycle} after {self.reference}: held until confirmed"

    def _adopt(self) -> TrackResult:
        c = self._cand
        old = self.reference
        backwards = c.first < old
        reason = RESET if backwards else JUMP
        if backwards:
            self.resets += 1
        else:
            self.jumps += 1
        self.reference = c.newest
        self._cand = None
        detail = (f"{self.name}: cycle counter {'fell' if backwards else 'jumped'} from {old} to {c.first} "
                  f"(confirmed by cycle {min(c.later)})")
        if c.dropped:
            detail += f"; {c.dropped} held message(s) beyond the quarantine bound dropped"
        return TrackResult(CycleVerdict.ADOPTED, reason, detail, released=list(c.items), first_cycle=c.first)

    def _discard(self) -> list[Any]:
        c = self._cand
        self._cand = None
        if c is None:
            return []
        self.outliers += len(c.items) + c.dropped
        return list(c.items) + [None] * c.dropped

    def flush(self) -> tuple[list[Any], str]:
        """End of stream: the still-quarantined messages (never confirmed) and their reason."""
        why = self._discard_reason()
        return self._discard(), why
