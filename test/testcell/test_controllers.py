"""Test-cell controllers, each on its own against a simple plant with a known steady state.

The plants are independent of the 1-D engine: a plenum filled through an orifice and
emptied by a speed-density engine (first order, exact steady state), a static boost duct,
a load linear in MAP or in fuel, and an exhaust orifice whose steady pressure follows from
the orifice equation. Each controller must reach the plant's exact steady state, stop at
its actuator's limit when the target is out of reach, and say why.
"""

from __future__ import annotations

import math

import pytest

from residual_estimator_ros.physics.valves import orifice_mdot
from residual_estimator_ros.testcell.controllers import (
    A_THROTTLE_MIN_M2, RAMP_CUT, Actuators, BackPressureController, BoostController, CycleObservation,
    N_ENG_MAX, FuelController, LoadByMapController, MapRamp, MapSetpoint, ThrottleController, air_orifice_flux)

P_AMB = 1.0e5
T_INT = 298.15
R_AIR = 287.0


def _obs(**kw) -> CycleObservation:
    base = dict(valid=True, cycle_time_s=0.1, map_pa=P_AMB, pexh_pa=P_AMB, load_pa=4e5, m_air_kg=4e-4,
                fuel_kg=2.76e-5, source_sum_kg=0.0, fuel_sum_kg=0.0, blowby_sum_kg=0.0, sink_sum_kg=0.0,
                intake_valves_net_sum_kg=0.0, t_plenum_integral_k_s=T_INT * 0.1)
    base.update(kw)
    return CycleObservation(**base)


class PlenumPlant:
    """Plenum (volume v) filled through the throttle (quasi-steady orifice from p_src) and
    emptied by the engine at k (MAP - p_floor) (speed-density; p_floor > 0 models exhaust
    re-breathing that holds the intake up). Explicit Euler within a cycle of 0.1 s."""

    def __init__(self, k_kg_s_pa: float, p_floor_pa: float = 0.0, v_m3: float = 3e-3, map_pa: float = 0.95e5):
        self.k, self.p_floor, self.v, self.map = k_kg_s_pa, p_floor_pa, v_m3, map_pa

    def steady_area_m2(self, map_pa: float, p_src: float = P_AMB) -> float:
        return self.k * (map_pa - self.p_floor) / air_orifice_flux(p_src, T_INT, map_pa)

    def cycle(self, a_m2: float, p_src: float = P_AMB, t_s: float = 0.1, n: int = 400) -> CycleObservation:
        dt = t_s / n
        m_in = m_eng = p_int = 0.0
        m = self.map * self.v / (R_AIR * T_INT)
        for _ in range(n):
            fin = a_m2 * air_orifice_flux(p_src, T_INT, self.map)
            fout = self.k * max(self.map - self.p_floor, 0.0)
            m += (fin - fout) * dt
            m_in += fin * dt
            m_eng += fout * dt
            self.map = m * R_AIR * T_INT / self.v
            p_int += self.map * dt
        return _obs(cycle_time_s=t_s, map_pa=p_int / t_s, source_sum_kg=m_in, intake_valves_net_sum_kg=m_eng,
                    t_plenum_integral_k_s=T_INT * t_s)


def _throttle(map_t: float, a0: float, a_max: float, plant: PlenumPlant, **controller_kw):
    act = Actuators(a_throttle_m2=a0, p_source_pa=P_AMB, a_restriction_m2=1e-3, m_fuel_kg=2e-5)
    sp = MapSetpoint(map_t, boosted=False)
    v_intake = plant.v
    return act, sp, ThrottleController(act, sp, a_max, v_intake, T_INT, port_injection=False, map_tol_pa=500.0,
                                       **controller_kw)


def _step_response(plant: PlenumPlant, act: Actuators, thr: ThrottleController, map_t: float,
                   cycles: int = 30) -> tuple[int, list[float]]:
    """Run the loop on the plant; (first cycle within 500 Pa of map_t, the MAPs), after checking that
    it stays within 500 Pa from that cycle on."""
    maps = []
    for _ in range(cycles):
        obs = plant.cycle(act.a_throttle_m2)
        maps.append(obs.map_pa)
        thr.update(obs)
    first_in = next(i for i, m in enumerate(maps) if abs(m - map_t) <= 500.0)
    assert all(abs(m - map_t) <= 500.0 for m in maps[first_in:]), maps
    return first_in, maps


