"""Test-cell controllers: what the operator's automation does between engine cycles.

Each controller is a small object with the state it needs and ``update(obs)``, called once
per finished cycle with a :class:`CycleObservation`; it moves one actuator of the shared
:class:`Actuators` (throttle area, boost-source pressure, fuel per cycle, exhaust
restriction area) or, for the load cascade, the shared :class:`MapSetpoint`. The MAP ramp
that leads a throttled target in from near ambient is :class:`MapRamp`. Nothing here runs
the engine: the plant is anything that turns actuators into a CycleObservation (the 1-D
test cell in testcell.engine, a first-order plant in the unit tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.valves import orifice_mdot

R_AIR_J_KGK = 287.0
GAMMA_AIR = 1.4
A_THROTTLE_MIN_M2 = 1e-7   # the throttle's closed stop (leakage area)
A_THROTTLE_SHUT_M2 = 1.01e-7   # at or below this the throttle counts as shut
OVERDRIVE = 0.5            # throttle loop: fraction of the intake's excess gas removed per cycle
SECANT_MIN_DLN = 1e-3      # secant on the engine's flow: MAP steps below 0.1 % are noise
N_ENG_MIN, N_ENG_MAX = 0.5, 3.0   # accepted range of the secant exponent (5: overshoots, period 2)
RAMP_CUT = 0.25            # throttled-MAP ramp: jump to the target once this fraction of the span is left


@dataclass(frozen=True)
class CycleObservation:
    """One finished engine cycle as the controllers see it (SI; per-cylinder means, cycle sums).

    The *_sum_kg fields are what crossed a boundary during the whole cycle (all cylinders)."""

    valid: bool                     # every cylinder closed its intake valve and start-up is over
    cycle_time_s: float
    map_pa: float                   # cycle-mean plenum pressure
    pexh_pa: float                  # cycle-mean collector pressure
    load_pa: float                  # cycle-mean NMEP, or gross IMEP when that is the target
    m_air_kg: float                 # mean trapped air per cylinder
    fuel_kg: float                  # mean fuel burned per cylinder
    source_sum_kg: float            # into the intake from the source (through the throttle)
    fuel_sum_kg: float              # fuel injected
    blowby_sum_kg: float            # lost to the crankcase
    sink_sum_kg: float              # out through the exhaust restriction
    intake_valves_net_sum_kg: float   # into the cylinders through the intake valves, net of backflow
    t_plenum_integral_k_s: float    # time integral of the plenum temperature over the cycle


@dataclass
class Actuators:
    """The test cell's actuators (kept between runs so that a warm start continues from them)."""

    a_throttle_m2: float
    p_source_pa: float
    a_restriction_m2: float
    m_fuel_kg: float                # fuel per cylinder per cycle


@dataclass
class MapSetpoint:
    """The MAP set-point the throttle or boost loop follows; None: MAP not controlled."""

    map_pa: float | None
    boosted: bool                   # above ambient: the boost source, not the throttle, sets MAP


def air_orifice_flux(p0_pa: float, t0_k: float, pd_pa: float) -> float:
    """Orifice mass flux per unit area (kg/s/m^2) of air from p0 (stagnation, t0) to pd."""
    return orifice_mdot(p0_pa, t0_k, R_AIR_J_KGK, GAMMA_AIR, pd_pa, 1.0)


class MapRamp:
    """Throttled-MAP ramp: the set-point decays from `start_pa` to `final_pa` with time constant
    `ramp_cycles` and jumps to the target once RAMP_CUT of the span is left (or it is within
    0.2 map_tol), or, with `end_on_firing`, as soon as a valid cycle has done work
    (:meth:`note_cycle`). A cold start straight at low MAP can settle on a misfire-like branch
    with strong exhaust re-breathing; from the unthrottled, firmly firing state it does not.
    The ramp's set-points hold the first cycles (before any cycle is valid) near ambient; once
    the engine fires there, the throttle's flow-balance step closes the rest. The cut saves
    the exponential's ~ramp * ln(span / map_tol) cycles where the engine does not fire yet."""

    def __init__(self, start_pa: float, final_pa: float, ramp_cycles: float, map_tol_pa: float,
                 end_on_firing: bool = True) -> None:
        self.start_pa, self.final_pa = start_pa, final_pa
        self.ramp_cycles, self.map_tol_pa = ramp_cycles, map_tol_pa
        self.end_on_firing = end_on_firing
        self.ended = False      # a firing cycle ended the ramp

    def setpoint(self, it: int) -> float:
        """MAP set-point for cycle `it` (0 = first cycle of the run)."""
        if self.ended:
            return self.final_pa
        f_ramp = math.exp(-it / self.ramp_cycles)
        map_t = self.final_pa + (self.start_pa - self.final_pa) * f_ramp
        if abs(map_t - self.final_pa) < 0.2 * self.map_tol_pa or f_ramp < RAMP_CUT:
            map_t = self.final_pa
        return map_t

    def note_cycle(self, valid: bool, nmep_pa: float) -> bool:
        """A finished cycle: with end_on_firing, a valid one with positive NMEP ends the ramp.
        True when this cycle ended it (the caller moves the set-point to the target at once,
        so the controllers' step after this cycle already aims at it)."""
        if self.end_on_firing and not self.ended and valid and nmep_pa > 0.0:
            self.ended = True
            return True
        return False


