"""The core's port-fuel model (physics/port_fuel.py): energy, limits, a hand-computed charge
cooling, the saturation cap, the engine-file key, direct injection unchanged, and the shared
truth handed the engine file's wall-film fraction.

References independent of the code: textbook cp of air (1007 J/kg/K at 300-320 K, Incropera
Table A.4) and iso-octane vapour (188.9 J/mol/K at 298 K, NIST Chemistry WebBook: 1654 J/kg/K),
NIST's Antoine equation of iso-octane for its vapour pressure.
"""

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from residual_estimator_ros.estimate.uncertainty import default_sigmas
from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.gas import AIR, FUEL, GasModel, cp_mass, h_mass, stream_h
from residual_estimator_ros.physics.port_fuel import (LATENT_HEAT, film_temperature_k, fresh_charge,
                                                      saturation_temperature_k)
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim, _fresh_y
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

AFR = 15.12


@pytest.fixture(scope="module")
def gas():
    return GasModel.build("gasoline", AFR)


def _y(egr: float = 0.0) -> np.ndarray:
    return np.array([(1 - egr) * AFR / (1 + AFR), (1 - egr) / (1 + AFR), egr])


def test_limit_all_wall_film_at_fuel_temperature_is_vapour_at_t_fuel(gas):
    """f_w = 1, wall at the fuel temperature, no latent heat: the fuel is vapour at t_fuel."""
    y = _y(0.05)
    fc = fresh_charge(y, 320.0, gas.C, fuel="gasoline", t_fuel_k=300.0, wall_film_fraction=1.0,
                      t_wall_port_k=300.0, p_pa=0.9e5, h_fg_j_kg=0.0)
    ref = (y[AIR] * stream_h(320.0, gas.C, AIR) + y[2] * stream_h(320.0, gas.C, 2)
           + y[FUEL] * stream_h(300.0, gas.C, FUEL))
    assert fc.h_j_kg == pytest.approx(ref, abs=1e-9)
    assert h_mass(fc.t_k, y, gas.C) == pytest.approx(fc.h_j_kg, abs=1e-3)
    # a little colder than the air, the fuel came at 300 K: dT = y_f cp_f 20 K / cp_mix, about 1.9 K
    assert 320.0 - fc.t_k == pytest.approx(y[FUEL] * 1654.0 * 20.0 / fc.cp_j_kgk, rel=0.05)


def test_limit_no_latent_heat_fuel_at_air_temperature_is_the_old_charge(gas):
    """f_w = 0, no latent heat, fuel at the air temperature: today's h_mass(t_int, y)."""
    y = _y()
    fc = fresh_charge(y, 310.0, gas.C, fuel="gasoline", t_fuel_k=310.0, wall_film_fraction=0.0,
                      t_wall_port_k=393.0, p_pa=0.9e5, h_fg_j_kg=0.0)
    assert fc.h_j_kg == pytest.approx(h_mass(310.0, y, gas.C), abs=1e-9)
    assert fc.t_k == pytest.approx(310.0, abs=1e-6)
    assert fc.cp_j_kgk == pytest.approx(cp_mass(310.0, y, gas.C), rel=1e-9)
    assert fc.q_film_j_kg == 0.0


def test_charge_cooling_by_hand(gas):
    """No wall film: the air gives the fuel its latent heat and warms it from 300 to 320 K.
    Hand: dT = y_f (h_fg + cp_f (T_int - T_fuel)) / cp_mix, textbook cp: about 20 K."""
    y = _y()
    t_int, t_fuel = 320.0, 300.0
    fc = fresh_charge(y, t_int, gas.C, fuel="gasoline", t_fuel_k=t_fuel, wall_film_fraction=0.0,
                      t_wall_port_k=393.0, p_pa=0.9e5)
    cp_air, cp_fuel = 1007.0, 1654.0
    cp_mix = y[AIR] * cp_air + y[FUEL] * cp_fuel
    dt_hand = y[FUEL] * (3.08e5 + cp_fuel * (t_int - t_fuel)) / cp_mix
    assert 19.0 < dt_hand < 21.0
    assert t_int - fc.t_k == pytest.approx(dt_hand, rel=0.02)