def test_throttle_step_response_reaches_the_plants_steady_state():
    plant = PlenumPlant(k_kg_s_pa=5e-7)
    a_max = 2.0 * plant.steady_area_m2(0.9e5)
    act, sp, thr = _throttle(0.5e5, a_max, a_max, plant)
    # the step 0.95 -> 0.5 bar is closed within a handful of cycles and stays closed
    first_in, maps = _step_response(plant, act, thr, 0.5e5)
    assert first_in <= 8, maps
    # the area is the plant's exact steady-state area for the target
    assert act.a_throttle_m2 == pytest.approx(plant.steady_area_m2(0.5e5), rel=2e-3)
    assert not thr.at_stop(maps[-1] - 0.5e5) and thr.stop_reason() == ""


@pytest.mark.parametrize("secant", [False, True])
def test_throttle_secant_finds_the_engine_flow_exponent_of_a_rebreathing_plant(secant):
    # engine flow k (MAP - p_floor): locally ~ MAP^n with n = p / (p - p_floor) = 2.5 at the
    # 0.5 bar target, not the speed-density n = 1 the controller's plain step assumes. The secant
    # mode (the test cell's throttle_secant, its default since 2026-12-18) estimates n from successive cycles and closes
    # the step in fewer cycles; both reach the plant's exact steady area.
    plant = PlenumPlant(k_kg_s_pa=8e-7, p_floor_pa=0.3e5)
    a_max = 2.0 * plant.steady_area_m2(0.9e5)
    act, sp, thr = _throttle(0.5e5, a_max, a_max, plant)
    thr.secant = secant
    first_in, maps = _step_response(plant, act, thr, 0.5e5)
    assert act.a_throttle_m2 == pytest.approx(plant.steady_area_m2(0.5e5), rel=1e-4)
    if secant:
        assert thr.n_eng == pytest.approx(0.5e5 / (0.5e5 - 0.3e5), rel=0.1)
        assert first_in <= 4, maps
    else:
        assert thr.n_eng == 1.0 and first_in >= 6, maps   # speed-density: the slower approach


@pytest.mark.parametrize("n_given", [None, 1.0, 2.5, 7.0])
def test_throttle_with_a_given_steady_exponent_closes_the_step_fast_only_when_it_is_right(n_given):
    # the opt-in throttle_flow_model path: the exponent of the engine's flow against MAP is given
    # before the first cycle (in the test cell from the physics core's steady runs), clipped to
    # [1, N_ENG_MAX]. On the re-breathing plant (exact n = 2.5 at the 0.5 bar target) the right
    # exponent closes the 0.95 -> 0.5 bar step within 4 cycles; forcing n = 1 (speed-density,
    # the controller's plain step) takes 6 or more; 7 is clipped to 3 (overshoots, then lands). All reach the
    # exact area.
    plant = PlenumPlant(k_kg_s_pa=8e-7, p_floor_pa=0.3e5)
    a_max = 2.0 * plant.steady_area_m2(0.9e5)
    act, sp, thr = _throttle(0.5e5, a_max, a_max, plant, n_eng=n_given)
    assert thr.n_eng == (1.0 if n_given is None else min(n_given, N_ENG_MAX))
    first_in, maps = _step_response(plant, act, thr, 0.5e5)
    assert act.a_throttle_m2 == pytest.approx(plant.steady_area_m2(0.5e5), rel=1e-4)
    if n_given == 2.5:
        assert first_in <= 4, maps
    else:
        assert first_in >= 5, maps


def test_throttle_saturates_wide_open_below_an_unreachable_map_and_says_so():
    plant = PlenumPlant(k_kg_s_pa=5e-7)
    a_max = plant.steady_area_m2(0.8e5)          # wide open gives 0.8 bar
    act, sp, thr = _throttle(0.9e5, 0.5 * a_max, a_max, plant)
    for _ in range(20):
        obs = plant.cycle(act.a_throttle_m2)
        thr.update(obs)
    assert act.a_throttle_m2 == a_max               # at the stop, not beyond
    assert obs.map_pa == pytest.approx(0.8e5, rel=5e-3)
    assert thr.at_stop(obs.map_pa - 0.9e5)
    assert "wide open" in thr.stop_reason()