class ThrottleController:
    """MAP by throttle area (set-point at or below ambient).

    A Newton step on the steady flow balance throttle flow = engine flow, both taken as
    functions of the cycle-mean MAP (so the plenum's filling during the cycle does not
    enter): throttle flow = c A psi(p_src, MAP) with c calibrated on this cycle (duct loss,
    pulsation), engine flow ~ MAP (speed-density), or ~ MAP^n with n given (`n_eng`) or, with
    `secant`, from the last two cycles (the test cell's default with a MAP target). The step
    exponent halves (to 1/4 at least) when the error changes sign without shrinking by half
    (overshoot). On top, the gas held
    downstream of the throttle (plenum + runners, volume v_intake_m3), which relaxes with
    ~3-5 cycles at a choked throttle, has OVERDRIVE of its excess over the target moved in
    the next cycle. The area stays between the closed stop and a_max_m2."""

    def __init__(self, act: Actuators, sp: MapSetpoint, a_max_m2: float, v_intake_m3: float, t_int_k: float,
                 port_injection: bool, map_tol_pa: float, secant: bool = False,
                 n_eng: float | None = None) -> None:
        self.act, self.sp = act, sp
        self.secant = secant
        # engine flow ~ MAP ** n_eng: given (a steady estimate, clipped to [1, N_ENG_MAX]),
        # or from the secant, or 1 (speed-density)
        self.n_given = n_eng is not None
        self.n_eng = 1.0 if n_eng is None else float(np.clip(n_eng, 1.0, N_ENG_MAX))
        self.prev_ln: tuple[float, float] | None = None   # last (ln MAP, ln engine flow)
        self.a_max_m2, self.v_intake_m3, self.t_int_k = a_max_m2, v_intake_m3, t_int_k
        self.port_injection, self.map_tol_pa = port_injection, map_tol_pa
        self.e_prev: float | None = None    # last relative MAP error
        self.step = 1.0                     # step exponent

    def _psi(self, p0: float, pd: float) -> float:
        return air_orifice_flux(p0, self.t_int_k, pd)

    def update(self, obs: CycleObservation) -> None:
        """Move the throttle area towards the set-point's flow balance."""
        map_t = self.sp.map_pa
        if map_t is None or not obs.valid or self.sp.boosted:
            return
        t = obs.cycle_time_s
        m_thr = obs.source_sum_kg / t
        # net flow through the intake valves, less the port-injected fuel it carries: equals
        # m_thr at steady state, so the step's fixed point is MAP = map_t
        m_eng = obs.intake_valves_net_sum_kg / t
        if self.port_injection:
            m_eng -= obs.fuel_sum_kg / t
        p_src = self.act.p_source_pa
        p_hi = 0.999 * p_src
        r_meas, r_tgt = min(obs.map_pa, p_hi), min(map_t, p_hi)
        if m_thr > 0.0 and m_eng > 0.0:
            self._update_exponent(obs.map_pa, m_eng)
            # engine flow at the target: speed-density (n = 1, also while the secant has accepted no
            # exponent: then in the plain step's arithmetic), or the power law with the exponent
            n = self.n_eng if self.secant or self.n_given else 1.0
            pr = map_t / obs.map_pa if n == 1.0 else (map_t / obs.map_pa) ** n
            ratio = (m_eng / m_thr) * pr * self._psi(p_src, r_meas) \
                / max(self._psi(p_src, r_tgt), 1e-9)
            e_now = (map_t - obs.map_pa) / map_t
            if self.e_prev is not None and e_now * self.e_prev < 0.0 and abs(e_now) > 0.5 * abs(self.e_prev):
                self.step = max(0.25, 0.5 * self.step)
            self.e_prev = e_now
            ratio = float(np.clip(ratio, 0.5, 2.0)) ** self.step
            m_tgt = m_eng * map_t / obs.map_pa if n == 1.0 else m_eng * pr
            t_plen = max(obs.t_plenum_integral_k_s / t, 200.0)
            dm = self.v_intake_m3 * (obs.map_pa - map_t) / (R_AIR_J_KGK * t_plen)
            od = float(np.clip(1.0 - OVERDRIVE * self.step * dm / (m_tgt * t), 0.2, 3.0))
            self.act.a_throttle_m2 = float(np.clip(self.act.a_throttle_m2 * ratio * od, A_THROTTLE_MIN_M2,
                                                   self.a_max_m2))

    def _update_exponent(self, map_pa: float, m_eng: float) -> None:
        """Secant estimate of n in engine flow ~ MAP^n from the last two cycles (secant mode)."""
        ln = (math.log(map_pa), math.log(m_eng))
        if self.secant and self.prev_ln is not None and abs(ln[0] - self.prev_ln[0]) > SECANT_MIN_DLN:
            n = (ln[1] - self.prev_ln[1]) / (ln[0] - self.prev_ln[0])
            if N_ENG_MIN <= n <= N_ENG_MAX:
                self.n_eng = n
        self.prev_ln = ln

    def at_stop(self, e_map_pa: float) -> bool:
        """The throttle sits at a stop that keeps MAP from the set-point: shut with MAP above it
        (exhaust re-breathing alone holds the intake up) or wide open with MAP below it."""
        return ((self.act.a_throttle_m2 <= A_THROTTLE_SHUT_M2 and e_map_pa > self.map_tol_pa) or
                (self.act.a_throttle_m2 >= self.a_max_m2 and e_map_pa < -self.map_tol_pa))

    def stop_reason(self) -> str:
        """Why a MAP target was missed, if the throttle is at a stop ('' otherwise)."""
        if self.act.a_throttle_m2 <= A_THROTTLE_SHUT_M2:
            return ("MAP target not reached with the throttle closed: exhaust re-breathing alone "
                    "holds the intake above the target")
        if self.act.a_throttle_m2 >= self.a_max_m2:
            return "MAP target not reached with the throttle wide open"
        return ""


