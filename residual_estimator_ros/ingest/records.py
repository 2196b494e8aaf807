"""Plain records of what a test cell publishes, independent of ROS.

The node layer converts ``CylinderPressureCycle`` / ``CycleAverages`` messages
into these; the pure ingest and window layers only see these.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, fields

import numpy as np


@dataclass
class PressureCycle:
    """One cycle of crank-angle-resolved pressure of one cylinder (SI, angles in deg)."""

    cycle: int
    cylinder: int
    engine_speed_rpm: float
    theta_start_deg: float
    theta_step_deg: float
    pressure_pa: np.ndarray
    pegged: bool = False
    sensor_id: str = ""
    stamp_ns: int = 0


@dataclass
class Averages:
    """Cycle-averaged measurements of one engine cycle. NaN = not measured."""

    cycle: int
    engine_speed_rpm: float
    intake_manifold_pressure_pa: float
    exhaust_manifold_pressure_pa: float
    intake_air_temperature_k: float
    exhaust_temperature_k: float
    air_mass_flow_kg_s: float
    fuel_mass_flow_kg_s: float
    egr_fraction: float
    intake_cam_phase_deg: float
    exhaust_cam_phase_deg: float
    nmep_pa: float
    stamp_ns: int = 0

    @staticmethod
    def value_fields() -> list[str]:
        """Names of the measured float fields (everything except cycle and stamp)."""
        return [f.name for f in fields(Averages) if f.name not in ("cycle", "stamp_ns")]

    @staticmethod
    def mean(items: list["Averages"]) -> "Averages":
        """Field-wise mean over cycles (NaN stays NaN); cycle and stamp of the last item."""
        vals = {n: float(np.mean([getattr(a, n) for a in items])) for n in Averages.value_fields()}
        return Averages(cycle=items[-1].cycle, stamp_ns=items[-1].stamp_ns, **vals)


@dataclass
class CheckResult:
    """Outcome of one check: ok, or a reason code (for counting) and a human-readable detail."""

    ok: bool
    reason: str = ""
    detail: str = ""

    @staticmethod
    def good() -> "CheckResult":
        return CheckResult(True)

    @staticmethod
    def bad(reason: str, detail: str) -> "CheckResult":
        return CheckResult(False, reason, detail)


@dataclass
class RejectCounter:
    """Counts of rejected/dropped inputs by reason code, plus the last detail per reason."""

    counts: Counter = field(default_factory=Counter)
    last_detail: dict[str, str] = field(default_factory=dict)
    last_reason: str = ""

    def add(self, reason: str, detail: str = "", n: int = 1) -> None:
        self.counts[reason] += n
        self.last_reason = reason
        if detail:
            self.last_detail[reason] = detail

    def total(self) -> int:
        return int(sum(self.counts.values()))

    def as_dict(self) -> dict[str, int]:
        return {k: int(v) for k, v in sorted(self.counts.items())}


def finite(x: float) -> bool:
    """True for a finite float (NaN and inf are not)."""
    return isinstance(x, (int, float, np.floating, np.integer)) and math.isfinite(float(x))
