"""The core's plug-flow exhaust runner (SimInputs.exh_runner_cells > 1).

References independent of the code under test: the mixed exhaust pipe of the code before the
runner (pinned values of a run of that code), the cycle's mass and first-law balances of the
exhaust stores from the flow accumulators, and the wall-temperature limit of strong cooling.
"""

import dataclasses

import pytest
import yaml

from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SimInputs, SingleCylinderSim

# the GM's exhaust runner, valve to collector (0.45 m, 36 -> 40 mm), m^3
V_RUNNER_M3 = 0.511e-3
# an overlap point with exhaust re-breathing (EIVC + DICP-like phasing, part load)
OVERLAP = dict(p_int_pa=0.6e5, intake_phase_deg=20.0, exhaust_phase_deg=30.0)


@pytest.fixture(scope="module")
def runner_sim(engine):
    return SingleCylinderSim(dataclasses.replace(engine, exhaust_pipe_volume_m3=V_RUNNER_M3), step_deg=0.5)


@pytest.fixture(scope="module")
def runner6(runner_sim):
    inp = SimInputs(exh_runner_cells=6, **OVERLAP)
    return inp, runner_sim.run(inp, tol=1e-8, max_cycles=80)


def _h_rebreathed_j_kg(r) -> float:
    """Mean specific enthalpy of the exhaust backflow into the cylinder over the cycle, J/kg."""
    b = r.balance
    assert b["m_exh_valve_rev_kg"] > 0.0
    return b["h_exh_valve_rev_j"] / b["m_exh_valve_rev_kg"]


def test_one_cell_is_the_mixed_exhaust_pipe():
    """exh_runner_cells = 1 is the mixed exhaust pipe: the same numbers as the code before the
    runner (main at 388b127, same inputs, 1 deg grid)."""
    recorded = {  # rgf, t_ivc_k, q_exh_pipe_j of main's code
        "gm42_l6": (0.09147747004443897, 365.05947325722343, -10.166668675155838),
    }
    sim = SingleCylinderSim(load_engine("gm42_l6"))
    r = sim.run(SimInputs(exh_runner_cells=1, **OVERLAP))
    rgf, t_ivc, q_exh = recorded["gm42_l6"]
    assert r.rgf == pytest.approx(rgf, rel=1e-10, abs=0.0)
    assert r.t_ivc_k == pytest.approx(t_ivc, rel=1e-10)
    assert r.balance["q_exh_pipe_j"] == pytest.approx(q_exh, rel=1e-8)


def test_runner_conserves_mass_and_energy_over_a_cycle(runner6):
    inp, r = runner6
    assert r.converged
    b = r.balance
    m = r.m_trap_kg
    assert abs(b["mass_residual_rel"]) < 1e-12
    assert abs(b["mass_in_out_rel"]) < 1e-6
    for sp in ("air", "fuel", "burned"):
        res = b[f"{sp}_in_kg"] + b[f"{sp}_formed_kg"] - b[f"{sp}_out_kg"] - b[f"{sp}_change_kg"]
        assert abs(res) < 1e-12 * m, sp
    # first law of the exhaust stores at constant P_exh: dH = H in - H out + wall heat
    dh = (b["h_exh_valve_fwd_j"] - b["h_exh_valve_rev_j"] + b["h_exh_far_in_j"] - b["h_exh_far_out_j"]
          + b["q_exh_pipe_j"])
    assert abs(b["dh_exh_stores_j"] - dh) < 1e-10 * b["fuel_energy_j"]
    assert abs(b["energy_residual_rel"]) < 1e-10
    assert b["q_exh_pipe_j"] < 0.0            # the runner's gas loses heat to the 673 K port wall


def test_strong_cooling_brings_the_runner_gas_to_the_wall(runner_sim, engine):
    """Limit: as the port-wall cooling grows against the gas's stay in the runner, what leaves the
    runner to the far field tends to the wall temperature (its excess over the wall falls
    monotonically, by more than 10 x from no cooling to 30 x the correlation)."""
    t_wall = engine.thermal["t_wall_exh_port_k"]
    excess = []
    for mult in (1e-6, 1.0, 30.0):
        r = runner_sim.run(SimInputs(exh_runner_cells=6, ht_mult_exh_pipe=mult, **OVERLAP), tol=1e-7,
                           max_cycles=80)
        assert r.converged
        excess.append(r.t_exh_gas_k - t_wall)
    assert excess[0] > 100.0                   # uncooled: far above the wall
    assert excess[0] > excess[1] > excess[2] > 0.0
    assert excess[2] < 0.1 * excess[0]
    assert excess[2] < 15.0


