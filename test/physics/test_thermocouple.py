"""Thermocouple model against an independent steady-state energy balance."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from residual_estimator_ros.physics.engine_config import ThermocoupleSpec
from residual_estimator_ros.physics.thermocouple import SIGMA, plug_flow_probe_gas, thermocouple_reading


def _steady_reference(tg, u, rho, cp, tw, s: ThermocoupleSpec) -> float:
    mu = 1.716e-5 * (tg / 273.15) ** 0.7
    pr = 0.7
    k = mu * cp / pr
    re = rho * u * s.bead_diameter_m / mu
    h = (2 + (0.4 * re ** 0.5 + 0.06 * re ** (2 / 3)) * pr ** 0.4) * k / s.bead_diameter_m
    a = np.pi * s.bead_diameter_m ** 2
    rew = rho * u * s.wire_diameter_m / mu
    hw = (0.3 + 0.62 * rew ** 0.5 * pr ** (1 / 3) / (1 + (0.4 / pr) ** (2 / 3)) ** 0.25) * k / s.wire_diameter_m
    aw, pw = np.pi * s.wire_diameter_m ** 2 / 4, np.pi * s.wire_diameter_m
    m = np.sqrt(hw * pw / (s.wire_conductivity_w_mk * aw))
    g = np.sqrt(hw * pw * s.wire_conductivity_w_mk * aw)
    ml = m * s.immersion_length_m

    def f(T):
        cond = 2 * g * ((T - tg) * np.cosh(ml) - (tw - tg)) / np.sinh(ml)
        return h * a * (tg - T) - s.emissivity * SIGMA * a * (T ** 4 - tw ** 4) - cond

    return brentq(f, tw, tg)


def test_steady_gas_reads_energy_balance_root():
    s = ThermocoupleSpec()
    n = 1441
    tg, u, rho, cp, tw = 900.0, 40.0, 0.4, 1150.0, 650.0
    r = thermocouple_reading(6e-5, np.full(n, tg), np.full(n, u), np.full(n, rho), np.full(n, cp), tw, s)
    ref = _steady_reference(tg, u, rho, cp, tw, s)
    assert r == pytest.approx(ref, abs=0.05)
    assert tw < r < tg - 5.0          # radiation and conduction losses read low


def test_no_losses_reads_gas_and_damps_pulsation():
    s = dataclasses.replace(ThermocoupleSpec(), emissivity=0.0, wire_conductivity_w_mk=1e-6)
    n = 1441
    t = np.linspace(0.0, 1.0, n)
    tg = 900.0 + 150.0 * np.sin(2 * np.pi * t)
    r = thermocouple_reading(1.0 / (n - 1) * 0.0857, tg, np.full(n, 30.0), np.full(n, 0.4), np.full(n, 1150.0),
                             600.0, s)
    # a bead seconds slow averages the cycle: without losses it reads the
    # h-weighted mean gas temperature <h Tg>/<h> (h rises with T here)
    mu = 1.716e-5 * (tg / 273.15) ** 0.7
    k = mu * 1150.0 / 0.7
    re = 0.4 * 30.0 * 1.5e-3 / mu
    h = (2 + (0.4 * re ** 0.5 + 0.06 * re ** (2 / 3)) * 0.7 ** 0.4) * k
    assert r == pytest.approx(np.sum(h * tg) / np.sum(h), abs=0.3)
    assert abs(r - 900.0) < 10.0


# ---------------------------------------------------------------- gas at a probe downstream of the valve
def _probe(md, tin, h, tw=650.0, t_far=800.0, x=0.10, d=0.04, pr=350.0, cp=1150.0, dt=1e-4, n_cycles=3):
    n = md.size
    return plug_flow_probe_gas(md, tin, np.full(n, pr), np.full(n, cp), np.full(n, h), tw, t_far, d, x, dt,
                               n_cycles=n_cycles)


def test_probe_steady_flow_matches_the_heat_exchanger_closed_form():
    """Steady plug flow through a pipe at wall temperature T_w: T(x) = T_w + (T_in - T_w)
    exp(-h pi d x / (mdot cp)), independent of the gas density (textbook NTU result)."""
    n, mdot, tin, tw, h, d, x, cp = 4000, 0.02, 1100.0, 650.0, 150.0, 0.04, 0.10, 1150.0
    t = _probe(np.full(n, -mdot), np.full(n, tin), h, tw=tw, d=d, x=x, cp=cp)
    ref = tw + (tin - tw) * np.exp(-h * np.pi * d * x / (mdot * cp))
    assert t[-1] == pytest.approx(ref, abs=0.5)
    assert tin - t[-1] > 5.0                     # the case does cool: the check is not trivial


def test_probe_sees_a_temperature_step_after_the_column_in_front_of_it():
    """No wall heat: a step in the inflow temperature reaches the probe once the mass that fills
    the pipe volume up to the probe at the new temperature has entered (transport delay)."""
    n, mdot, dt, pr, d, x = 2000, 0.01, 1e-4, 350.0, 0.04, 0.10
    tin = np.where(np.arange(n) < 1000, 700.0, 1200.0)
    t = _probe(np.full(n, -mdot), tin, 0.0, pr=pr, d=d, x=x, dt=dt, n_cycles=1)
    v_probe = 0.25 * np.pi * d * d * x
    delay_steps = v_probe * pr / 1200.0 / (mdot * dt)
    first_hot = int(np.argmax(t > 1000.0))
    assert t[999] == pytest.approx(700.0)
    assert abs(first_hot - (1000 + delay_steps)) <= 2
    assert delay_steps > 20                      # a real delay at this resolution


def test_probe_backflow_draws_the_column_back_past_it():
    """No wall heat: gas pushed out and drawn back by the same mass passes the probe again in
    reverse order, so the probe's history is symmetric; drawn back beyond what was pushed out,
    the column is the far field's gas."""
    n, mdot = 2000, 0.001                        # 0.1 g out: about 2.5 probe volumes of column
    md = np.where(np.arange(n) < n // 2, -mdot, mdot)
    tin = np.linspace(700.0, 1200.0, n)
    t = _probe(md, tin, 0.0, t_far=800.0, n_cycles=1)
    assert t[n // 2 - 200] == pytest.approx(t[n // 2 + 199], abs=1.0)
    assert t[-1] == pytest.approx(800.0)


def test_probe_bad_inputs_are_refused():
    n = 10
    with pytest.raises(ValueError, match="shape"):
        plug_flow_probe_gas(np.zeros(n), np.full(n - 1, 900.0), np.full(n, 350.0), np.full(n, 1150.0),
                            np.zeros(n), 650.0, 800.0, 0.04, 0.1, 1e-4)
    with pytest.raises(ValueError, match="positive"):
        plug_flow_probe_gas(np.zeros(n), np.full(n, 900.0), np.full(n, 350.0), np.full(n, 1150.0),
                            np.zeros(n), 650.0, 800.0, 0.04, 0.0, 1e-4)


def test_probe_position_must_be_positive():
    with pytest.raises(ValueError, match="from_valve_m"):
        ThermocoupleSpec(from_valve_m=-0.1)
    assert ThermocoupleSpec(from_valve_m=0.1).from_valve_m == 0.1
