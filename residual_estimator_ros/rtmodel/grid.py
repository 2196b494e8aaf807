"""Mapping grid and mapping points of the real-time model sweep."""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import yaml


@dataclass(frozen=True)
class MapPoint:
    """One requested operating point of the mapping sweep (rpm, crank deg, Pa)."""

    rpm: float
    intake_phase_deg: float
    exhaust_phase_deg: float
    p_int_pa: float
    p_exh_pa: float

    def key(self) -> str:
        """Stable text key for resuming (rounded so float noise does not duplicate points)."""
        return (f"{self.rpm:.3f}|{self.intake_phase_deg:.4f}|{self.exhaust_phase_deg:.4f}|"
                f"{self.p_int_pa:.1f}|{self.p_exh_pa:.1f}")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class MapGrid:
    """Full-factorial mapping grid. Units: rpm, crank deg (phaser from park), Pa.

    ``p_int_pa`` is the requested intake (manifold) pressure; ``p_exh_pa`` the
    requested exhaust pressure (a test cell may only approximate it; the
    achieved value is what the fit uses).
    """

    rpm: list[float]
    intake_phase_deg: list[float]
    exhaust_phase_deg: list[float]
    p_int_pa: list[float]
    p_exh_pa: list[float]
    engine: str = "gm42_l6"
    extra: dict[str, Any] = field(default_factory=dict)  # source options (e.g. NMEP, AFR), passed through
    # random points only: keep a draw when its threshold valve overlap (IVO before + EVC after TDC, crank
    # deg, rtmodel.report.valve_overlap_deg) is in [lo, hi], a sub-region of the box that is not a box
    overlap_deg: list[float] | None = None

    def __post_init__(self) -> None:
        for name in ("rpm", "intake_phase_deg", "exhaust_phase_deg", "p_int_pa", "p_exh_pa"):
            vals = [float(v) for v in getattr(self, name)]
            if not vals:
                raise ValueError(f"mapping grid: {name} is empty")
            if any(b <= a for a, b in zip(vals, vals[1:])):
                raise ValueError(f"mapping grid: {name} must be strictly increasing, got {vals}")
            setattr(self, name, vals)
        if min(self.p_int_pa) <= 0 or min(self.p_exh_pa) <= 0 or min(self.rpm) <= 0:
            raise ValueError("mapping grid: speeds and pressures must be positive")
        if self.overlap_deg is not None:
            ov = [float(v) for v in self.overlap_deg]
            if len(ov) != 2 or not ov[0] < ov[1] or not all(np.isfinite(ov)):
                raise ValueError(f"mapping grid: overlap_deg must be [lo, hi] with lo < hi, got {self.overlap_deg}")
            self.overlap_deg = ov

    def points(self) -> list[MapPoint]:
        """All grid points, speed outermost."""
        return [MapPoint(*v) for v in itertools.product(
            self.rpm, self.intake_phase_deg, self.exhaust_phase_deg, self.p_int_pa, self.p_exh_pa)]

    def __len__(self) -> int:
        return (len(self.rpm) * len(self.intake_phase_deg) * len(self.exhaust_phase_deg)
                * len(self.p_int_pa) * len(self.p_exh_pa))

    def heldout_points(self, n: int, seed: int = 1, on_speeds: bool = False) -> list[MapPoint]:
        """Random points inside the grid's box, off the grid nodes (to test interpolation).

        Speed is uniform between the grid's extreme speeds (or one of the grid
        speeds when ``on_speeds``); phases and P_int uniform in their ranges;
        P_exh uniform in its range (a single value if the grid has one). With
        ``overlap_deg`` a draw outside that valve-overlap range is discarded (the
        next draw is taken), so the points are uniform in the rest of the box.
        """
        rng = np.random.default_rng(seed)
        pts: list[MapPoint] = []
        node_keys = {p.key() for p in self.points()}
        draws = 0
        gear = None
        if self.overlap_deg is not None:
            from .overlap import ValveGear

            gear = ValveGear(self.engine)
        while len(pts) < n:
            draws += 1
            if self.overlap_deg is not None and draws > 1000 * (n + 1):
                raise ValueError(f"mapping grid: no draws inside overlap_deg {self.overlap_deg} (after {draws})")
            rpm = (float(rng.choice(self.rpm)) if on_speeds
                   else float(rng.uniform(self.rpm[0], self.rpm[-1])))
            p = MapPoint(
                rpm,
                float(rng.uniform(self.intake_phase_deg[0], self.intake_phase_deg[-1])),
                float(rng.uniform(self.exhaust_phase_deg[0], self.exhaust_phase_deg[-1])),
                float(rng.uniform(self.p_int_pa[0], self.p_int_pa[-1])),
                float(rng.uniform(self.p_exh_pa[0], self.p_exh_pa[-1])),
            )
            if p.key() not in node_keys and (gear is None or self._overlap_ok(gear, p)):
                pts.append(p)
        return pts

    def _overlap_ok(self, gear, p: MapPoint) -> bool:
        """Threshold valve overlap of the point inside ``overlap_deg`` (as rtmodel.report.valve_overlap_deg)."""
        ph = gear.at(p.intake_phase_deg, p.exhaust_phase_deg)
        lo, hi = self.overlap_deg or (-np.inf, np.inf)
        return lo <= ph.ivo_btdc_deg + ph.evc_atdc_deg <= hi

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if self.overlap_deg is None:  # grids without it keep their earlier provenance layout
            d.pop("overlap_deg")
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "MapGrid":
        """Grid from a dictionary; pressures may be given in bar as ``p_int_bar``/``p_exh_bar``."""
        d = dict(d)
        for name in ("p_int", "p_exh"):
            if f"{name}_bar" in d:
                if f"{name}_pa" in d:
                    raise ValueError(f"give {name}_pa or {name}_bar, not both")
                d[f"{name}_pa"] = [float(v) * 1e5 for v in d.pop(f"{name}_bar")]
        known = {"rpm", "intake_phase_deg", "exhaust_phase_deg", "p_int_pa", "p_exh_pa", "engine", "extra",
                 "overlap_deg"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"mapping grid: unknown keys {sorted(unknown)}")
        return cls(**d)

    @classmethod
    def load(cls, path: str | Path) -> "MapGrid":
        """Grid from a YAML (or JSON) file."""
        return cls.from_dict(yaml.safe_load(Path(path).read_text()))


def paper_grid(engine: str = "gm42_l6") -> MapGrid:
    """The simulated mapping grid of SAE 2008-01-0093 (docs/method.md §6).

    IVO 280-360 deg ATDC is 0-80 deg intake advance; EVO 90-165 deg ATDC is
    0-75 deg exhaust retard; P_int 0.07-0.99 bar (we use 0.1 bar steps from
    0.2 bar: lower manifold pressures are far below any fired operation of the
    test cell); P_exh 1.0 bar.
    """
    return MapGrid(
        rpm=[500, 750, 1000, 1200, 1400, 1600, 1800, 2000, 2400, 2800, 3200],
        intake_phase_deg=list(range(0, 81, 5)),
        exhaust_phase_deg=list(range(0, 76, 5)),
        p_int_pa=[v * 1e3 for v in range(20, 100, 10)] + [0.99e5],
        p_exh_pa=[1.0e5],
        engine=engine,
    )


def iter_chunks(items: list, size: int) -> Iterator[list]:
    """Consecutive chunks of a list."""
    for i in range(0, len(items), size):
        yield items[i:i + size]
