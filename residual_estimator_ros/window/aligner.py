"""Alignment of pressure traces and cycle averages by cycle number and cylinder.

Messages of one engine cycle (N cylinder traces plus one averages message) may
arrive in any order and interleaved with the next cycle's. The aligner holds
open cycles until each is complete, then releases complete cycles in strictly
increasing cycle order. It gives up on an incomplete cycle once both streams
(traces and averages) have moved ``max_pending_cycles`` cycles beyond it, or
either stream alone by ``max_lead_cycles`` (the other one died): a lost message
must not stall the pipeline, and a burst on one topic that overtakes the other
(large traces travel slower than small averages) must not drop cycles. It
counts every problem by reason:

``duplicate``               a (cycle, cylinder) trace or a cycle's averages seen twice
``out_of_order``            a message for a cycle older than the last released one
``gap``                     whole cycles never seen (counted once per gap)
``incomplete_cycle``        some cylinder traces never arrived
``averages_not_received``   the cycle's averages never arrived
``averages_stale``          averages arriving after their cycle was given up / released
``cycle_has_rejected_input`` a trace or averages of the cycle failed the ingest checks
``dropped_with_rejected_cycle`` a good message of such a cycle arriving after it was dropped
``speed_mismatch``          a trace's engine speed differs from the cycle's averages by more than
                            ``speed_match_tol_rpm`` (cycle dropped)
``cycle_counter_reset``, ``cycle_jump``, ``cycle_outlier``
                            counter discontinuities of either stream, told apart and
                            quarantined by ``ingest.cycle_counter`` (one tracker per stream):
                            a confirmed restart / wrap, a confirmed jump forward, and a single
                            wild cycle number that was never confirmed (dropped)

Besides the reason counts, ``lost_messages`` counts the messages that never
arrived (the missing traces / averages of given-up cycles and ``n_cylinders + 1``
per cycle of a gap).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from ..ingest.cycle_counter import OUTLIER, RESET, CycleCounterConfig, CycleCounterTracker, CycleVerdict
from ..ingest.records import Averages, PressureCycle, RejectCounter


@dataclass
class AlignedCycle:
    """One complete engine cycle: a trace for every cylinder and the averages."""

    cycle: int
    pressures: dict[int, PressureCycle]
    averages: Averages


@dataclass
class _Slot:
    pressures: dict[int, PressureCycle] = field(default_factory=dict)
    averages: Averages | None = None
    rejected: list[str] = field(default_factory=list)


class CycleAligner:
    """Collects messages per cycle and releases complete cycles in order."""

    def __init__(self, n_cylinders: int, counter: RejectCounter, max_pending_cycles: int = 3,
                 memory_cycles: int = 64, max_lead_cycles: int = 128,
                 counter_cfg: CycleCounterConfig | None = None, speed_match_tol_rpm: float = math.inf,
                 max_jump_cycles: int = 32):
        if n_cylinders < 1 or max_pending_cycles < 1:
            raise ValueError("n_cylinders and max_pending_cycles must be >= 1")
        self.n_cylinders = n_cylinders
        self.counter = counter
        self.max_pending = max_pending_cycles
        self.max_lead = max(max_lead_cycles, max_pending_cycles)
        # a stream may legitimately run max_pending cycles back and forth within itself
        # (interleaved cylinders); anything further must be confirmed by the next cycle
        cc = counter_cfg or CycleCounterConfig(max_forward_cycles=max(max_jump_cycles, max_pending_cycles, 2),
                                               max_back_cycles=max(max_pending_cycles, 2),
                                               discard_after=n_cylinders + 1)
        self._track = {"pressure": CycleCounterTracker(cc, "traces"),
                       "averages": CycleCounterTracker(cc, "averages")}
        self.lost_messages = 0
        self.speed_match_tol = speed_match_tol_rpm
        self._open: dict[int, _Slot] = {}
        self._last_closed: int | None = None
        self._newest: int | None = None
        self._newest_p: int | None = None   # newest cycle seen on the trace stream
        self._newest_a: int | None = None   # ... and on the averages stream
        # Recently released cycles: tells a duplicate of a released cycle from a late message.
        self._released: deque[int] = deque(maxlen=memory_cycles)
        # Cycles dropped because one of their messages failed a check: their other (good)
        # messages still arriving are counted as dropped with the cycle, not as late.
        self._rejected_cycles: deque[int] = deque(maxlen=memory_cycles)
        self.released_count = 0

    # -- input ---------------------------------------------------------------------------
    def add_pressure(self, pc: PressureCycle) -> list[AlignedCycle]:
        """Add a checked trace; returns the cycles that became releasable."""
        return self._tracked("pressure", pc.cycle, ("p", pc))

    def add_averages(self, av: Averages) -> list[AlignedCycle]:
        """Add checked averages; returns the cycles that became releasable."""
        return self._tracked("averages", av.cycle, ("a", av))

    def add_rejected(self, cycle: int, what: str, stream: str = "pressure") -> list[AlignedCycle]:
        """Mark a cycle unusable because one of its messages (of ``stream``) failed a check."""
        return self._tracked(stream, cycle, ("r", (int(cycle), what)))

    def flush(self) -> list[AlignedCycle]:
        """Release or drop everything still open (end of stream)."""
        for tr in self._track.values():
            items, why = tr.flush()
            self._count_outliers(items, why, tr.name)
        out: list[AlignedCycle] = []
        while self._open:
            out += self._pop_lowest()
        return out

    # -- counter discontinuities ---------------------------------------------------------
    def _tracked(self, stream: str, cycle: int, item: tuple) -> list[AlignedCycle]:
        tr = self._track[stream]
        res = tr.observe(cycle, item)
        self._count_outliers(res.discarded, res.discarded_reason, tr.name)
        if res.verdict is CycleVerdict.IN_SEQUENCE:
            return self._dispatch(item)
        if res.verdict is CycleVerdict.QUARANTINED:
            return self._release()
        self.counter.add(res.reason, res.detail)
        out = self._reanchor(stream, int(res.first_cycle), backwards=res.reason == RESET)
        for it in res.released:
            if it is not None:
                out += self._dispatch(it)
        return out

    def _count_outliers(self, items: list, reason: str, name: str) -> None:
        if not items:
            return
        if reason == OUTLIER:
            self.counter.add(OUTLIER, f"{name}: {len(items)} message(s) with a cycle number the stream "
                                      f"never confirmed dropped", n=len(items))
        else:
            self.counter.add(reason, f"{name}: {len(items)} message(s) far older than the stream dropped",
                             n=len(items))

    def _reanchor(self, stream: str, cycle: int, backwards: bool) -> list[AlignedCycle]:
        """The counter of ``stream`` was confirmed to continue from ``cycle``: forget what is far
        from it (open cycles of the old numbering are dropped, counted as incomplete)."""
        tol = self._track[stream].cfg.max_back_cycles
        near = lambda c: c is not None and cycle - tol <= c <= cycle + tol  # noqa: E731
        far = sorted(c for c in self._open if not near(c))
        for c in far:
            slot = self._open.pop(c)
            self.counter.add("incomplete_cycle", f"cycle {c}: open at the counter discontinuity, dropped "
                                                 f"({len(slot.pressures)} trace(s))")
        if stream == "pressure":
            self._newest_p = None
        else:
            self._newest_a = None
        if not near(self._newest_p):
            self._newest_p = None
        if not near(self._newest_a):
            self._newest_a = None
        known = [c for c in (self._newest_p, self._newest_a, *self._open) if c is not None]
        self._newest = max(known) if known else None
        if not near(self._last_closed) or (backwards and self._last_closed >= cycle):
            self._last_closed = None
            self._released.clear()
            self._rejected_cycles.clear()
        return self._release()

    def _dispatch(self, item: tuple) -> list[AlignedCycle]:
        kind, x = item
        if kind == "p":
            slot = self._slot_for(x.cycle, f"trace cycle {x.cycle} cyl {x.cylinder}")
            if slot is None:
                return self._release()
            if x.cylinder in slot.pressures:
                self.counter.add("duplicate", f"trace cycle {x.cycle} cyl {x.cylinder} received twice")
                return []
            slot.pressures[x.cylinder] = x
        elif kind == "a":
            slot = self._slot_for(x.cycle, f"averages cycle {x.cycle}", averages=True)
            if slot is None:
                return self._release()
            if slot.averages is not None:
                self.counter.add("duplicate", f"averages cycle {x.cycle} received twice")
                return []
            slot.averages = x
        else:
            cycle, what = x
            slot = self._slot_for(cycle, what, count_old=False)
            if slot is not None:
                slot.rejected.append(what)
        return self._release()

    # -- internals -----------------------------------------------------------------------
    def _slot_for(self, cycle: int, what: str, averages: bool = False, count_old: bool = True) -> _Slot | None:
        cycle = int(cycle)
        if self._last_closed is not None and cycle <= self._last_closed:
            if count_old:
                if cycle in self._rejected_cycles:
                    self.counter.add("dropped_with_rejected_cycle", f"{what}: its cycle was dropped for a "
                                                                    f"rejected input")
                elif cycle in self._released:
                    self.counter.add("duplicate", f"{what}: cycle already released")
                elif averages:
                    self.counter.add("averages_stale", f"{what}: arrived after cycle {cycle} was given up")
                else:
                    self.counter.add("out_of_order", f"{what}: older than last closed cycle "
                                                     f"{self._last_closed}")
            return None
        self._newest = cycle if self._newest is None else max(self._newest, cycle)
        if count_old:  # a real message of that stream (not a rejection marker)
            if averages:
                self._newest_a = cycle if self._newest_a is None else max(self._newest_a, cycle)
            else:
                self._newest_p = cycle if self._newest_p is None else max(self._newest_p, cycle)
        return self._open.setdefault(cycle, _Slot())

    def _overdue(self, cycle: int) -> bool:
        both = [x for x in (self._newest_p, self._newest_a) if x is not None]
        if len(both) == 2 and min(both) - cycle >= self.max_pending:
            return True
        return self._newest is not None and self._newest - cycle >= self.max_lead

    def _complete(self, slot: _Slot) -> bool:
        return len(slot.pressures) == self.n_cylinders and slot.averages is not None

    def _release(self) -> list[AlignedCycle]:
        out: list[AlignedCycle] = []
        while self._open:
            lowest = min(self._open)
            slot = self._open[lowest]
            if slot.rejected or self._complete(slot) or self._overdue(lowest):
                out += self._pop_lowest()
            else:
                break
        return out

    def _pop_lowest(self) -> list[AlignedCycle]:
        cycle = min(self._open)
        slot = self._open.pop(cycle)
        if self._last_closed is not None and cycle > self._last_closed + 1:
            self.counter.add("gap", f"cycles {self._last_closed + 1}..{cycle - 1} never received")
            self.lost_messages += (cycle - self._last_closed - 1) * (self.n_cylinders + 1)
        self._last_closed = cycle
        if slot.rejected:
            self._rejected_cycles.append(cycle)
            self.counter.add("cycle_has_rejected_input", f"cycle {cycle}: {slot.rejected[0]}")
            return []
        if len(slot.pressures) < self.n_cylinders:
            missing = sorted(set(range(1, self.n_cylinders + 1)) - set(slot.pressures))
            self.counter.add("incomplete_cycle", f"cycle {cycle}: no trace for cylinder(s) {missing}")
            self.lost_messages += len(missing) + (slot.averages is None)
            return []
        if slot.averages is None:
            self.lost_messages += 1
            self.counter.add("averages_not_received", f"cycle {cycle}: no averages")
            return []
        bad_speed = {c: p.engine_speed_rpm for c, p in slot.pressures.items()
                     if abs(p.engine_speed_rpm - slot.averages.engine_speed_rpm) > self.speed_match_tol}
        if bad_speed:
            self.counter.add("speed_mismatch", f"cycle {cycle}: trace speed {bad_speed} rpm vs averages "
                                               f"{slot.averages.engine_speed_rpm:.1f} rpm "
                                               f"(tol {self.speed_match_tol:g} rpm)")
            return []
        self._released.append(cycle)
        self.released_count += 1
        return [AlignedCycle(cycle, dict(sorted(slot.pressures.items())), slot.averages)]
