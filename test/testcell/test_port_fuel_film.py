"""The test cell's port-fuel film (issue 13 item 2): port-injected fuel arrives as liquid at the
engine file's t_fuel_k; a wall-film share evaporates off the port wall (wall heat), the rest in
the gas (latent heat from the gas). References: the first law (the heat booked equals the
enthalpy the vapour gains), the NIST Antoine equation of iso-octane for the film's boiling
point, a hand value of the charge cooling per mg of fuel, h_fg + c_p,f dT, and the limits
(no film and no latent heat: vapour at t_fuel_k; direct injection untouched)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from residual_estimator_ros.physics import gas
from residual_estimator_ros.testcell import kernel as K
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import FuelInjection
from residual_estimator_ros.testcell.engine import MultiCylinderEngine
from residual_estimator_ros.testcell.gasmix import LIQUID_FUEL, mix_e_cv, tables_from_physics

T_FUEL_K = 300.0
H_FG, T_BOIL = LIQUID_FUEL["gasoline"]


def _pack():
    return tables_from_physics(14.6, "gasoline").pack()


def _h_vap(T: float, pack) -> float:
    par, R, cvt, et = pack
    e, _ = mix_e_cv(T, 0.0, 1.0, par, cvt, et)
    return e + R[1] * T


def _row(model: int, f_wall: float, h_fg: float, pack) -> np.ndarray:
    row = np.zeros(L.NCPAR)
    row[L.C_PF_MODEL] = model
    row[L.C_PF_WALL] = f_wall
    row[L.C_HFG] = h_fg
    row[L.C_TBOIL] = T_BOIL
    row[L.C_HFUEL] = _h_vap(T_FUEL_K, pack)
    return row


def _enthalpy(row, t_cell, p_cell, t_wall, pack):
    par, R, cvt, et = pack
    return K.port_fuel_enthalpy(row, t_cell, p_cell, t_wall, par, R, cvt, et)


def test_no_film_and_no_latent_heat_is_vapour_at_the_fuel_temperature():
    """Wall fraction 0 and h_fg 0: the source is the vapour at t_fuel_k (the 300 K variant)."""
    pack = _pack()
    h_in, h_gas, q = _enthalpy(_row(L.PortFuelModel.FILM, 0.0, 0.0, pack), 350.0, 6e4, 393.15, pack)
    assert h_in == h_gas == _h_vap(T_FUEL_K, pack) and q == 0.0


def test_cell_temperature_model_is_the_old_cell():
    pack = _pack()
    h_in, h_gas, q = _enthalpy(_row(L.PortFuelModel.CELL_TEMPERATURE, 0.5, H_FG, pack), 350.0, 6e4, 393.15, pack)
    assert h_in == h_gas == _h_vap(350.0, pack) and q == 0.0


def test_charge_cooling_per_mg_by_hand():
    """No film: against vapour at the cell's temperature the gas loses, per mg of fuel,
    h_fg + c_p,f (T_cell - T_fuel) (c_p,f of iso-octane vapour at the mean temperature, NASA)."""
    pack = _pack()
    t_cell = 350.0
    _, h_gas, _ = _enthalpy(_row(L.PortFuelModel.FILM, 0.0, H_FG, pack), t_cell, 6e4, 393.15, pack)
    cooling_j_per_mg = (_h_vap(t_cell, pack) - h_gas) * 1e-6
    cp_f = gas.cp_mass(0.5 * (t_cell + T_FUEL_K), np.array([0.0, 1.0, 0.0]), gas.build_stream_coeffs("gasoline", 14.6))
    hand = (H_FG + cp_f * (t_cell - T_FUEL_K)) * 1e-6
    assert cooling_j_per_mg == pytest.approx(hand, rel=2e-3)
    assert 0.38 < cooling_j_per_mg < 0.40       # 308 J/g latent + 1.67 J/(g K) x 50 K


def test_film_heat_is_the_enthalpy_the_vapour_gains():
    """All on the wall, wall below the boiling point: the vapour leaves at the wall temperature
    and the wall gives exactly h_v(T_wall) - (h_v(t_fuel) - h_fg)."""
    pack = _pack()
    t_wall = 340.0
    h_in, h_gas, q = _enthalpy(_row(L.PortFuelModel.FILM, 1.0, H_FG, pack), 320.0, 1.0e5, t_wall, pack)
    assert h_in == pytest.approx(_h_vap(T_FUEL_K, pack) - H_FG, rel=1e-15)
    assert h_gas == pytest.approx(_h_vap(t_wall, pack), rel=1e-12)
    assert q == pytest.approx(h_gas - h_in, rel=1e-12)
    # half on the wall: half the heat
    _, _, q_half = _enthalpy(_row(L.PortFuelModel.FILM, 0.5, H_FG, pack), 320.0, 1.0e5, t_wall, pack)
    assert q_half == pytest.approx(0.5 * q, rel=1e-12)


@pytest.mark.parametrize("p_pa", [40e3, 60e3, 101325.0])
def test_film_boils_at_the_fuel_saturation_temperature(p_pa):
    """A wall above the boiling point: the film sits at the saturation temperature, within 3 K of
    the NIST Antoine equation of 2,2,4-trimethylpentane (log10 p/bar = 3.93679 - 1257.84 /
    (T - 52.415), 297-373 K)."""
    t_antoine = 1257.84 / (3.93679 - math.log10(p_pa / 1e5)) + 52.415
    r_f = _pack()[1][1]
    t_film = K.film_temperature_k(393.15, p_pa, T_BOIL, H_FG, r_f)
    assert abs(t_film - t_antoine) < 3.0, (t_film, t_antoine)
    assert K.film_temperature_k(330.0, p_pa, T_BOIL, H_FG, r_f) == 330.0


def _cell(engine: str, truth: str | None, **fuel) -> MultiCylinderEngine:
    cell = MultiCylinderEngine.from_config(engine, truth=truth)
    if fuel:
        cell.cell = dataclasses.replace(cell.cell, fuel_injection=dataclasses.replace(cell.cell.fuel_injection, **fuel))
    return cell


def _scale_j(c) -> float:
    return abs(c.energy_in_j) + abs(c.energy_out_j) + abs(c.work_j) + abs(c.heat_to_gas_j)


def test_film_is_booked_in_the_whole_engine_energy_balance():
    """GM case 8, the shipped film model: the balance closes, the fuel brings liquid enthalpy
    and the port wall gives the film heat (0 < film heat < what heating all of it to the
    wall's temperature would take)."""
    cell = _cell("gm42_l6", "independent")
    assert cell.cell.fuel_injection.port_fuel_model == "film"
    r = cell.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=3)
    c = r.last
    assert abs(c.energy_balance_error_j) <= 1e-10 * _scale_j(c)
    pack = cell.gpack
    m_fuel = cell.eacc[L.E_FUEL]
    assert c.fuel_energy_in_j == pytest.approx(m_fuel * (_h_vap(T_FUEL_K, pack) - H_FG), rel=1e-9)
    fw = cell.cell.fuel_injection.wall_film_fraction
    q_max = fw * m_fuel * (_h_vap(393.15, pack) - _h_vap(T_FUEL_K, pack) + H_FG)
    assert 0.5 * q_max < c.film_heat_j <= q_max * (1 + 1e-9), (c.film_heat_j, q_max)


