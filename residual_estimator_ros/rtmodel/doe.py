"""Design-of-experiments plan: the operating points a recorded calibration session visits.

A plan YAML lists operating points (speed, both cam phases, MAP, P_exh) as explicit
``points`` and/or a full ``factorial`` of value lists, each held ``hold_s`` seconds of
engine time; the test cell runs each point to cyclic convergence before it streams, so the
whole hold is steady::

    engine: gm42_l6
    template_case: "8"       # cams, AFR and burn of this case; fuel follows air
    hold_s: 4.0              # s of engine time per point
    points:                  # rpm, crank deg advance / retard, Pa or bar
      - {rpm: 1400, intake_phase_deg: 30, exhaust_phase_deg: 40, map_bar: 0.6, p_exh_bar: 1.05}
    factorial:               # optional: every combination
      rpm: [1400]
      intake_phase_deg: [30, 50]
      exhaust_phase_deg: [40, 60]
      map_bar: [0.6, 0.9]
      p_exh_bar: [1.05]

``rgf doe --plan PLAN.yaml`` streams the plan through the graph and records a bag;
``rgf rtmodel fit --from-bags BAG --grid GRID.yaml`` fits a calibration from it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .grid import MapPoint

_KEYS = ("rpm", "intake_phase_deg", "exhaust_phase_deg", "map", "p_exh")


def _pa(d: dict[str, Any], name: str, where: str) -> float:
    """``name_pa`` or ``name_bar`` of a mapping, in Pa."""
    if f"{name}_pa" in d:
        return float(d[f"{name}_pa"])
    if f"{name}_bar" in d:
        return float(d[f"{name}_bar"]) * 1e5
    raise ValueError(f"{where}: needs {name}_pa or {name}_bar")


@dataclass
class DoePlan:
    """Operating points in visiting order, each held ``hold_s`` s of engine time."""

    points: list[MapPoint]
    hold_s: float = 4.0
    engine: str = "gm42_l6"
    template_case: str = "8"
    source_file: str = ""
    notes: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.points:
            raise ValueError("DOE plan has no operating points")
        if not (self.hold_s > 0 and math.isfinite(self.hold_s)):
            raise ValueError(f"hold_s must be > 0 s, got {self.hold_s}")
        for n, p in enumerate(self.points):
            vals = (p.rpm, p.intake_phase_deg, p.exhaust_phase_deg, p.p_int_pa, p.p_exh_pa)
            if not all(math.isfinite(v) for v in vals) or p.rpm <= 0 or p.p_int_pa <= 0 or p.p_exh_pa <= 0:
                raise ValueError(f"DOE point {n}: bad values {vals}")
            if p.p_int_pa < 5e3 or p.p_exh_pa < 5e3:
                raise ValueError(f"DOE point {n}: pressure {vals[3:]} looks like bar, not Pa")

    @classmethod
    def from_dict(cls, d: dict[str, Any], source_file: str = "") -> "DoePlan":
        unknown = set(d) - {"engine", "template_case", "hold_s", "points", "factorial", "notes"}
        if unknown:
            raise ValueError(f"DOE plan {source_file}: unknown keys {sorted(unknown)}")
        pts: list[MapPoint] = []
        for n, e in enumerate(d.get("points") or []):
            where = f"DOE plan {source_file} point {n}"
            pts.append(MapPoint(float(e["rpm"]), float(e["intake_phase_deg"]), float(e["exhaust_phase_deg"]),
                                _pa(e, "map", where), _pa(e, "p_exh", where)))
        fac = d.get("factorial")
        if fac:
            where = f"DOE plan {source_file} factorial"
            lists = [fac["rpm"], fac["intake_phase_deg"], fac["exhaust_phase_deg"],
                     fac.get("map_pa") or [v * 1e5 for v in fac.get("map_bar", [])],
                     fac.get("p_exh_pa") or [v * 1e5 for v in fac.get("p_exh_bar", [])]]
            if any(not v for v in lists):
                raise ValueError(f"{where}: needs non-empty rpm, intake_phase_deg, exhaust_phase_deg, "
                                 "map_pa|map_bar, p_exh_pa|p_exh_bar lists")
            pts += [MapPoint(*map(float, c)) for c in itertools.product(*lists)]
        return cls(pts, float(d.get("hold_s", 4.0)), str(d.get("engine", "gm42_l6")),
                   str(d.get("template_case", "8")), source_file, dict(d.get("notes") or {}))

    @classmethod
    def load(cls, path: str | Path) -> "DoePlan":
        p = Path(path)
        return cls.from_dict(yaml.safe_load(p.read_text()) or {}, str(p))

    def schedule_params(self) -> dict[str, Any]:
        """The test-cell node's schedule parameters (parallel arrays) for this plan."""
        n = len(self.points)
        return {"engine": self.engine, "schedule.case": [self.template_case] * n,
                "schedule.rpm": [p.rpm for p in self.points],
                "schedule.intake_phase_deg": [p.intake_phase_deg for p in self.points],
                "schedule.exhaust_phase_deg": [p.exhaust_phase_deg for p in self.points],
                "schedule.map_pa": [p.p_int_pa for p in self.points],
                "schedule.p_exh_pa": [p.p_exh_pa for p in self.points],
                "schedule.duration_s": [self.hold_s] * n}

    def visited(self) -> set[str]:
        """Keys of the visited points (for choosing points the plan did not visit)."""
        return {p.key() for p in self.points}