def test_energy_of_the_mix_and_the_wall_heat(gas):
    """h_fresh = air's enthalpy + the liquid's + the wall's heat; the wall share's heat is what
    takes it from liquid at t_fuel to vapour at the film temperature, and halves with f_w."""
    y = _y()
    kw = dict(fuel="gasoline", t_fuel_k=300.0, t_wall_port_k=393.15, p_pa=0.9e5)
    a = fresh_charge(y, 315.0, gas.C, wall_film_fraction=0.5, **kw)
    b = fresh_charge(y, 315.0, gas.C, wall_film_fraction=1.0, **kw)
    h_l = stream_h(300.0, gas.C, FUEL) - LATENT_HEAT["gasoline"][0]
    t_film = film_temperature_k("gasoline", 393.15, 0.9e5)
    assert a.h_j_kg == pytest.approx(y[AIR] * stream_h(315.0, gas.C, AIR) + y[FUEL] * h_l + a.q_film_j_kg,
                                     abs=1e-6)
    assert b.q_film_j_kg == pytest.approx(y[FUEL] * (stream_h(t_film, gas.C, FUEL) - h_l), rel=1e-12)
    assert a.q_film_j_kg == pytest.approx(0.5 * b.q_film_j_kg, rel=1e-12)
    assert h_mass(a.t_k, y, gas.C) == pytest.approx(a.h_j_kg, abs=1e-3)
    assert fc_between(a.t_k, 295.0, 315.0) and b.t_k > a.t_k


def fc_between(t: float, lo: float, hi: float) -> bool:
    return lo < t < hi


def test_saturation_cap_against_antoine():
    """Clausius-Clapeyron from the boiling point within 3 K of NIST's Antoine equation of iso-octane
    (log10 p/bar = 3.93679 - 1257.84 / (T - 52.415), 297-373 K); the film takes the wall's
    temperature below it."""
    for p in (40e3, 60e3, 90e3):
        t_antoine = 1257.84 / (3.93679 - math.log10(p / 1e5)) + 52.415
        assert saturation_temperature_k("gasoline", p) == pytest.approx(t_antoine, abs=3.0)
    assert saturation_temperature_k("gasoline", 101325.0) == pytest.approx(372.4, abs=1e-9)
    assert film_temperature_k("gasoline", 393.15, 0.9e5) < 372.4
    assert film_temperature_k("gasoline", 330.0, 0.9e5) == 330.0


def test_sim_uses_the_cooled_charge(engine):
    """The GM's core with the film model (the engine file's default since session 10): the boundary
    state is the mix's (colder than t_int); manifold_vapour's the manifold's."""
    assert engine.port_fuel_model == "film" and engine.port_wall_film_fraction == 0.5
    sim = SingleCylinderSim(dataclasses.replace(engine, port_fuel_model="film"), step_deg=1.0)
    inp = sim._resolve(sim.default_inputs(rpm=1400, p_int_pa=0.9e5, t_int_k=310.0))
    assert inp.port_fuel_model == "film" and inp.wall_film_fraction == 0.5
    g = sim.gas(inp.fuel, inp.afr)
    _, _, info = sim._setup(inp)
    st = sim._cold_state(inp, g, info)
    par = sim._params(inp, g, info, st)
    old = sim._params(dataclasses.replace(inp, port_fuel_model="manifold_vapour"), g, info, st)
    y = _fresh_y(inp)
    assert old[K.Q_TINT] == 310.0 and old[K.Q_HFRESH] == h_mass(310.0, y, g.C)
    assert 295.0 < par[K.Q_TINT] < 309.0
    assert h_mass(par[K.Q_TINT], y, g.C) == pytest.approx(par[K.Q_HFRESH], abs=1e-3)
    # the wall's heat to the film, booked: per kg of fuel f_w (h_v(T_film) - h_l), on the fuel drawn
    r = sim.run(inp, max_cycles=2)
    t_film = film_temperature_k("gasoline", inp.t_wall_int_port_k, inp.p_int_pa)
    q_kg = 0.5 * (stream_h(t_film, g.C, FUEL) - stream_h(300.0, g.C, FUEL) + LATENT_HEAT["gasoline"][0])
    m_fuel_in = r.fuel_flow_kg_s * 120.0 / inp.rpm
    assert r.balance["q_port_film_j"] == pytest.approx(m_fuel_in * q_kg, rel=1e-9)
    assert 0.15 < q_kg * 1e-6 < 0.25     # J per mg of fuel (the test cell books 0.18-0.19 at GM 8)


