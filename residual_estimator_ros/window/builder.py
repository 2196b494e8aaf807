"""Windows of N consecutive aligned cycles, steady-state checks and ensemble averaging.

A window holds ``n_cycles`` consecutive cycles (N = 1 gives cycle-resolved
estimation). Windows tumble by default (``hop_cycles = n_cycles``); a smaller
hop gives overlapping windows. A break in the cycle sequence (a gap, or a
cycle the aligner dropped) discards the partial window (``window_broken``).

A full window is *steady* when speed and both cam phases stay within their
tolerances over the window; otherwise it is rejected with reason
``operating_point_change`` (the estimator's constant-boundary single-cylinder
model would be fitted to a mixture of two operating points). Mixed pegged and
relative traces are rejected as ``mixed_pegging``. The ``operating_point_changed``
flag tells whether this window's point differs from the previous good one
(useful to know that a warm start is far from the new solution).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..ingest.records import Averages, RejectCounter
from .aligner import AlignedCycle


@dataclass
class WindowConfig:
    """Window size and steady-state tolerances (units in the names)."""

    n_cycles: int = 10                 # cycles per window, dimensionless (>= 1)
    hop_cycles: int = 0                # cycles between window starts; 0 = n_cycles (no overlap)
    max_pending_cycles: int = 8        # newer cycles on both streams before an incomplete cycle is dropped
    max_lead_cycles: int = 128         # cycles one stream may run ahead of the other (a replay burst)
                                       # before the other is taken for dead and its cycles dropped
    max_jump_cycles: int = 32          # a stream stepping further ahead (or more than max_pending_cycles
                                       # back) is held until its next cycle confirms it (cycle counter)
    speed_tol_rpm: float = 30.0        # max - min engine speed allowed inside a window, rev/min
                                       # (averages and trace speeds together)
    trace_speed_tol_rpm: float = 50.0  # largest |trace speed - averages speed| of one cycle, rev/min
    cam_tol_deg: float = 1.0           # max - min of either cam phase allowed inside a window, crank deg
    map_tol_fraction: float = 0.05     # (max - min) / mean MAP allowed inside a window, fraction

    def __post_init__(self) -> None:
        if self.n_cycles < 1:
            raise ValueError(f"n_cycles must be >= 1, got {self.n_cycles}")
        hop = self.hop_cycles or self.n_cycles
        if not 1 <= hop <= self.n_cycles:
            raise ValueError(f"hop_cycles must be in 1..n_cycles, got {self.hop_cycles}")

    @property
    def hop(self) -> int:
        return self.hop_cycles or self.n_cycles

    @staticmethod
    def from_dict(d: dict) -> "WindowConfig":
        from ..ingest.checks import _coerce

        return WindowConfig(**_coerce(WindowConfig(), d))


@dataclass
class EnsembleWindow:
    """A closed window: ensemble-mean traces per cylinder and mean averages, or a rejection."""

    first_cycle: int
    last_cycle: int
    n_cycles: int
    ok: bool
    status: str
    theta_start_deg: float = float("nan")
    theta_step_deg: float = float("nan")
    pressure_pa: dict[int, np.ndarray] = field(default_factory=dict)   # cylinder -> mean trace, Pa
    pressure_cov: dict[int, float] = field(default_factory=dict)       # cylinder -> CoV of peak pressure
    pegged: bool = False
    averages: Averages | None = None
    speed_spread_rpm: float = float("nan")
    intake_cam_spread_deg: float = float("nan")
    exhaust_cam_spread_deg: float = float("nan")
    operating_point_changed: bool = False
    stamp_ns: int = 0                  # source stamp of the newest averages of the window, ns (0 = unknown)

    @property
    def cylinders(self) -> list[int]:
        return sorted(self.pressure_pa)


def _spread(values: list[float]) -> float:
    return float(np.max(values) - np.min(values)) if values else float("nan")


class WindowBuilder:
    """Turns a stream of aligned cycles into windows."""

    def __init__(self, cfg: WindowConfig, counter: RejectCounter):
        self.cfg = cfg
        self.counter = counter
        self._cycles: list[AlignedCycle] = []
        self._prev_good: Averages | None = None
        self.windows_ok = 0
        self.windows_rejected = 0

    def add(self, cyc: AlignedCycle) -> list[EnsembleWindow]:
        """Add the next aligned cycle; returns the window it closed, if any."""
        if self._cycles and cyc.cycle != self._cycles[-1].cycle + 1:
            self.counter.add("window_broken", f"partial window of {len(self._cycles)} cycle(s) "
                                              f"discarded: cycle {self._cycles[-1].cycle} -> {cyc.cycle}")
            self._cycles = []
        self._cycles.append(cyc)
        if len(self._cycles) < self.cfg.n_cycles:
            return []
        win = self._close(self._cycles)
        if win.ok:
            self._cycles = self._cycles[self.cfg.hop:]
        else:
            # After an operating-point change start afresh: overlapping cycles would straddle it.
            self._cycles = []
        return [win]

    def reset(self) -> None:
        self._cycles = []

    def _close(self, cycles: list[AlignedCycle]) -> EnsembleWindow:
        cfg = self.cfg
        avs = [c.averages for c in cycles]
        first, last = cycles[0].cycle, cycles[-1].cycle
        sp = _spread([a.engine_speed_rpm for a in avs]
                     + [p.engine_speed_rpm for c in cycles for p in c.pressures.values()])
        ic = _spread([a.intake_cam_phase_deg for a in avs])
        ec = _spread([a.exhaust_cam_phase_deg for a in avs])
        maps = [a.intake_manifold_pressure_pa for a in avs]
        map_rel = _spread(maps) / float(np.mean(maps))
        base = dict(first_cycle=first, last_cycle=last, n_cycles=len(cycles),
                    speed_spread_rpm=sp, intake_cam_spread_deg=ic, exhaust_cam_spread_deg=ec)
        problems = []
        if sp > cfg.speed_tol_rpm:
            problems.append(f"speed moved {sp:.1f} rpm (tol {cfg.speed_tol_rpm:g})")
        if ic > cfg.cam_tol_deg:
            problems.append(f"intake cam phase moved {ic:.2f} deg (tol {cfg.cam_tol_deg:g})")
        if ec > cfg.cam_tol_deg:
            problems.append(f"exhaust cam phase moved {ec:.2f} deg (tol {cfg.cam_tol_deg:g})")
        if map_rel > cfg.map_tol_fraction:
            problems.append(f"MAP moved {100 * map_rel:.1f} % (tol {100 * cfg.map_tol_fraction:g} %)")
        if problems:
            status = f"operating_point_change: cycles {first}..{last}: " + "; ".join(problems)
            self.counter.add("operating_point_change", status)
            self.windows_rejected += 1
            return EnsembleWindow(ok=False, status=status, **base)
        pegged = {p.pegged for c in cycles for p in c.pressures.values()}
        if len(pegged) > 1:
            status = f"mixed_pegging: cycles {first}..{last} mix absolute and relative traces"
            self.counter.add("mixed_pegging", status)
            self.windows_rejected += 1
            return EnsembleWindow(ok=False, status=status, **base)
        traces: dict[int, np.ndarray] = {}
        cov: dict[int, float] = {}
        for cyl in cycles[0].pressures:
            stack = np.stack([np.asarray(c.pressures[cyl].pressure_pa, dtype=np.float64) for c in cycles])
            traces[cyl] = stack.mean(axis=0)
            peaks = stack.max(axis=1) - stack.min(axis=1)
            cov[cyl] = float(np.std(peaks) / np.mean(peaks)) if len(cycles) > 1 else 0.0
        mean_av = Averages.mean(avs)
        changed = self._prev_good is not None and (
            abs(mean_av.engine_speed_rpm - self._prev_good.engine_speed_rpm) > cfg.speed_tol_rpm
            or abs(mean_av.intake_cam_phase_deg - self._prev_good.intake_cam_phase_deg) > cfg.cam_tol_deg
            or abs(mean_av.exhaust_cam_phase_deg - self._prev_good.exhaust_cam_phase_deg) > cfg.cam_tol_deg
            or abs(mean_av.intake_manifold_pressure_pa / self._prev_good.intake_manifold_pressure_pa - 1.0)
            > cfg.map_tol_fraction)
        self._prev_good = mean_av
        p0 = next(iter(cycles[0].pressures.values()))
        self.windows_ok += 1
        return EnsembleWindow(ok=True, status="ok", theta_start_deg=p0.theta_start_deg,
                              theta_step_deg=p0.theta_step_deg, pressure_pa=traces, pressure_cov=cov,
                              pegged=pegged.pop(), averages=mean_av, operating_point_changed=changed,
                              stamp_ns=int(mean_av.stamp_ns), **base)
