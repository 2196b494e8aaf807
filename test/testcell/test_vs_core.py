"""Test cell vs the physics core at quasi-constant boundaries (independent implementations).

The single-cylinder sub-configuration of the test cell, with its runners cut to the
core's imaginary-pipe sizes (docs/method.md section 4: 105 mm x 47 mm intake, 75 mm x 40 mm
exhaust) and plenum / collector made so large that neither pumps with the cylinder,
sees (nearly) the constant boundary pressures of physics.SingleCylinderSim. The two
codes share only the gas tables, valve areas, Woschni and Wiebe; the test cell's
cylinder integration, valve boundary (exact wave curve + nozzle, both directions),
pipes and controllers are its own. The point (case 6 at 1400 rpm, MAP 0.89 bar,
with the overlap widened to IVO 310 / EVC 440; with the GM file's ramp-start events
less overlap leaves too little backflow to test) has real intake and exhaust backflow
(more than 5 % of the trapped mass each). Both codes keep every backflowing gram (the
core's intake-pipe overflow returns first from an upstream store). Then the two must agree
closely: a sign error in reverse flow, a wrong donor state or Cd table, a lost species or
energy term shows up as several % in the backflow masses, trapped mass or RGF; the
runners' flow-through inertia, which the core lacks, accounts for the 4-6 % left in the
fresh air and trapped mass at this overlap.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import yaml

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import TESTCELL_DIR, MultiCylinderEngine


def _quasi_constant_cell(tmp_path):
    cell = yaml.safe_load((TESTCELL_DIR / "gm42_l6.yaml").read_text())
    ir, er = cell["intake"]["runner"], cell["exhaust"]["runner"]
    ir.update(length_m=0.105, d_in_m=0.047, d_out_m=0.047, t_wall_in_k=393.15, t_wall_out_k=393.15)
    er.update(length_m=0.075, d_in_m=0.040, d_out_m=0.040, t_wall_in_k=673.15, t_wall_out_k=673.15)
    cell["intake"].update(transducer_from_valve_m=0.1, injector_from_valve_m=0.05)
    cell["exhaust"].update(transducer_from_valve_m=0.07, thermocouple_from_valve_m=0.07)
    cell["intake"]["plenum"].update(volume_m3=30 * cell["intake"]["plenum"]["volume_m3"], h_a_w_k=0.0)
    cell["exhaust"]["collector"]["volume_m3"] *= 100.0
    cell["exhaust"]["restriction_area_m2"] *= 5.0
    # the core mixes its fuel in as vapour, no latent heat: the cell's port fuel as it was when
    # the tolerances below were measured (with the film, 2026-12-18 branch s9-fuelfilm, the cell
    # traps 5.6 % more than the core at this point instead of 3.7 %: the film's charge cooling)
    cell["fuel_injection"]["port_fuel_model"] = "cell_temperature"
    p = tmp_path / "gm42_l6_quasi_constant.yaml"
    p.write_text(yaml.safe_dump(cell))
    return MultiCylinderEngine.from_config("gm42_l6", testcell=p, single_cylinder=True)


def test_single_cylinder_subconfig_matches_core_at_constant_boundaries(tmp_path):
    op = dataclasses.replace(load_cases("gm42_l6")["6"], ivo_deg=310.0, evc_deg=440.0)
    tc = _quasi_constant_cell(tmp_path)
    r = tc.run_to_convergence(op, max_cycles=60)
    L = r.last
    # the boundaries really are quasi-constant (else the comparison is not like for like)
    # (the port swing left is the static-pressure dip of the runner flow, rho u^2 / 2 ~ 2 kPa)
    assert np.ptp(r.traces["p_int_port_pa"][0]) < 0.06 * L.map_pa
    assert np.ptp(r.traces["p_exh_port_pa"][0]) < 0.05 * L.pexh_pa
    assert r.convergence["d_rgf"] < 1e-3 and r.convergence["d_mtrap_rel"] < 2e-3, r.convergence
    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=0.5)
    ip, ep = op.phases(eng)
    # the core's imaginary pipes sized as the cut runners (the engine file's intake pipe is the
    # full 0.49 L, 38.6 mm runner)
    # The mixed intake pipe (int_runner_cells = 0): this test checks reverse flow, donor states and
    # bookkeeping against the test cell, with the tolerances measured for that model. The default
    # runner (plug-flow cells, column inertia) is checked against the test cell's runner in
    # test/physics/test_intake_port.py; here it traps 4.9 % less than the test cell (2026-12-17).
    inp = dataclasses.replace(sim.default_inputs(), int_runner_cells=0,
                              int_pipe_volume_m3=0.25 * np.pi * 0.047 ** 2 * 0.105, int_port_diameter_m=0.047,
                              exh_pipe_volume_m3=0.25 * np.pi * 0.040 ** 2 * 0.075,
                              rpm=op.rpm, p_int_pa=L.map_pa, p_exh_pa=L.pexh_pa,
                              intake_phase_deg=ip, exhaust_phase_deg=ep, intake_cam=op.intake_cam,
                              exhaust_cam=op.exhaust_cam, afr=14.5, blowby_fraction=0.02)
    c = sim.run(inp, max_cycles=80)
    assert c.converged
    dt = np.gradient(c.theta_deg) / (6.0 * op.rpm)
    core_int_back = -np.sum((c.mdot_int_kg_s * dt)[c.mdot_int_kg_s < 0])
    core_exh_back = np.sum((c.mdot_exh_kg_s * dt)[c.mdot_exh_kg_s > 0])
    assert core_int_back > 0.05 * c.m_trap_kg and core_exh_back > 0.05 * c.m_trap_kg  # backflow matters
    assert abs(L.int_backflow_kg[0] / core_int_back - 1.0) < 0.15, (L.int_backflow_kg[0], core_int_back)
    assert abs(L.exh_backflow_kg[0] / core_exh_back - 1.0) < 0.15, (L.exh_backflow_kg[0], core_exh_back)
    assert abs(r.rgf_true - c.rgf) < 0.01, (r.rgf_true, c.rgf)
    # 130 deg of overlap (needed, with ramp-start events, for backflow that matters): the
    # runners' flow-through dynamics leave the test cell 3.7 % above the core (2026-12-12)
    assert abs(L.m_trap_kg[0] / c.m_trap_kg - 1.0) < 0.045, (L.m_trap_kg[0], c.m_trap_kg)
    # air: the runner's friction and flow-velocity pressure dip (the core draws from a reservoir
    # at MAP) and, at this overlap, the inertia of the blow-through in the short runners (the
    # core's imaginary pipes have none) move the test cell's fresh air: +5.5 % at 130 deg of
    # overlap (2026-12-12; -3 % at 85 deg); a reverse-flow or donor-state bug is far larger
    assert abs(L.m_air_kg[0] / c.m_air_kg - 1.0) < 0.07, (L.m_air_kg[0], c.m_air_kg)
    # NMEP follows the fresh air (+4.8 % here)
    assert abs(L.nmep_pa[0] / c.imep_net_pa - 1.0) < 0.06, (L.nmep_pa[0], c.imep_net_pa)
