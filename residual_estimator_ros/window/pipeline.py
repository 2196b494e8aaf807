"""The window node's whole pure pipeline: ingest checks -> alignment -> windows.

Every input that does not end up in a good window is counted by reason in one
``RejectCounter``; the node publishes the counts on /diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..ingest.checks import IngestConfig, check_averages, check_pressure
from ..ingest.records import Averages, CheckResult, PressureCycle, RejectCounter
from .aligner import CycleAligner
from .builder import EnsembleWindow, WindowBuilder, WindowConfig


@dataclass
class Outcome:
    """What one input message produced: its check result and any windows it closed."""

    check: CheckResult
    windows: list[EnsembleWindow]


class WindowPipeline:
    """Checks single messages, aligns them by cycle/cylinder and builds windows."""

    def __init__(self, ingest: IngestConfig, window: WindowConfig):
        self.ingest = ingest
        self.window = window
        self.counter = RejectCounter()
        self.aligner = CycleAligner(ingest.n_cylinders, self.counter, window.max_pending_cycles,
                                    max_lead_cycles=window.max_lead_cycles,
                                    speed_match_tol_rpm=window.trace_speed_tol_rpm,
                                    max_jump_cycles=window.max_jump_cycles)
        self.builder = WindowBuilder(window, self.counter)
        self.received_pressure = 0
        self.received_averages = 0

    def add_pressure(self, pc: PressureCycle) -> Outcome:
        self.received_pressure += 1
        res = check_pressure(pc, self.ingest)
        if not res.ok:
            self.counter.add(res.reason, res.detail)
            if res.reason == "cylinder_out_of_range":
                return Outcome(res, [])  # no valid cylinder slot to poison; the cycle will lack nothing
            return Outcome(res, self._windows(self.aligner.add_rejected(pc.cycle, f"{res.reason}: {res.detail}")))
        return Outcome(res, self._windows(self.aligner.add_pressure(pc)))

    def add_averages(self, av: Averages) -> Outcome:
        self.received_averages += 1
        res = check_averages(av, self.ingest)
        if not res.ok:
            self.counter.add(res.reason, res.detail)
            return Outcome(res, self._windows(self.aligner.add_rejected(av.cycle, f"{res.reason}: {res.detail}",
                                                                               "averages")))
        return Outcome(res, self._windows(self.aligner.add_averages(av)))

    def flush(self) -> list[EnsembleWindow]:
        return self._windows(self.aligner.flush())

    def _windows(self, cycles) -> list[EnsembleWindow]:
        out: list[EnsembleWindow] = []
        for c in cycles:
            out += self.builder.add(c)
        return out
