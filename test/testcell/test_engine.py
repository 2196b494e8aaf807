"""Multi-cylinder test cell: conservation, controllers, wave action, grid convergence, RGF trends.

References are independent of the code under test: mass conservation, grid
refinement, the physical trends of docs/method.md section 3, and exact identities of
the CO2 method (docs/method.md section 5).
"""

from __future__ import annotations

import numpy as np
import pytest

from residual_estimator_ros.testcell.cases import OperatingPoint, load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine
from residual_estimator_ros.testcell.sensors import SensorConfig, TestCellRecord


@pytest.fixture(scope="module")
def gm():
    return MultiCylinderEngine.from_config("gm42_l6")


@pytest.fixture(scope="module")
def case6(gm):
    op = load_cases("gm42_l6")["6"]
    return op, gm.run_to_convergence(op)


def _sc_run(map_bar, ivo, evc, dx=None, rpm=1400.0):
    cell = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True, dx_m=dx)
    op = OperatingPoint(name="t", rpm=rpm, map_pa=map_bar * 1e5, ivo_deg=ivo, evc_deg=evc, afr=14.5)
    r = cell.run_to_convergence(op, max_cycles=60)
    assert r.converged, r.convergence
    return r


@pytest.fixture(scope="module")
def sc_base():
    return _sc_run(0.7, 330.0, 390.0)


def test_case6_converges_and_meets_map(case6):
    op, r = case6
    assert r.converged, r.convergence
    assert abs(r.last.map_pa - op.map_pa) <= 500.0
    # plausibility of a high-load, low-overlap point (engine-engineer ranges)
    assert 0.02 < r.rgf_true < 0.12
    assert 7e5 < np.mean(r.last.nmep_pa) < 13e5
    assert 0.02 < r.last.airflow_kg_s < 0.08
    # cylinders see the same conditions (identical runners, symmetric firing)
    assert np.ptp(r.last.rgf) < 0.01


def test_whole_engine_mass_balance(case6):
    _, r = case6
    L = r.last
    # converged cycle: what enters (air + fuel) leaves (tailpipe + blowby) within 0.1 %
    assert abs(L.mass_in_kg - L.mass_out_kg) / L.mass_in_kg < 1e-3, r.convergence
    # and the balance including the storage change closes to round-off (conservative scheme)
    assert abs(L.mass_in_kg - L.mass_out_kg - L.storage_change_kg) / L.mass_in_kg < 1e-9


def test_nmep_controller_by_fuel(gm, case6):
    op, r0 = case6
    # a target 5 % below the stoichiometric NMEP: reachable by leaning within the AFR band
    target = 0.95 * float(np.mean(r0.last.nmep_pa))
    r = gm.run_to_convergence(op.with_(nmep_pa=target), warm=True, nmep_control="fuel", max_cycles=30)
    assert r.converged, r.convergence
    assert abs(np.mean(r.last.nmep_pa) / target - 1.0) <= 0.01
    assert abs(r.last.map_pa - op.map_pa) <= 500.0
    afr = r.last.airflow_kg_s / r.last.fuel_flow_kg_s
    assert 14.6 < afr < 17.5


def test_record_perfect_sensors_and_co2_identity(gm, case6):
    op, r = case6
    rec = gm.record(op, n_cycles=2, sensors=SensorConfig.perfect(0.5), run=r)
    a = rec.arrays
    assert a["pressure_pa"].shape == (2, 6, 1440)
    # perfect piezo: absolute pressure, peak near combustion and equal to the simulated trace
    assert np.all(a["pressure_offset_pa"] == 0.0)
    assert a["pressure_pa"].max() > 3e6
    # CO2 method identity (docs/method.md §5): RGF = CO2_cyl/CO2_exh * W_exh/W_cyl with W from composition
    R = gm.gpack[1]
    w = 8314.462618 / R
    m = np.stack([a["m_air_kg"], a["m_fuel_kg"], a["m_resid_kg"]], axis=-1)
    n = (m / w).sum(axis=-1)
    w_cyl = m.sum(axis=-1) / n
    rgf_co2 = a["co2_cyl"] / a["co2_exh"][:, None] * w[2] / w_cyl
    # exhaust sample is tailpipe gas: burned gas plus a little short-circuited charge
    assert np.allclose(rgf_co2, a["rgf_true_per_cyl"], rtol=0.02)
    # thermocouple reads below the mean gas temperature (radiation, conduction) but plausibly
    assert 650.0 < a["t_exh_tc_k"].mean() < 1200.0


