"""Calibration data from recorded sessions: steady, converged estimator windows -> fit points.

A design-of-experiments session (``rgf doe``) holds the test cell at a list of operating
points while the graph records a bag. Each ``ResidualEstimate`` of the engine mean
(cylinder 0) covers cycles first..last; the ``CycleAverages`` of those cycles give the
operating point it belongs to (means) and how steady it was (spreads). A window is used
when the estimate converged and the point was steady (``SteadyLimits``); every other window
is kept in the list with the reason it was not used.

Split discipline: windows are grouped by operating point (speed, phases, MAP and P_exh
rounded to the steadiness limits), and whole points - never single windows of a point - go to
the fit, validation or test split, by a hash of the point (reproducible, independent of the
order of the bags). Validation decides every choice (the form); test is only reported.

Pure Python: the bag messages arrive already converted to records (``ingest.records.Averages``
and ``estimate.estimator.Estimate`` attributes); reading the bag is ROS glue
(``nodes/session_bags.py``).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np

from .fit import FitData

SPLITS = ("fit", "validation", "test")


@dataclass(frozen=True)
class SteadyLimits:
    """Largest spread (max - min over the window's cycles) of a steady window."""

    rpm: float = 20.0                # rev/min
    cam_phase_deg: float = 1.0       # crank deg, each cam
    p_int_pa: float = 3000.0         # Pa
    p_exh_pa: float = 3000.0         # Pa
    min_cycle_fraction: float = 0.9  # averages found / cycles in the window, dimensionless


@dataclass(frozen=True)
class SplitFractions:
    """Fractions of the operating points that go to validation and test (the rest: fit)."""

    validation: float = 0.2
    test: float = 0.2

    def __post_init__(self) -> None:
        if not (0 <= self.validation and 0 <= self.test and self.validation + self.test < 1):
            raise ValueError(f"split fractions validation={self.validation}, test={self.test}: "
                             "need >= 0 each and a sum below 1")


@dataclass
class SessionWindow:
    """One estimator window of a recorded session, with the operating point it measured."""

    bag: str
    first_cycle: int
    last_cycle: int
    rgf: float                         # the estimate used as the fit target, fraction
    rgf_sigma: float                   # its 1-sigma, fraction
    rpm: float = math.nan              # window means of the CycleAverages, rev/min
    intake_phase_deg: float = math.nan  # crank deg advance
    exhaust_phase_deg: float = math.nan  # crank deg retard
    p_int_pa: float = math.nan         # Pa
    p_exh_pa: float = math.nan         # Pa
    spread: dict[str, float] = field(default_factory=dict)  # max - min per input, its unit
    n_averages: int = 0
    used: bool = False
    reason: str = ""                   # why not used ("" when used)
    point: str = ""                    # operating-point group key
    split: str = ""                    # fit / validation / test (used windows only)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def point_key(rpm: float, ip: float, ep: float, p_int: float, p_exh: float, lim: SteadyLimits) -> str:
    """Operating-point group of a window: inputs rounded to (twice) the steadiness limits."""
    def r(v: float, step: float) -> str:
        return f"{round(v / (2 * step)) * 2 * step:.6g}"

    return (f"rpm={r(rpm, lim.rpm)},ip={r(ip, lim.cam_phase_deg)},ep={r(ep, lim.cam_phase_deg)},"
            f"pint={r(p_int, lim.p_int_pa)},pexh={r(p_exh, lim.p_exh_pa)}")


def _split_of(key: str, fr: SplitFractions) -> str:
    u = int(hashlib.sha256(key.encode()).hexdigest()[:12], 16) / float(16**12)
    return "validation" if u < fr.validation else ("test" if u < fr.validation + fr.test else "fit")


def session_windows(bag: str, estimates: Iterable[Any], averages: Iterable[Any], *,
                    target: str = "rgf_burned", limits: SteadyLimits = SteadyLimits()) -> list[SessionWindow]:
    """Windows of one bag: every engine-mean estimate, with its operating point and whether it is usable.

    ``target``: the estimate attribute fitted (``rgf_burned``, burned gas at IVC, is the test cell's
    own definition of residual; ``rgf`` also counts carried-over unburned mixture)."""
    by_cycle = {int(a.cycle): a for a in averages}
    out = []
    for e in estimates:
        if int(e.cylinder) != 0:
            continue
        w = SessionWindow(bag, int(e.first_cycle), int(e.last_cycle), float(getattr(e, target)),
                          float(e.rgf_sigma))
        avs = [by_cycle[c] for c in range(w.first_cycle, w.last_cycle + 1) if c in by_cycle]
        w.n_averages = len(avs)
        if avs:
            cols = {"rpm": [a.engine_speed_rpm for a in avs], "intake_phase_deg": [a.intake_cam_phase_deg for a in avs],
                    "exhaust_phase_deg": [a.exhaust_cam_phase_deg for a in avs],
                    "p_int_pa": [a.intake_manifold_pressure_pa for a in avs],
                    "p_exh_pa": [a.exhaust_manifold_pressure_pa for a in avs]}
            for k, v in cols.items():
                arr = np.asarray(v, dtype=float)
                setattr(w, k, float(np.mean(arr)))
                w.spread[k] = float(np.ptp(arr))
        w.reason = _unusable_reason(e, w, limits)
        w.used = not w.reason
        if w.used:
            w.point = point_key(w.rpm, w.intake_phase_deg, w.exhaust_phase_deg, w.p_int_pa, w.p_exh_pa, limits)
        out.append(w)
    return out


def _unusable_reason(e: Any, w: SessionWindow, lim: SteadyLimits) -> str:
    n = w.last_cycle - w.first_cycle + 1
    if not bool(e.converged):
        return f"not converged ({e.status})"
    if not (math.isfinite(w.rgf) and 0.0 <= w.rgf < 1.0):
        return f"estimate {w.rgf!r} not a fraction"
    if w.n_averages < lim.min_cycle_fraction * n:
        return f"only {w.n_averages} of {n} cycles' averages in the bag"
    checks = (("rpm", lim.rpm, "rev/min"), ("intake_phase_deg", lim.cam_phase_deg, "deg"),
              ("exhaust_phase_deg", lim.cam_phase_deg, "deg"), ("p_int_pa", lim.p_int_pa, "Pa"),
              ("p_exh_pa", lim.p_exh_pa, "Pa"))
    for k, limit, unit in checks:
        s = w.spread.get(k, math.nan)
        if not math.isfinite(s):
            return f"{k} not finite in the window"
        if s > limit:
            return f"not steady: {k} spread {s:.4g} {unit} > {limit:g}"
    return ""


def assign_splits(windows: Sequence[SessionWindow],
                  fractions: SplitFractions = SplitFractions()) -> dict[str, list[str]]:
    """Set ``split`` of every used window by its operating point; returns split -> point keys."""
    points: dict[str, list[str]] = {s: [] for s in SPLITS}
    for key in sorted({w.point for w in windows if w.used}):
        points[_split_of(key, fractions)].append(key)
    split_of = {k: s for s, keys in points.items() for k in keys}
    for w in windows:
        w.split = split_of.get(w.point, "") if w.used else ""
    return points


def fit_data(windows: Sequence[SessionWindow], split: str) -> FitData:
    """The used windows of one split as fit data (one row per window)."""
    ws = [w for w in windows if w.used and w.split == split]
    col = lambda name: np.array([getattr(w, name) for w in ws], dtype=float)  # noqa: E731
    return FitData(rpm=col("rpm"), intake_phase_deg=col("intake_phase_deg"),
                   exhaust_phase_deg=col("exhaust_phase_deg"), p_int_pa=col("p_int_pa"), p_exh_pa=col("p_exh_pa"),
                   rgf=col("rgf"), keys=[f"{w.bag}:{w.first_cycle}-{w.last_cycle}" for w in ws])


def snap_to_axes(windows: Sequence[SessionWindow], rpm_axis: Sequence[float], intake_axis: Sequence[float],
                 exhaust_axis: Sequence[float], tol_rpm: float, tol_phase_deg: float) -> None:
    """Attribute used windows to the table axes: the fit needs data at calibrated speeds, and a
    window at a node (phases within ``tol_phase_deg``) sets that node's lower P_int limit. Speed
    and phases within tolerance are set to the axis value (the measured means stay in
    ``spread[...measured]``); a window off every calibrated speed is not used, with the reason."""
    for w in windows:
        if not w.used:
            continue
        k = int(np.argmin(np.abs(np.asarray(rpm_axis, dtype=float) - w.rpm)))
        if abs(rpm_axis[k] - w.rpm) > tol_rpm:
            w.used, w.reason, w.split = False, f"speed {w.rpm:.1f} rpm not within {tol_rpm:g} of a calibrated speed", ""
            continue
        for name, axis, tol in (("rpm", rpm_axis, tol_rpm), ("intake_phase_deg", intake_axis, tol_phase_deg),
                                ("exhaust_phase_deg", exhaust_axis, tol_phase_deg)):
            v = getattr(w, name)
            a = np.asarray(axis, dtype=float)
            j = int(np.argmin(np.abs(a - v)))
            if abs(a[j] - v) <= tol:
                w.spread[f"{name}_measured"] = v
                setattr(w, name, float(a[j]))