def test_last_out_first_back(runner_sim):
    """Without wall heat the runner returns the gas that left last (the displacement stroke's,
    cooler than the blowdown's) where the mixed store of the same volume returns its mixing cup:
    the re-breathed gas carries less enthalpy per kg with the runner's cells."""
    h = [_h_rebreathed_j_kg(runner_sim.run(SimInputs(exh_runner_cells=n, ht_mult_exh_pipe=1e-6, **OVERLAP),
                                           tol=1e-7, max_cycles=80)) for n in (1, 6)]
    assert h[1] < h[0] - 5e3


def test_runner_cells_checked(engine, tmp_path):
    sim = SingleCylinderSim(engine)
    for bad in (0, K.NECELL_MAX + 1, 2.5):
        with pytest.raises(ValueError, match="exh_runner_cells"):
            sim.run(SimInputs(exh_runner_cells=bad))
    for name in ("gm42_l6", "diesel05_sc", "gdi16_i4"):
        assert load_engine(name).exhaust_runner_cells == 1      # shipped files: the mixed pipe
    bad_file = tmp_path / "e.yaml"
    txt = (load_engine("gm42_l6").raw)
    txt["imaginary_pipes"]["exhaust_runner_cells"] = 9
    bad_file.write_text(yaml.safe_dump(txt))
    with pytest.raises(ValueError, match="exhaust_runner_cells"):
        load_engine(bad_file)


def test_thermocouple_cell_along_the_runner(engine):
    """The bead at the engine file's from_valve_m sits in the runner cell at that distance: a
    0.45 m runner of 6 cells (75 mm each) puts 0.10 m in cell 1, a 75 mm pipe in its last cell;
    without the distance, and for the mixed pipe, cell 0."""
    from residual_estimator_ros.physics.single_cylinder import _tc_cell

    d = 0.040
    a = 0.25 * 3.141592653589793 * d * d
    tc = dataclasses.replace(engine.thermocouple, from_valve_m=0.10)
    e = dataclasses.replace(engine, thermocouple=tc)
    assert _tc_cell(e, SimInputs(exh_runner_cells=6), 0.45 * a, d) == 1
    assert _tc_cell(e, SimInputs(exh_runner_cells=6), 0.075 * a, d) == 5
    assert _tc_cell(e, SimInputs(exh_runner_cells=1), 0.45 * a, d) == 0
    assert _tc_cell(engine, SimInputs(exh_runner_cells=6), 0.45 * a, d) == 0


def test_runner_far_multiplier(runner_sim):
    """ht_mult_exh_runner_far: equal to ht_mult_exh_pipe it is the whole runner at that multiplier
    (None); a lower one cools the cells beyond the bead less (smaller heat loss), balances closed."""
    tc = dataclasses.replace(runner_sim.engine.thermocouple, from_valve_m=0.10)
    sim = SingleCylinderSim(dataclasses.replace(runner_sim.engine, thermocouple=tc), step_deg=0.5)
    base = dict(exh_runner_cells=6, ht_mult_exh_pipe=3.0, **OVERLAP)
    r0 = sim.run(SimInputs(**base), tol=1e-8, max_cycles=80)
    r1 = sim.run(SimInputs(ht_mult_exh_runner_far=3.0, **base), tol=1e-8, max_cycles=80)
    r2 = sim.run(SimInputs(ht_mult_exh_runner_far=1.0, **base), tol=1e-8, max_cycles=80)
    assert r1.rgf == r0.rgf and r1.balance["q_exh_pipe_j"] == r0.balance["q_exh_pipe_j"]
    assert -r2.balance["q_exh_pipe_j"] < -r0.balance["q_exh_pipe_j"]
    assert abs(r2.balance["mass_residual_rel"]) < 1e-12
    with pytest.raises(ValueError, match="ht_mult_exh_runner_far"):
        sim.run(SimInputs(ht_mult_exh_runner_far=-1.0, **base))


def test_near_cell_only_one_cell_is_today(engine):
    """exh_runner_ht_near_only with one cell is the mixed exhaust pipe of today (the near-valve
    cell is the whole pipe): bit-identical results, with and without the bead's from_valve_m."""
    for e in (engine, dataclasses.replace(engine, thermocouple=dataclasses.replace(engine.thermocouple,
                                                                                   from_valve_m=0.10))):
        sim = SingleCylinderSim(e)
        base = dict(exh_runner_cells=1, ht_mult_exh_pipe=3.0, **OVERLAP)
        r0 = sim.run(SimInputs(**base))
        r1 = sim.run(SimInputs(exh_runner_ht_near_only=True, **base))
        assert r1.rgf == r0.rgf and r1.t_ivc_k == r0.t_ivc_k
        assert r1.t_exh_tc_k == r0.t_exh_tc_k
        assert r1.balance["q_exh_pipe_j"] == r0.balance["q_exh_pipe_j"]