def test_throttle_shuts_when_rebreathing_holds_map_above_target_and_says_so():
    plant = PlenumPlant(k_kg_s_pa=5e-7, p_floor_pa=0.45e5, map_pa=0.6e5)   # MAP never below 0.45 bar
    a_max = plant.steady_area_m2(0.9e5)
    act, sp, thr = _throttle(0.3e5, 0.2 * a_max, a_max, plant)
    for _ in range(40):
        obs = plant.cycle(act.a_throttle_m2)
        thr.update(obs)
    assert act.a_throttle_m2 == A_THROTTLE_MIN_M2       # shut, not below the stop
    assert obs.map_pa > 0.45e5
    assert thr.at_stop(obs.map_pa - 0.3e5)
    assert "throttle closed" in thr.stop_reason()


def test_throttle_holds_on_invalid_cycles_and_when_boosted():
    plant = PlenumPlant(k_kg_s_pa=5e-7)
    a_max = 2.0 * plant.steady_area_m2(0.9e5)
    act, sp, thr = _throttle(0.5e5, a_max, a_max, plant)
    obs = plant.cycle(act.a_throttle_m2)
    thr.update(_obs(**{**obs.__dict__, "valid": False}))
    assert act.a_throttle_m2 == a_max
    sp.boosted = True
    thr.update(obs)
    assert act.a_throttle_m2 == a_max
    sp.boosted, sp.map_pa = False, None          # MAP not controlled
    thr.update(obs)
    assert act.a_throttle_m2 == a_max


def test_boost_converges_on_a_lossy_supply_duct():
    # static plant: MAP = 0.98 p_src - 500 Pa (duct loss); exact source pressure for 1.5 bar
    act = Actuators(a_throttle_m2=1e-3, p_source_pa=1.2e5, a_restriction_m2=1e-3, m_fuel_kg=2e-5)
    sp = MapSetpoint(1.5e5, boosted=True)
    ctl = BoostController(act, sp, relax=0.7)
    errs = []
    for _ in range(12):
        m = 0.98 * act.p_source_pa - 500.0
        errs.append(abs(m - 1.5e5))
        ctl.update(_obs(map_pa=m))
    assert act.p_source_pa == pytest.approx((1.5e5 + 500.0) / 0.98, abs=1.0)
    # a proportional step of 0.98 * 0.84 of the error: the error shrinks ~6x per cycle
    assert all(b < 0.2 * a for a, b in zip(errs, errs[1:]) if a > 1.0)
    sp.boosted = False                     # the throttle's range: boost does nothing
    p = act.p_source_pa
    ctl.update(_obs(map_pa=1.0e5))
    assert act.p_source_pa == p


def test_load_cascade_finds_the_map_for_the_load_and_hands_over_to_boost():
    # plant: NMEP = 10 bar per bar of MAP above 0.2 bar (MAP follows the set-point exactly)
    def load(m):
        return 1e6 * (m - 0.2e5) / 1e5

    act = Actuators(a_throttle_m2=1e-4, p_source_pa=P_AMB, a_restriction_m2=1e-3, m_fuel_kg=2e-5)
    m0 = LoadByMapController.initial_map_pa(4e5, P_AMB)
    assert m0 == pytest.approx(0.6e5)
    sp = MapSetpoint(0.45e5, boosted=False)
    ctl = LoadByMapController(act, sp, 4e5, P_AMB, a_throttle_max_m2=2e-3)
    for _ in range(25):
        ctl.update(_obs(map_pa=sp.map_pa, load_pa=load(sp.map_pa)))
    assert sp.map_pa == pytest.approx(0.6e5, rel=1e-6) and not sp.boosted
    # a load that needs 1.3 bar: above ambient the throttle opens fully and boost takes over
    ctl.load_target_pa = load(1.3e5)
    for _ in range(25):
        ctl.update(_obs(map_pa=sp.map_pa, load_pa=load(sp.map_pa)))
    assert sp.map_pa == pytest.approx(1.3e5, rel=1e-6)
    assert sp.boosted and act.a_throttle_m2 == 2e-3 and act.p_source_pa >= P_AMB
    # and back below ambient the source returns to ambient
    ctl.load_target_pa = 4e5
    for _ in range(25):
        ctl.update(_obs(map_pa=sp.map_pa, load_pa=load(sp.map_pa)))
    assert not sp.boosted and act.p_source_pa == P_AMB
    # a cycle without work gives no direction: the set-point holds
    m = sp.map_pa
    ctl.update(_obs(map_pa=m, load_pa=-1e4))
    assert sp.map_pa == m