def test_film_model_cools_the_charge_against_the_old_cell():
    """Same cycles, old cell vs film: the balance closes on both, and the film's charge at IVC
    is colder (the latent heat of the gas-borne share)."""
    res = {}
    for model in ("cell_temperature", "film"):
        cell = _cell("gm42_l6", "shared", port_fuel_model=model)
        c = cell.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=3).last
        assert abs(c.energy_balance_error_j) <= 1e-10 * _scale_j(c)
        res[model] = c
    assert res["cell_temperature"].film_heat_j == 0.0
    assert np.all(res["film"].t_ivc_k < res["cell_temperature"].t_ivc_k)


def test_direct_injection_is_not_touched():
    """Diesel (injection: di), a development-set point: the port-fuel switch changes nothing,
    bit for bit, and no film heat is booked."""
    cases = load_cases("diesel05_sc", "config/devsets/diesel05_sc.yaml")
    out = []
    for model in ("cell_temperature", "film"):
        cell = _cell("diesel05_sc", None, port_fuel_model=model)
        out.append(cell.run_to_convergence(cases["DD1"], max_cycles=2).last)
    a, b = out
    assert a.film_heat_j == b.film_heat_j == 0.0
    for f in ("rgf", "t_ivc_k", "p_ivc_pa", "m_trap_kg", "nmep_pa"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.energy_in_j == b.energy_in_j


def test_config_rejects_an_unknown_model_and_a_bad_fraction():
    with pytest.raises(ValueError):
        FuelInjection(port_fuel_model="vapour")
    with pytest.raises(ValueError):
        FuelInjection(wall_film_fraction=1.5)