def test_near_cell_only_structure_and_balances(runner_sim):
    """With 6 cells the fitted multiplier acts on cell 0 only: the same run as the cells beyond
    cell 0 at multiplier 1 with the bead on cell 0 (ht_mult_exh_runner_far = 1, no from_valve_m);
    less wall heat than the whole runner at the multiplier; mass and the exhaust stores' first
    law closed."""
    base = dict(exh_runner_cells=6, ht_mult_exh_pipe=3.0, **OVERLAP)
    r_near = runner_sim.run(SimInputs(exh_runner_ht_near_only=True, **base), tol=1e-8, max_cycles=80)
    r_far1 = runner_sim.run(SimInputs(ht_mult_exh_runner_far=1.0, **base), tol=1e-8, max_cycles=80)
    r_all = runner_sim.run(SimInputs(**base), tol=1e-8, max_cycles=80)
    assert r_near.converged
    assert r_near.rgf == r_far1.rgf and r_near.t_exh_tc_k == r_far1.t_exh_tc_k
    assert -r_near.balance["q_exh_pipe_j"] < -r_all.balance["q_exh_pipe_j"]
    # the re-breathed gas is never cooled more than with the whole runner at x 3 (at this point the
    # backflow does not reach past cell 0, so it is the same gas)
    assert _h_rebreathed_j_kg(r_near) >= _h_rebreathed_j_kg(r_all)
    b = r_near.balance
    assert abs(b["mass_residual_rel"]) < 1e-12
    dh = (b["h_exh_valve_fwd_j"] - b["h_exh_valve_rev_j"] + b["h_exh_far_in_j"] - b["h_exh_far_out_j"]
          + b["q_exh_pipe_j"])
    assert abs(b["dh_exh_stores_j"] - dh) < 1e-10 * b["fuel_energy_j"]
    assert abs(b["energy_residual_rel"]) < 1e-10
    with pytest.raises(ValueError, match="ht_mult_exh_runner_far"):
        runner_sim.run(SimInputs(exh_runner_ht_near_only=True, ht_mult_exh_runner_far=1.0, **base))


def test_near_cell_only_engine_key(tmp_path):
    for name in ("gm42_l6", "diesel05_sc", "gdi16_i4"):
        assert load_engine(name).exhaust_runner_ht_near_cell_only is False    # shipped: off
    txt = load_engine("gm42_l6").raw
    for v, ok in ((True, True), ("yes", False)):
        txt["imaginary_pipes"]["exhaust_runner_ht_near_cell_only"] = v
        f = tmp_path / "e.yaml"
        f.write_text(yaml.safe_dump(txt))
        if ok:
            assert load_engine(f).exhaust_runner_ht_near_cell_only is True
        else:
            with pytest.raises(ValueError, match="exhaust_runner_ht_near_cell_only"):
                load_engine(f)


def test_bead_only_multiplier_moves_the_bead_alone(runner_sim, engine):
    """exh_ht_mult_bead_only: the multiplier changes the thermocouple's reading and nothing of the
    cylinder (the same rgf and T_IVC at x 1 and x 3); at x 1 the run is the plain one (mixed pipe);
    balances closed; it needs the bead's distance from the valve (its gas column)."""
    tc = dataclasses.replace(engine.thermocouple, from_valve_m=0.10)
    with pytest.raises(ValueError, match="from_valve_m"):
        SingleCylinderSim(engine).run(SimInputs(exh_ht_mult_bead_only=True, **OVERLAP))
    for sim, cells in ((SingleCylinderSim(dataclasses.replace(engine, thermocouple=tc)), 1), (SingleCylinderSim(
            dataclasses.replace(runner_sim.engine, thermocouple=tc), step_deg=0.5), 6)):
        base = dict(exh_runner_cells=cells, **OVERLAP)
        r1 = sim.run(SimInputs(exh_ht_mult_bead_only=True, ht_mult_exh_pipe=1.0, **base), tol=1e-8, max_cycles=80)
        r3 = sim.run(SimInputs(exh_ht_mult_bead_only=True, ht_mult_exh_pipe=3.0, **base), tol=1e-8, max_cycles=80)
        assert r1.rgf == r3.rgf and r1.t_ivc_k == r3.t_ivc_k
        assert r3.t_exh_tc_k < r1.t_exh_tc_k - 1.0          # the bead's gas is cooled more
        assert abs(r3.balance["mass_residual_rel"]) < 1e-12
        assert abs(r3.balance["energy_residual_rel"]) < 1e-10
        if cells == 1:
            r0 = sim.run(SimInputs(ht_mult_exh_pipe=1.0, **base), tol=1e-8, max_cycles=80)
            assert r0.rgf == r1.rgf and r0.t_exh_tc_k == r1.t_exh_tc_k