def test_fuel_meets_a_reachable_load_and_stops_at_the_afr_band_otherwise():
    m_air, afr, band = 4e-4, 14.5, 1.25

    def load(mf):                          # NMEP linear in the fuel burned
        return 1.5e10 * mf

    act = Actuators(a_throttle_m2=1e-3, p_source_pa=P_AMB, a_restriction_m2=1e-3, m_fuel_kg=m_air / afr)
    ctl = FuelController(act, afr, 4.0e5, relax=0.7, afr_band=band)
    for _ in range(40):
        ctl.update(_obs(m_air_kg=m_air, load_pa=load(act.m_fuel_kg)))
    assert ctl.on_load
    assert act.m_fuel_kg == pytest.approx(4.0e5 / 1.5e10, rel=1e-6)
    # 6 bar needs AFR 10, richer than afr / band = 11.6: fuel stops exactly at the band
    ctl.load_target_pa = 6.0e5
    for _ in range(40):
        ctl.update(_obs(m_air_kg=m_air, load_pa=load(act.m_fuel_kg)))
    assert act.m_fuel_kg == m_air / (afr / band)


def test_fuel_follows_the_air_without_a_load_target_or_without_work():
    act = Actuators(a_throttle_m2=1e-3, p_source_pa=P_AMB, a_restriction_m2=1e-3, m_fuel_kg=1e-5)
    ctl = FuelController(act, 14.5, None, relax=0.7, afr_band=1.25)
    ctl.update(_obs(m_air_kg=4e-4))
    assert act.m_fuel_kg == 4e-4 / 14.5 and not ctl.on_load
    ctl = FuelController(act, 14.5, 4e5, relax=0.7, afr_band=1.25)
    ctl.update(_obs(m_air_kg=3e-4, load_pa=0.0))              # misfire: no load to steer on
    assert act.m_fuel_kg == 3e-4 / 14.5 and not ctl.on_load
    ctl.update(_obs(m_air_kg=1e-4, valid=False))              # start-up cycle: nothing moves
    assert act.m_fuel_kg == 3e-4 / 14.5


def _flux_exh(p: float) -> float:
    return orifice_mdot(p, 700.0, 290.0, 1.33, P_AMB, 1.0)


class ExhaustTankPlant:
    """Exhaust tank (volume v, 700 K) filled by the engine at m and emptied through a friction
    loss dp_fric and the restriction orifice to ambient. Explicit Euler within a cycle of 0.1 s."""

    def __init__(self, m_kg_s: float = 0.05, dp_fric_pa: float = 0.0, v_m3: float = 3e-3) -> None:
        self.m, self.dp_fric, self.c = m_kg_s, dp_fric_pa, v_m3 / (290.0 * 700.0)
        self.p = 1.1e5

    def steady_pexh_pa(self, area_m2: float) -> float:
        """Exact steady state: the orifice passes m (bisection on the orifice equation)."""
        lo, hi = P_AMB, 10 * P_AMB
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if area_m2 * _flux_exh(mid) < self.m else (lo, mid)
        return 0.5 * (lo + hi) + self.dp_fric

    def cycle(self, area_m2: float, t_s: float = 0.1, n: int = 200) -> CycleObservation:
        dt = t_s / n
        snk = p_int = 0.0
        for _ in range(n):
            f = area_m2 * _flux_exh(max(self.p - self.dp_fric, P_AMB))
            self.p += (self.m - f) * dt / self.c
            snk += f * dt
            p_int += self.p * dt
        return _obs(cycle_time_s=t_s, pexh_pa=p_int / t_s, source_sum_kg=self.m * t_s, sink_sum_kg=snk)