class BoostController:
    """MAP by boost-source pressure (set-point above ambient): an under-relaxed proportional
    step on the MAP error (the source pressure moves 1.2 x relax of the error per cycle)."""

    def __init__(self, act: Actuators, sp: MapSetpoint, relax: float) -> None:
        self.act, self.sp, self.relax = act, sp, relax

    def update(self, obs: CycleObservation) -> None:
        """Move the source pressure by the MAP error."""
        map_t = self.sp.map_pa
        if map_t is None or not obs.valid or not self.sp.boosted:
            return
        self.act.p_source_pa += self.relax * (map_t - obs.map_pa) * 1.2


class LoadByMapController:
    """SI load control without a MAP target: the load loop moves the MAP set-point (load ~ MAP
    at fixed AFR and cams; NMEP rises roughly in proportion to MAP above the friction-free
    intercept), the throttle or boost loop follows it. Crossing ambient hands MAP over from
    the throttle (wide open) to the boost source and back."""

    def __init__(self, act: Actuators, sp: MapSetpoint, load_target_pa: float, p_amb_pa: float,
                 a_throttle_max_m2: float) -> None:
        self.act, self.sp = act, sp
        self.load_target_pa, self.p_amb_pa, self.a_throttle_max_m2 = load_target_pa, p_amb_pa, a_throttle_max_m2

    @staticmethod
    def initial_map_pa(load_target_pa: float, p_amb_pa: float) -> float:
        """First MAP set-point: 0.6 ambient at 4 bar, proportional to the load, at most 2.5 ambient."""
        return min(0.6 * p_amb_pa * load_target_pa / 4e5, 2.5 * p_amb_pa)

    def update(self, obs: CycleObservation) -> None:
        """New MAP set-point from the load error (step ratio bounded to 0.7..1.4)."""
        if not obs.valid or not obs.load_pa > 0:
            return
        p_amb = self.p_amb_pa
        ratio = float(np.clip(self.load_target_pa / obs.load_pa, 0.7, 1.4))
        map_t = float(np.clip(obs.map_pa * ratio ** 0.5, 0.15 * p_amb, 2.5 * p_amb))
        self.sp.map_pa = map_t
        if map_t > 0.995 * p_amb and not self.sp.boosted:
            self.sp.boosted = True
            self.act.a_throttle_m2 = self.a_throttle_max_m2
            self.act.p_source_pa = max(self.act.p_source_pa, map_t)
        elif map_t < 0.98 * p_amb and self.sp.boosted:
            self.sp.boosted = False
            self.act.p_source_pa = p_amb


