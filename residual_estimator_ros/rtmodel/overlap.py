"""Physical inputs of the real-time model from the engine's valve gear: overlap area, events, volumes.

The residual of a throttled SI engine is burned gas trapped at exhaust valve closing plus gas
pushed back through the valve overlap. Both depend on the cam phasers only through a few
physical quantities, which vary smoothly with the phasers where raw table coefficients do not:

* the overlap area integral: the effective flow area of the intake and exhaust valves in series,
  integrated over crank angle around gas-exchange TDC (m^2 crank deg). The backflow mass per
  cycle at a given pressure ratio scales with it divided by the speed (a time-area, Fox's OF/N);
* IVO before and EVC after gas-exchange TDC (crank deg);
* the cylinder volumes at EVC and IVC relative to the displacement: the burned gas left in the
  cylinder at EVC and the trapped charge at IVC;
* the volume split between the ports while both are open: after TDC the descending piston draws
  gas from the exhaust port in the share A_e / (A_i + A_e) of the open flow areas (exhaust
  re-breathing, a late EVC), before TDC it pushes gas into the intake port in the share
  A_i / (A_i + A_e) (burned gas that returns with the charge, an early IVO). Both are integrals
  of dV/dtheta weighted by that share, relative to the displacement.

Flow areas use the engine file's lift curves and its *reverse-flow* discharge coefficients
(backflow runs exhaust port -> cylinder -> intake port). Two orifices in series pass the flow of
one of area A_i A_e / sqrt(A_i^2 + A_e^2) (incompressible; an engineering choice that keeps the
integral zero without overlap and equal to the smaller area when the other is much larger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GAS_EXCHANGE_TDC_DEG = 360.0  # crank angle of gas-exchange TDC in the engine files (firing TDC at 0)
OVERLAP_WINDOW_DEG = 180.0  # half-width of the crank window around gas-exchange TDC that is integrated
STEP_DEG = 0.25  # crank-angle step of the integral, deg


def series_area(a_in_m2: np.ndarray, a_ex_m2: np.ndarray) -> np.ndarray:
    """Effective area (m^2) of two orifices in series; 0 where either is closed."""
    a_in = np.asarray(a_in_m2, dtype=np.float64)
    a_ex = np.asarray(a_ex_m2, dtype=np.float64)
    den = np.sqrt(a_in * a_in + a_ex * a_ex)
    return np.divide(a_in * a_ex, den, out=np.zeros_like(den), where=den > 0)


def overlap_integral(theta_deg: np.ndarray, a_in_m2: np.ndarray, a_ex_m2: np.ndarray) -> float:
    """Integral of the series area over crank angle (m^2 deg), trapezoidal rule on theta_deg."""
    th = np.asarray(theta_deg, dtype=np.float64)
    if th.ndim != 1 or th.size < 2 or np.any(np.diff(th) <= 0):
        raise ValueError("overlap_integral: theta_deg must be a strictly increasing 1-D array")
    a = series_area(a_in_m2, a_ex_m2)
    if a.shape != th.shape:
        raise ValueError("overlap_integral: areas must have the shape of theta_deg")
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(th)))


@dataclass(frozen=True)
class PhaserPhysics:
    """Physical quantities of one (intake advance, exhaust retard) position."""

    overlap_area_m2deg: float  # integral of the series (reverse-Cd) flow area around gas-exchange TDC
    ivo_btdc_deg: float  # threshold IVO before gas-exchange TDC, crank deg
    evc_atdc_deg: float  # threshold EVC after gas-exchange TDC, crank deg
    v_evc_rel: float  # cylinder volume at EVC / displacement
    v_ivc_rel: float  # cylinder volume at IVC / displacement
    v_rebreathe_rel: float = 0.0  # volume drawn from the exhaust port after TDC (area share) / displacement
    v_pushback_rel: float = 0.0  # volume pushed into the intake port before TDC (area share) / displacement
    v_clearance_rel: float = 0.0  # clearance volume / displacement


class ValveGear:
    """Phaser -> physical quantities for one engine (engine file's cams, Cd tables and geometry)."""

    def __init__(self, engine: str = "gm42_l6", intake_cam: str | None = None, exhaust_cam: str | None = None):
        from residual_estimator_ros.physics.engine_config import load_engine

        self.engine = engine
        self._eng = load_engine(engine)
        self._ic, self._ec = intake_cam, exhaust_cam
        self._theta = np.arange(GAS_EXCHANGE_TDC_DEG - OVERLAP_WINDOW_DEG,
                                GAS_EXCHANGE_TDC_DEG + OVERLAP_WINDOW_DEG + 0.5 * STEP_DEG, STEP_DEG)
        self._cache: dict[tuple[float, float], PhaserPhysics] = {}

    def at(self, intake_phase_deg: float, exhaust_phase_deg: float) -> PhaserPhysics:
        """Quantities at one phaser position (crank deg advance / retard), cached."""
        key = (round(float(intake_phase_deg), 6), round(float(exhaust_phase_deg), 6))
        if key not in self._cache:
            self._cache[key] = self._compute(*key)
        return self._cache[key]

    def _compute(self, ip: float, ep: float) -> PhaserPhysics:
        eng = self._eng
        th = self._theta
        _l, a_in_f, a_in = eng.intake.effective_areas(th, -ip, self._ic)  # advance = earlier
        _l, a_ex_f, a_ex = eng.exhaust.effective_areas(th, ep, self._ec)
        ivo, ivc = eng.intake_events(ip, self._ic)
        _evo, evc = eng.exhaust_events(ep, self._ec)
        vd = eng.geometry.displacement_m3
        _v, dv, _al = eng.geometry.arrays(th)
        after = th >= GAS_EXCHANGE_TDC_DEG
        # after TDC: inflow, exhaust reverse vs intake forward; before: outflow, intake reverse vs exhaust forward
        share_ex = np.divide(a_ex, a_ex + a_in_f, out=np.zeros_like(a_ex), where=(a_ex + a_in_f) > 0)
        share_in = np.divide(a_in, a_in + a_ex_f, out=np.zeros_like(a_in), where=(a_in + a_ex_f) > 0)
        rebreathe = _trapz(np.where(after, dv * share_ex, 0.0), th)
        pushback = _trapz(np.where(after, 0.0, -dv * share_in), th)
        return PhaserPhysics(overlap_integral(th, a_in, a_ex),
                             GAS_EXCHANGE_TDC_DEG - ivo, evc - GAS_EXCHANGE_TDC_DEG,
                             eng.geometry.volume(evc) / vd, eng.geometry.volume(ivc) / vd,
                             rebreathe / vd, max(pushback, 0.0) / vd, eng.geometry.clearance_m3 / vd)


def _trapz(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))