def _bp_run(target: float, a_max: float, dp_fric: float, n: int = 60):
    plant = ExhaustTankPlant(dp_fric_pa=dp_fric)
    act = Actuators(a_throttle_m2=1e-3, p_source_pa=P_AMB, a_restriction_m2=0.3 * a_max, m_fuel_kg=2e-5)
    ctl = BackPressureController(act, target, P_AMB, a_max, relax=0.7)
    for _ in range(n):
        obs = plant.cycle(act.a_restriction_m2)
        ctl.update(obs)
    return act, ctl, obs.pexh_pa, plant


@pytest.mark.parametrize("target", [1.1e5, 1.3e5, 1.6e5])
def test_back_pressure_reaches_a_reachable_target(target):
    act, ctl, p, plant = _bp_run(target, a_max=3e-3, dp_fric=0.0)
    assert p == pytest.approx(target, abs=50.0)
    assert plant.steady_pexh_pa(act.a_restriction_m2) == pytest.approx(target, abs=50.0)
    assert not ctl.floor and ctl.reason(p, 500.0) == ""


def test_back_pressure_below_the_open_exhaust_ends_wide_open_with_a_reason():
    a_max = 3e-3
    p_open = ExhaustTankPlant(dp_fric_pa=4e3).steady_pexh_pa(a_max)   # friction keeps the open exhaust up
    act, ctl, p, _ = _bp_run(p_open - 3e3, a_max=a_max, dp_fric=4e3)
    assert act.a_restriction_m2 == a_max and ctl.floor
    assert p == pytest.approx(p_open, abs=50.0)
    assert "below the back pressure of the fully open exhaust" in ctl.reason(p, 500.0)
    # at or below ambient there is no flow to set: wide open at once
    act, ctl, p, _ = _bp_run(P_AMB, a_max=a_max, dp_fric=4e3, n=1)
    assert act.a_restriction_m2 == a_max and ctl.floor


def test_back_pressure_holds_on_a_cycle_without_net_delivery():
    act = Actuators(a_throttle_m2=1e-3, p_source_pa=P_AMB, a_restriction_m2=1e-3, m_fuel_kg=2e-5)
    ctl = BackPressureController(act, 1.3e5, P_AMB, 3e-3, relax=0.7)
    ctl.update(_obs(pexh_pa=1.2e5, source_sum_kg=1e-4, blowby_sum_kg=2e-4, sink_sum_kg=1e-3))
    assert act.a_restriction_m2 == 1e-3


def test_map_ramp_decays_from_the_start_and_jumps_to_the_target():
    ramp = MapRamp(start_pa=0.95e5, final_pa=0.4e5, ramp_cycles=4.0, map_tol_pa=500.0)
    sps = [ramp.setpoint(i) for i in range(10)]
    assert sps[0] == 0.95e5
    assert all(b < a for a, b in zip(sps, sps[1:6]))
    n_cut = math.ceil(-4.0 * math.log(RAMP_CUT) + 1e-12)       # first cycle with exp(-i/4) < RAMP_CUT
    assert sps[n_cut - 1] > 0.4e5 and all(s == 0.4e5 for s in sps[n_cut:])
    # a span smaller than 0.2 map_tol is no ramp at all
    assert MapRamp(0.4e5 + 50.0, 0.4e5, 4.0, 500.0).setpoint(0) == 0.4e5


def test_map_ramp_ends_at_the_first_valid_cycle_that_does_work():
    ramp = MapRamp(start_pa=0.95e5, final_pa=0.4e5, ramp_cycles=4.0, map_tol_pa=500.0)
    first = ramp.setpoint(1)
    # neither a start-up (invalid) cycle nor a valid one without work ends the ramp
    assert not ramp.note_cycle(False, 5e5) and not ramp.note_cycle(True, -2e4) and not ramp.note_cycle(True, 0.0)
    assert ramp.setpoint(1) == first > 0.4e5
    assert ramp.note_cycle(True, 3e5)          # the first firing cycle ends it, once
    assert not ramp.note_cycle(True, 3e5)
    assert all(ramp.setpoint(i) == 0.4e5 for i in range(6))
    # without end_on_firing the exponential ramp runs to its cut whatever the cycles do
    slow = MapRamp(0.95e5, 0.4e5, 4.0, 500.0, end_on_firing=False)
    assert not slow.note_cycle(True, 3e5) and slow.setpoint(1) == first