class FuelController:
    """Fuel per cylinder and cycle. With a load target (mode FUEL): a relaxed power-law step
    on the load ratio, the AFR kept within [afr / band, afr * band]; otherwise (or while the
    cycle makes no work) fuel follows the trapped air at the requested AFR."""

    def __init__(self, act: Actuators, afr: float, load_target_pa: float | None, relax: float,
                 afr_band: float) -> None:
        self.act, self.afr = act, afr
        self.load_target_pa, self.relax, self.afr_band = load_target_pa, relax, afr_band
        self.on_load = False    # the last update set the fuel for the load (not for the AFR)

    def update(self, obs: CycleObservation) -> None:
        """Fuel for the next cycle."""
        self.on_load = False
        if not obs.valid:
            return
        load_t = self.load_target_pa
        if load_t is not None and obs.load_pa > 0:
            self.on_load = True
            m_air, afr = obs.m_air_kg, self.afr
            mf = self.act.m_fuel_kg * (load_t / obs.load_pa) ** (0.7 * self.relax)
            self.act.m_fuel_kg = float(np.clip(mf, m_air / (afr * self.afr_band), m_air / (afr / self.afr_band)))
        else:
            self.act.m_fuel_kg = float(obs.m_air_kg / self.afr)


class BackPressureController:
    """Exhaust (collector) pressure by the restriction area. At steady state the restriction
    passes what the engine delivers (air + fuel - blowby): the area moves by that over the
    measured sink flow (which takes the exhaust tank's filling out) and by the square of the
    orifice flux ratio now / at target. The area opens no further than the tailpipe's own
    exit (a_max_m2): a target below the back pressure of the open exhaust, or at or below
    ambient (no flow), ends there with `floor` set - met as closely as the exhaust allows."""

    def __init__(self, act: Actuators, pexh_target_pa: float, p_amb_pa: float, a_max_m2: float,
                 relax: float) -> None:
        self.act, self.pexh_target_pa, self.p_amb_pa = act, pexh_target_pa, p_amb_pa
        self.a_max_m2, self.relax = a_max_m2, relax
        self.floor = False

    @staticmethod
    def _flux(p0_pa: float, pd_pa: float) -> float:
        # exhaust gas at a representative 700 K, R 290 J/kg/K, gamma 1.33
        return orifice_mdot(p0_pa, 700.0, 290.0, 1.33, pd_pa, 1.0)

    def update(self, obs: CycleObservation) -> None:
        """Restriction area for the next cycle (every cycle, valid or not)."""
        f_now = self._flux(obs.pexh_pa, self.p_amb_pa)
        f_tgt = self._flux(self.pexh_target_pa, self.p_amb_pa)
        t = obs.cycle_time_s
        m_snk = obs.sink_sum_kg / t
        m_eng = (obs.source_sum_kg + obs.fuel_sum_kg - obs.blowby_sum_kg) / t
        if f_tgt <= 0.0:
            self.act.a_restriction_m2, self.floor = self.a_max_m2, True
        elif m_snk > 0 and m_eng > 0:   # (a misfiring, re-breathing cycle can have m_eng < 0)
            a = float(self.act.a_restriction_m2 * (m_eng / m_snk) ** self.relax * (f_now / f_tgt) ** 2.0)
            self.floor = a >= self.a_max_m2
            self.act.a_restriction_m2 = min(a, self.a_max_m2)

    def reason(self, pexh_pa: float, pexh_tol_pa: float) -> str:
        """Why the exhaust pressure target was missed, if the open exhaust is the cause ('' otherwise)."""
        if self.floor and pexh_pa > self.pexh_target_pa + pexh_tol_pa:
            return (f"exhaust pressure target {self.pexh_target_pa / 1e3:.2f} kPa is below the back pressure "
                    f"of the fully open exhaust: P_exh {pexh_pa / 1e3:.2f} kPa")
        return ""