def test_direct_injection_unchanged():
    """The diesel (direct injection): the film fields change nothing, bit for bit, and it has
    no wall-film input uncertainty."""
    eng = load_engine("diesel05_sc")
    assert eng.injection == "di" and eng.port_wall_film_fraction is None
    sim = SingleCylinderSim(eng, step_deg=1.0)
    inp = sim._resolve(sim.default_inputs(rpm=1500, p_int_pa=1.2e5, t_int_k=320.0))
    g = sim.gas(inp.fuel, inp.afr)
    _, _, info = sim._setup(inp)
    st = sim._cold_state(inp, g, info)
    par = sim._params(inp, g, info, st)
    par2 = sim._params(dataclasses.replace(inp, port_fuel_model="film", wall_film_fraction=0.9), g, info, st)
    assert np.array_equal(par, par2)
    y = _fresh_y(inp)
    assert par[K.Q_TINT] == 320.0 and par[K.Q_HFRESH] == h_mass(320.0, y, g.C)
    r1 = sim.run(inp, max_cycles=2)
    r2 = sim.run(dataclasses.replace(inp, wall_film_fraction=0.9), max_cycles=2)
    assert r1.rgf == r2.rgf and r1.t_ivc_k == r2.t_ivc_k and np.array_equal(r1.p_pa, r2.p_pa)
    assert r1.balance["q_port_film_j"] == 0.0
    assert "wall_film_fraction" not in default_sigmas("cylinder-pressure", eng)
    gm = load_engine("gm42_l6")
    assert default_sigmas("cylinder-pressure", gm)["wall_film_fraction"] == 0.17     # the default: the film
    vapour = dataclasses.replace(gm, port_fuel_model="manifold_vapour")
    assert "wall_film_fraction" not in default_sigmas("cylinder-pressure", vapour)


def _engine_file(tmp_path: Path, name: str, edit) -> Path:
    d = yaml.safe_load((config_dir() / "engines" / f"{name}.yaml").read_text())
    edit(d)
    p = tmp_path / f"{name}_edit.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_engine_file_key_accepted(tmp_path):
    e = load_engine(_engine_file(tmp_path, "gm42_l6",
                                 lambda d: d["port_fuel"].update(model="film", wall_film_fraction=0.3)))
    assert e.port_wall_film_fraction == 0.3 and e.port_fuel_model == "film"
    assert default_sigmas("cylinder-pressure", e)["wall_film_fraction"] == 0.17
    e = load_engine(_engine_file(tmp_path, "gm42_l6", lambda d: d.pop("port_fuel")))
    assert e.port_wall_film_fraction == 0.5 and e.port_fuel_model == "manifold_vapour"   # absent
    assert "wall_film_fraction" not in default_sigmas("cylinder-pressure", e)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["port_fuel"].update(wall_film_fraction=1.5), "wall_film_fraction"),
    (lambda d: d["port_fuel"].update(wall_film_fraction=-0.1), "wall_film_fraction"),
    (lambda d: d["port_fuel"].update(wall_film_fraction="half"), "wall_film_fraction"),
    (lambda d: d["port_fuel"].update(wall_film_fraction=True), "wall_film_fraction"),
    (lambda d: d["port_fuel"].update(model="droplets"), "port_fuel.model"),
    (lambda d: d["port_fuel"].update(tau_s=0.2), "unknown key"),
    (lambda d: d.update(port_fuel=0.5), "mapping"),
])
def test_engine_file_key_refused(tmp_path, edit, match):
    with pytest.raises(ValueError, match=match):
        load_engine(_engine_file(tmp_path, "gm42_l6", edit))


def test_engine_file_key_refused_on_direct_injection(tmp_path):
    p = _engine_file(tmp_path, "diesel05_sc", lambda d: d.update(port_fuel={"wall_film_fraction": 0.5}))
    with pytest.raises(ValueError, match="port injection"):
        load_engine(p)


def test_shared_truth_takes_the_engine_files_fraction():
    """The test cell's shared truth runs the engine file's f_w, the independent truth its own."""
    eng = dataclasses.replace(load_engine("gm42_l6"), port_wall_film_fraction=0.3)
    fi = SimpleNamespace(wall_film_fraction=0.5)
    pick = MultiCylinderEngine._wall_film_fraction
    assert pick(SimpleNamespace(eng=eng, truth="shared"), fi) == 0.3
    assert pick(SimpleNamespace(eng=eng, truth="independent"), fi) == 0.5
    assert pick(SimpleNamespace(eng=load_engine("diesel05_sc"), truth="shared"), fi) == 0.5
