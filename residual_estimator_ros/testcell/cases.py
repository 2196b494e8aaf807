"""Operating points of the test cell: config/cases/<engine>.yaml, each runnable by name."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from ..paths import config_dir

CASES_DIR = config_dir() / "cases"   # see paths.config_dir(); looked up again at call time


@dataclass(frozen=True)
class OperatingPoint:
    """One operating point (SI except rpm and crank degrees).

    Valve timing is given either by threshold events (ivo_deg, evc_deg in [0, 720),
    deg after firing TDC, docs/method.md section 3) or directly by phaser positions
    (intake_phase_deg = advance, exhaust_phase_deg = retard). Targets left None are
    not controlled: map_pa None and no load target = throttle wide open at ambient;
    map_pa None with nmep_pa (or gimep_pa) = the throttle sets the load at fixed AFR;
    pexh_pa None = fixed back-pressure restriction.
    """

    name: str
    rpm: float
    map_pa: float | None = None
    nmep_pa: float | None = None
    gimep_pa: float | None = None
    pexh_pa: float | None = None
    ivo_deg: float | None = None
    evc_deg: float | None = None
    intake_phase_deg: float | None = None
    exhaust_phase_deg: float | None = None
    intake_cam: str | None = None
    exhaust_cam: str | None = None
    mode: str = ""
    afr: float | None = None
    ca50_deg: float | None = None
    burn_10_90_deg: float | None = None
    egr_fraction: float = 0.0

    def __post_init__(self) -> None:
        if not self.rpm > 0:
            raise ValueError(f"case {self.name}: rpm must be > 0, got {self.rpm}")
        for k in ("map_pa", "nmep_pa", "gimep_pa", "pexh_pa"):
            v = getattr(self, k)
            if v is not None and not v > 0:
                raise ValueError(f"case {self.name}: {k} must be > 0, got {v}")
        if self.map_pa is not None and self.map_pa < 5e3:
            raise ValueError(f"case {self.name}: map_pa {self.map_pa} looks like bar, not Pa")
        has_ev = self.ivo_deg is not None or self.evc_deg is not None
        has_ph = self.intake_phase_deg is not None or self.exhaust_phase_deg is not None
        if has_ev and has_ph:
            raise ValueError(f"case {self.name}: give valve events or phaser positions, not both")
        if self.egr_fraction != 0.0:
            raise ValueError(f"case {self.name}: external EGR is not modelled by the test cell")

    def phases(self, eng) -> tuple[float, float]:
        """(intake advance, exhaust retard) in crank deg for the engine's cams."""
        if self.ivo_deg is not None or self.evc_deg is not None:
            ci = eng.intake.cam(self.intake_cam)
            ce = eng.exhaust.cam(self.exhaust_cam)
            ivo = ci.open_deg() if self.ivo_deg is None else self.ivo_deg
            evc = ce.close_deg() if self.evc_deg is None else self.evc_deg
            return eng.phases_from_events(ivo, evc, self.intake_cam, self.exhaust_cam)
        return (self.intake_phase_deg or 0.0, self.exhaust_phase_deg or 0.0)

    def with_(self, **kw: Any) -> "OperatingPoint":
        """Copy with some fields changed (sweeps)."""
        return replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


_BAR = {"map_bar": "map_pa", "nmep_bar": "nmep_pa", "gimep_bar": "gimep_pa", "pexh_bar": "pexh_pa"}


def _from_entry(name: str, d: dict[str, Any], defaults: dict[str, Any]) -> OperatingPoint:
    e = {**defaults, **d}
    kw: dict[str, Any] = {}
    for k, v in e.items():
        if k in _BAR:
            kw[_BAR[k]] = None if v is None else float(v) * 1e5
        elif k in OperatingPoint.__dataclass_fields__:
            kw[k] = v
        elif k in ("case",):
            continue
        else:
            raise ValueError(f"case {name}: unknown key {k!r}")
    return OperatingPoint(name=str(name), **kw)


def load_cases(engine: str, path: str | Path | None = None) -> dict[str, OperatingPoint]:
    """All operating points of config/cases/<engine>.yaml (or `path`) by name.

    File layout: ``defaults: {...}`` and ``cases: {name: {...}}``; pressures may be
    given in bar with *_bar keys (converted to Pa here, at the edge).
    """
    cases_dir = config_dir() / "cases"
    p = Path(path) if path else cases_dir / f"{engine}.yaml"
    if not p.is_file():
        have = sorted(x.stem for x in cases_dir.glob("*.yaml"))
        raise FileNotFoundError(f"case file {p} not found; have {have}")
    d = yaml.safe_load(p.read_text())
    defaults = d.get("defaults", {}) or {}
    out = {}
    for name, entry in d["cases"].items():
        out[str(name)] = _from_entry(str(name), entry or {}, defaults)
    return out