def test_record_with_sensor_errors_roundtrips(gm, case6, tmp_path):
    op, r = case6
    sens = SensorConfig(resolution_deg=1.0, seed=3)
    rec = gm.record(op, n_cycles=1, sensors=sens, run=r)
    p = rec.save(tmp_path / "rec.npz")
    back = TestCellRecord.load(p)
    assert back.case == "6" and back.n_cylinders == 6 and back.theta_step_deg == 1.0
    for k, v in rec.arrays.items():
        np.testing.assert_array_equal(back.arrays[k], v)
    # the piezo trace is relative: offset and gain errors present and recorded as truth
    assert np.any(np.abs(back.pressure_offset_pa) > 100.0)
    assert not np.allclose(back.pressure_gain, 1.0)
    assert back.theta_deg()[0] == -360.0


def test_intake_runner_pulsations_case8(gm):
    op = load_cases("gm42_l6")["8"]
    cell = MultiCylinderEngine.from_config("gm42_l6")
    r = cell.run_to_convergence(op, max_cycles=12)
    pip = r.traces["p_int_port_pa"]
    pcyl = r.traces["p_pa"]
    ptp = np.ptp(pip, axis=1)
    # wave action: the port pressure swings by kPa, not by Pa (constant-pressure boundary)
    # and not by bar (part load, 0.9 bar MAP)
    assert np.all(ptp > 3e3) and np.all(ptp < 50e3), ptp
    # the plenum-mean MAP differs from the port pressure seen at IVC (pulsation effect)
    spec = np.abs(np.fft.rfft(pip[0] - pip[0].mean()))
    assert np.argmax(spec[1:60]) + 1 >= 2   # energy above the cycle frequency: waves, not drift
    assert pcyl.max() > 1.0e6


@pytest.mark.slow
def test_grid_halving_at_default_grid(sc_base):
    fine = _sc_run(0.7, 330.0, 390.0, dx=0.0125)
    assert abs(fine.rgf_true - sc_base.rgf_true) < 0.002
    assert abs(fine.last.airflow_kg_s / sc_base.last.airflow_kg_s - 1.0) < 0.005


def test_diesel_controllers_reach_boost_backpressure_and_gimep():
    cell = MultiCylinderEngine.from_config("diesel05_sc")
    op = load_cases("diesel05_sc")["D7"]
    r = cell.run_to_convergence(op, max_cycles=60)
    assert r.converged, r.convergence
    assert abs(r.last.map_pa - op.map_pa) <= 500.0
    assert abs(r.last.pexh_pa - op.pexh_pa) <= 500.0
    assert abs(np.mean(r.last.gimep_pa) / op.gimep_pa - 1.0) <= 0.01
    # direct injection: the trapped charge holds only the unburned 2 % of re-breathed fuel,
    # so the two RGF definitions of docs/method.md §5 nearly coincide
    assert np.all(r.last.m_fuel_kg < 1e-3 * r.last.m_trap_kg)
    assert np.allclose(r.last.rgf, r.last.rgf_no_fuel, rtol=1e-3)
    # exhaust cam advanced 64 deg and P_exh 1.6 > P_int 1.1 bar: high residual (docs/method.md §3: up to ~60 %)
    assert 0.25 < r.rgf_true < 0.8


def test_rgf_trends_overlap_and_map(sc_base):
    more_overlap = _sc_run(0.7, 330.0, 430.0)
    lower_map = _sc_run(0.5, 330.0, 390.0)
    assert more_overlap.rgf_true > sc_base.rgf_true + 0.02
    assert lower_map.rgf_true > sc_base.rgf_true + 0.01


def test_rgf_trend_negative_valve_overlap():
    short = _sc_run(0.5, 380.0, 370.0, rpm=1200.0)
    long = _sc_run(0.5, 420.0, 350.0, rpm=1200.0)
    assert long.rgf_true > short.rgf_true + 0.02


def test_bad_operating_point_is_rejected():
    with pytest.raises(ValueError):
        OperatingPoint(name="x", rpm=1400, map_pa=0.9)      # bar given as Pa
    with pytest.raises(ValueError):
        OperatingPoint(name="x", rpm=-1)
    cell = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
    with pytest.raises(ValueError):
        cell.run_to_convergence(OperatingPoint(name="x", rpm=1400, ivo_deg=100.0, evc_deg=600.0))
