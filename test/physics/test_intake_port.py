"""Intake port of SingleCylinderSim: wall heat to the gas flowing through the
intake imaginary pipe, and conservation of the backflow that overflows it.

References independent of the code under test: the closed-form heat-exchanger
effectiveness of a pipe at uniform wall temperature (eps = 1 - exp(-h A /
(mdot cp)), h from the textbook Colburn correlation, air cp from Cantera when
installed) for a steady through-flow; the textbook orifice equation for the
flow the valve passes with the heated gas upstream; linearity of the port heat
in the wall-to-gas temperature difference; and invariance of a converged cycle
to the pipe volume once no gas is lost at the intake boundary.
"""

import dataclasses

import numpy as np
import pytest

from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.gas import AIR, R_mass, u_mass
from residual_estimator_ros.physics.single_cylinder import SimInputs, SingleCylinderSim
from residual_estimator_ros.physics.valves import orifice_mdot_closed_form

from helpers.core_setup import fixed_valve_setup


def _air_cp(T: float, C: np.ndarray) -> float:
    """Air cp from Cantera: the independent reference (a dev requirement, so never skipped
    silently; falling back to the code's own cp would make the check circular)."""
    import cantera as ct   # a dev requirement: missing is a set-up error, not a skip

    from residual_estimator_ros.physics.gas import AIR_X
    sol = ct.Solution("gri30.yaml")
    sol.TPX = T, 1e5, AIR_X
    return float(sol.cp_mass)


def _steady_through_flow(sim, ht_mult, t_wall, area=1.5e-4, p_int=1.0e5, p_exh=0.9e5, cycles=10, cells=0,
                         far_wall=None):
    """Cylinder at fixed volume, adiabatic, no burn, both valves held open at
    `area`: fresh air flows from the intake boundary through the intake pipe
    and the cylinder to the exhaust. Returns (T_cyl, T at the intake valve,
    mdot_int, p_cyl) at the end, once steady, and the gas coefficients."""
    inp = sim._resolve(SimInputs(rpm=1500, p_int_pa=p_int, t_int_k=298.15, p_exh_pa=p_exh, ht_mult_cyl=0.0,
                                 ht_mult_exh_pipe=0.0, ht_mult_int_pipe=ht_mult, t_wall_int_port_k=t_wall,
                                 injection="di", injection_start_deg=-300.0, injection_duration_deg=10.0,
                                 int_runner_cells=cells, int_runner_inertia=False,
                                 t_wall_int_runner_far_k=far_wall))
    g, prof, inc, info, st = fixed_valve_setup(sim, inp, area)
    v0 = prof[K.P_V].max()
    prof[K.P_V] = v0
    prof[K.P_DV] = 0.0
    st.x[:] = 0.0
    y = np.array([1.0, 0.0, 0.0])
    T0 = 298.15
    m = 0.5 * (p_int + p_exh) * v0 / (R_mass(y, g.C) * T0)
    st.x[K.CYL + AIR] = m
    st.x[K.CYL + 4] = m * u_mass(T0, y, g.C)
    sim._fill_runner(st.x, inp, g.C)
    X = np.zeros(K.NX)
    X[:K.NSTATE] = st.x
    tr = np.zeros((K.NTRACE, sim.n + 1))
    nsub = np.zeros(sim.n, np.int64)
    for _ in range(cycles):
        par = sim._params(inp, g, info, st)
        K.run_cycle(X, prof, inc, g.C, par, tr, np.zeros(9), np.zeros(5), np.zeros(5), nsub)
        st.x[:] = X[:K.NSTATE]
    # steady: the cylinder state no longer moves
    assert np.ptp(tr[K.T_T][-100:]) < 1e-6 * tr[K.T_T][-1]
    assert X[K.INT:K.INT + 3].sum() == 0.0 and X[K.UPS:K.UPS + 3].sum() == 0.0   # no backflow stored
    return tr[K.T_T][-1], tr[K.T_TIP][-1], tr[K.T_MDI][-1], tr[K.T_P][-1], g.C


def _colburn_h(mdot, d, t_gas, cp):
    """Textbook Colburn pipe coefficient (Pr = 0.7, mu = 1.716e-5 (T/273.15)^0.7), W/m^2/K."""
    mu = 1.716e-5 * (t_gas / 273.15) ** 0.7
    re = 4.0 * mdot / (np.pi * d * mu)
    return 0.023 * re ** 0.8 * 0.7 ** (1.0 / 3.0) * (mu * cp / 0.7) / d, re


@pytest.mark.parametrize("cells", [1, 4, 8])
@pytest.mark.parametrize("ht_mult", [1.0, 7.0])
def test_runner_steady_through_flow_matches_cells_in_series(engine, sim, cells, ht_mult):
    """The runner of N well-mixed cells in steady through-flow: each cell's balance
    mdot cp (T_up - T_k) = h_k A/N (T_k - T_wall,k) gives, cell by cell from the far end, the
    outlet temperature; with a uniform wall it is T_w - (T_w - T_in) / (1 + NTU/N)^N (the
    tanks-in-series form of a heat exchanger, -> exp(-NTU) for N -> inf). The wall runs
    linearly from the port temperature at the valve to t_int at the far end (cell centres)."""
    t_in, t_wall = 298.15, 393.15
    T_cyl, T_valve, mdot, p_cyl, C = _steady_through_flow(sim, ht_mult, t_wall, cells=cells, far_wall=t_in)
    d = engine.intake_runner_diameter_m   # the runner the engine file states (imaginary_pipes)
    a_cell = 4.0 * engine.intake_pipe_volume_m3 / d / cells
    cp = _air_cp(t_in, C)
    T = t_in
    for k in reversed(range(cells)):
        tw = t_wall + (t_in - t_wall) * (k + 0.5) / cells
        T_k = T
        for _ in range(20):            # h at the cell's own temperature
            h, re = _colburn_h(mdot, d, T_k, cp)
            T_k = (mdot * cp * T + ht_mult * h * a_cell * tw) / (mdot * cp + ht_mult * h * a_cell)
        assert re > 1e4 and h > engine.pipe_h_min_w_m2k
        T = T_k
    assert T_valve - t_in == pytest.approx(T - t_in, rel=0.01)
    # the adiabatic cylinder in steady through-flow holds gas of the inflow's enthalpy
    assert T_cyl - t_in == pytest.approx(T - t_in, rel=0.01)
    # the valve passes the heated gas: textbook orifice flow at the runner's outlet temperature
    R = R_mass(np.array([1.0, 0.0, 0.0]), C)
    ref = orifice_mdot_closed_form(1.0e5, T_cyl, R, cp / (cp - R), p_cyl, 1.5e-4)
    assert mdot == pytest.approx(ref, rel=3e-3)


def test_runner_uniform_wall_tanks_in_series_limit(engine, sim):
    """The closed form of N cells at one wall temperature, 1 - (1 + NTU/N)^-N, is what the
    runner gives when its far-end wall is held at the port temperature (the variant measured
    in docs/findings/intrinsic_error.md); and more cells approach the pipe's exp(-NTU)."""
    t_in, t_wall = 298.15, 393.15
    out = {n: _steady_through_flow(sim, 7.0, t_wall, cells=n, far_wall=t_wall) for n in (1, 8)}
    d = engine.intake_runner_diameter_m   # the runner the engine file states (imaginary_pipes)
    area = 4.0 * engine.intake_pipe_volume_m3 / d
    for n, (_t_cyl, T_valve, mdot, _, C) in out.items():
        cp = _air_cp(t_in, C)
        h, _ = _colburn_h(mdot, d, 0.5 * (t_in + T_valve), cp)
        ntu = 7.0 * h * area / (mdot * cp)
        eps = 1.0 - (1.0 + ntu / n) ** -n
        assert (T_valve - t_in) / (t_wall - t_in) == pytest.approx(eps, rel=0.01)
    mixed = _steady_through_flow(sim, 7.0, t_wall, cells=0)
    e = {n: (v[1] - t_in) / (t_wall - t_in) for n, v in (*out.items(), (0, mixed))}
    assert e[1] < e[8] < e[0]      # N = 1 .. 8 .. the pipe's exponential (the mixed model's eps)


@pytest.mark.parametrize("ht_mult", [1.0, 7.0])   # 7: about the NTU of 25 on a 0.18 L pipe
def test_steady_through_flow_matches_closed_form_effectiveness(engine, sim, ht_mult):
    t_in, t_wall = 298.15, 393.15
    T_cyl, T_valve, mdot, p_cyl, C = _steady_through_flow(sim, ht_mult, t_wall)
    # Colburn: Nu = 0.023 Re^0.8 Pr^(1/3), Pr = 0.7, mu = 1.716e-5 (T/273.15)^0.7 (the model's stated
    # property assumptions), gas properties at the inlet temperature
    d = engine.intake_runner_diameter_m   # the runner the engine file states (imaginary_pipes)
    area_wall = 4.0 * engine.intake_pipe_volume_m3 / d          # lateral wall of the pipe
    cp = _air_cp(t_in, C)
    mu = 1.716e-5 * (t_in / 273.15) ** 0.7
    re = 4.0 * mdot / (np.pi * d * mu)
    h = 0.023 * re ** 0.8 * 0.7 ** (1.0 / 3.0) * (mu * cp / 0.7) / d
    assert re > 1e4 and h > engine.pipe_h_min_w_m2k               # in the correlation's turbulent range
    eps = 1.0 - np.exp(-ht_mult * h * area_wall / (mdot * cp))
    t_out = t_wall - (t_wall - t_in) * (1.0 - eps)
    # the adiabatic cylinder in steady through-flow holds gas of the inflow's enthalpy
    assert T_cyl - t_in == pytest.approx(t_out - t_in, rel=0.01)
    # the gas at the valve (from the outlet temperature) and in the cylinder (from its energy)
    # agree up to the variation of cp over the rise
    assert T_valve - t_in == pytest.approx(T_cyl - t_in, rel=5e-3)
    assert T_valve - t_in == pytest.approx(t_out - t_in, rel=1e-3)
    if ht_mult > 10:
        # far from the linear (small-NTU) limit: the exponential form is what is tested
        assert eps < 0.8 * ht_mult * h * area_wall / (mdot * cp)
    # the valve passes the heated gas: textbook orifice flow at the outlet temperature
    a_eff = 1.5e-4
    ref = orifice_mdot_closed_form(1.0e5, T_cyl, R_mass(np.array([1.0, 0.0, 0.0]), C),
                                   cp / (cp - R_mass(np.array([1.0, 0.0, 0.0]), C)), p_cyl, a_eff)
    assert mdot == pytest.approx(ref, rel=3e-3)


def test_steady_through_flow_without_port_heat_keeps_inlet_temperature(sim):
    T_cyl, T_valve, _, _, _ = _steady_through_flow(sim, 0.0, 393.15)
    assert T_cyl == pytest.approx(298.15, abs=1e-6)
    assert T_valve == pytest.approx(298.15, abs=1e-9)


def _case(sim, engine, ivo, evc, map_bar, rpm, cam="eivc", **kw):
    ip, ep = engine.phases_from_events(ivo, evc, intake_cam=cam)
    return sim.default_inputs(rpm=rpm, p_int_pa=map_bar * 1e5, p_exh_pa=1.0e5, intake_phase_deg=ip,
                              exhaust_phase_deg=ep, intake_cam=cam, **kw)


@pytest.mark.parametrize("case", [(350, 406, 0.89, 1400), (315, 456, 0.91, 4000)])   # docs/method.md §3 cases 6, 12
def test_port_wall_temperature_heats_the_charge(sim, engine, case):
    inp = _case(sim, engine, *case, int_runner_cells=0)     # the mixed pipe's through-flow heat
    # the port heat law alone: fuel as vapour at t_int, so the boundary is at t_int (with the film the
    # boundary's temperature would move with the wall through the film's vapour)
    inp = dataclasses.replace(inp, port_fuel_model="manifold_vapour")
    tw = inp.t_wall_int_port_k
    runs = {dt: sim.run(dataclasses.replace(inp, t_wall_int_port_k=tw + dt), tol=1e-8, max_cycles=80)
            for dt in (-40.0, 0.0, 40.0)}
    assert all(r.converged for r in runs.values())
    t_ivc = [runs[dt].t_ivc_k for dt in (-40.0, 0.0, 40.0)]
    assert t_ivc[0] < t_ivc[1] < t_ivc[2]
    # the fresh charge gains heat in the port; the wall heat to the through-flow is linear in
    # (T_wall - T_int) for a given flow (the flow itself changes a little with the charge density)
    q = {dt: r.balance["q_int_port_flow_j"] for dt, r in runs.items()}
    assert q[0.0] > 0.0
    d_in = tw - inp.t_int_k
    for dt in (-40.0, 40.0):
        assert q[dt] / q[0.0] == pytest.approx((d_in + dt) / d_in, rel=0.03)
    # the charge's temperature rise is of the size of that heat on the trapped mass
    r0 = runs[0.0]
    cp = 1.05e3
    dT_heat = (q[40.0] - q[-40.0]) / (r0.m_trap_kg * cp)
    assert 0.3 * dT_heat < t_ivc[2] - t_ivc[0] < 2.0 * dT_heat


@pytest.mark.parametrize("model", [dict(int_runner_cells=0), dict(int_runner_cells=6, int_runner_inertia=True)])
def test_no_port_heat_no_wall_temperature_effect(sim, engine, model):
    # the adiabatic upstream store: no heat at all on the intake side (the store at the manifold
    # temperature, the default, books its gas's heat to the manifold: test_single_cylinder)
    inp = _case(sim, engine, 350, 406, 0.89, 1400, ht_mult_int_pipe=0.0, int_store_at_manifold_temperature=False,
                **model)
    a = sim.run(inp, tol=1e-8, max_cycles=80)
    b = sim.run(dataclasses.replace(inp, t_wall_int_port_k=inp.t_wall_int_port_k + 60.0), tol=1e-8, max_cycles=80)
    assert a.balance["q_int_port_flow_j"] == 0.0 and a.balance["q_int_pipe_j"] == 0.0
    assert b.t_ivc_k == a.t_ivc_k and b.rgf == a.rgf


@pytest.mark.parametrize("case", [(350, 406, 0.89, 1400), (308, 443, 0.90, 1400)])   # docs/method.md §3 cases 6, 8
def test_runner_wall_temperature_heats_the_charge(sim, engine, case):
    """The runner's wall heat (all of it booked as q_int_pipe_j) grows with the port wall
    temperature, and the charge at IVC warms by the size of that heat on the trapped mass.
    (Not at 4000 rpm, case 12: there the runner's tuning moves with its gas temperature, and
    T at IVC fell by 0.6 K for a 40 K hotter wall, measured 2026-12-17.)"""
    # the adiabatic upstream store, so that all intake-side heat is the runner's wall heat
    inp = _case(sim, engine, *case, int_runner_cells=6, int_runner_inertia=True,
                int_store_at_manifold_temperature=False)
    tw = inp.t_wall_int_port_k
    runs = {dt: sim.run(dataclasses.replace(inp, t_wall_int_port_k=tw + dt), tol=1e-8, max_cycles=80)
            for dt in (-40.0, 0.0, 40.0)}
    assert all(r.converged for r in runs.values())
    t_ivc = [runs[dt].t_ivc_k for dt in (-40.0, 0.0, 40.0)]
    q = [runs[dt].balance["q_int_pipe_j"] for dt in (-40.0, 0.0, 40.0)]
    assert t_ivc[0] < t_ivc[1] < t_ivc[2]
    assert 0.0 < q[1] and q[0] < q[1] < q[2]
    assert all(r.balance["q_int_port_flow_j"] == 0.0 for r in runs.values())   # the mixed pipe's term
    dT_heat = (q[2] - q[0]) / (runs[0.0].m_trap_kg * 1.05e3)
    assert 0.3 * dT_heat < t_ivc[2] - t_ivc[0] < 2.0 * dT_heat


@pytest.mark.parametrize("case", [(308, 443, 0.90, 1400, "eivc"),            # case 8: 135 deg overlap
                                  (340, 406, 0.40, 1600, "conventional")])   # case 14: MAP 0.40 bar
def test_backflow_overflowing_the_pipe_is_reinducted(sim, engine, case):
    """A pipe too small for the backflow must not lose it: without port heat
    (so the pipe's wall area plays no part) the converged cycle is the same for
    a pipe that overflows and one that holds everything, and all fresh air
    drawn at the boundary is trapped."""
    base = _case(sim, engine, *case, ht_mult_int_pipe=0.0, int_runner_cells=0)
    small = sim.run(dataclasses.replace(base, int_pipe_volume_m3=0.03e-3), tol=1e-8, max_cycles=100)
    large = sim.run(dataclasses.replace(base, int_pipe_volume_m3=0.67e-3), tol=1e-8, max_cycles=100)
    assert small.converged and large.converged
    bs = small.balance
    assert bs["m_int_overflow_kg"] > 0.3 * bs["m_int_valve_rev_kg"] > 0.0      # the small pipe overflows
    assert large.balance["m_int_overflow_kg"] == 0.0
    assert small.rgf == pytest.approx(large.rgf, abs=2e-4)
    assert small.airflow_kg_s == pytest.approx(large.airflow_kg_s, rel=1e-3)
    assert small.t_ivc_k == pytest.approx(large.t_ivc_k, abs=0.2)
    cyc_s = 120.0 / base.rpm
    for r in (small, large):
        # metered air (net air across the intake boundary) = fresh air trapped at IVC
        assert r.m_air_kg == pytest.approx(r.airflow_kg_s * cyc_s, rel=1e-6)


@pytest.mark.parametrize("case", [(308, 443, 0.90, 1400, "eivc"),            # case 8: 135 deg overlap
                                  (340, 406, 0.40, 1600, "conventional")])   # case 14: MAP 0.40 bar
def test_runner_pushes_backflow_beyond_its_far_end_and_gets_it_back(sim, engine, case):
    """A runner too small for the backflow pushes its column out at the far end into the
    upstream store and draws it back first: nothing is lost at the intake boundary (all fresh
    air drawn there is trapped), and the converged cycle differs from a runner that holds
    everything only by where and when the backflow mixes (no wall heat, the adiabatic upstream
    store: < 0.3 % RGF)."""
    base = _case(sim, engine, *case, ht_mult_int_pipe=0.0, int_runner_cells=6, int_runner_inertia=False,
                 int_store_at_manifold_temperature=False)
    small = sim.run(dataclasses.replace(base, int_pipe_volume_m3=0.03e-3), tol=1e-8, max_cycles=100)
    large = sim.run(dataclasses.replace(base, int_pipe_volume_m3=0.67e-3), tol=1e-8, max_cycles=100)
    assert small.converged and large.converged
    # the small runner's cells hold less burned gas than came back through the valve
    assert small.balance["m_int_runner_burned_kg"] < 0.5 * small.balance["m_int_valve_rev_kg"]
    assert small.rgf == pytest.approx(large.rgf, abs=3e-3)
    assert small.airflow_kg_s == pytest.approx(large.airflow_kg_s, rel=1.5e-2)
    cyc_s = 120.0 / base.rpm
    for r in (small, large):
        assert r.m_air_kg == pytest.approx(r.airflow_kg_s * cyc_s, rel=1e-6)
        assert abs(r.balance["mass_residual_rel"]) < 1e-12


@pytest.mark.parametrize("inertia", [False, True])
def test_runner_step_halving(sim, engine, inertia):
    """Grid convergence of the runner: < 0.05 % RGF, 0.2 % airflow, 0.5 K at IVC between
    0.5 and 0.25 deg (case 8: large overlap and backflow; case 12 is checked in the study)."""
    inp = _case(sim, engine, 308, 443, 0.90, 1400, int_runner_cells=6, int_runner_inertia=inertia)
    a = sim.run(inp, tol=1e-8, max_cycles=80)
    b = SingleCylinderSim(engine, step_deg=0.25).run(inp, tol=1e-7, max_cycles=80)
    assert abs(b.rgf - a.rgf) < 0.0005
    assert b.airflow_kg_s == pytest.approx(a.airflow_kg_s, rel=2e-3)
    assert b.t_ivc_k == pytest.approx(a.t_ivc_k, abs=0.5)


def test_step_halving_with_overflow(sim, engine):
    """< 0.05 % RGF between 0.5 and 0.25 deg when the intake pipe overflows."""
    inp = _case(sim, engine, 308, 443, 0.90, 1400, int_pipe_volume_m3=0.03e-3, int_runner_cells=0)
    a = sim.run(inp, tol=1e-8, max_cycles=80)
    b = SingleCylinderSim(engine, step_deg=0.25).run(inp, tol=1e-7, max_cycles=80)
    assert a.balance["m_int_overflow_kg"] > 0.0
    assert abs(b.rgf - a.rgf) < 0.0005
    assert b.airflow_kg_s == pytest.approx(a.airflow_kg_s, rel=2e-3)


def test_port_heating_matches_the_test_cell_runner(tmp_path, engine, sim):
    """Independent reference: the test cell's own 1-D runner (its pipe friction and
    wall heat transfer, exact valve boundary), made uniform (0.42 m x 45 mm, 0.67 L, the
    core's pipe of the same size) with a plenum large enough to
    hold MAP, at case 6 (little backflow). Raising both runner walls from T_int to the
    393 K port temperature warms the charge at IVC by the same amount in both codes
    within a factor of two. Measured 2026-12-12: test cell +14.7 K, core +9.1 K (the
    runner's pulsating flow transfers more heat than the core's correlation on the mean
    through-flow); with a 105 mm x 47 mm runner and a pipe of that size +3.1 / +2.6 K;
    before the core heated the through-flow, +0 K."""
    import yaml
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import TESTCELL_DIR, MultiCylinderEngine

    def cell(t_wall):
        c = yaml.safe_load((TESTCELL_DIR / "gm42_l6.yaml").read_text())
        c["intake"]["runner"].update(length_m=0.42, d_in_m=0.045, d_out_m=0.045, t_wall_in_k=t_wall,
                                     t_wall_out_k=t_wall)
        c["exhaust"]["runner"].update(length_m=0.075, d_in_m=0.040, d_out_m=0.040)
        c["intake"].update(transducer_from_valve_m=0.1, injector_from_valve_m=0.05)
        c["exhaust"].update(transducer_from_valve_m=0.07, thermocouple_from_valve_m=0.07)
        c["intake"]["plenum"].update(volume_m3=30 * c["intake"]["plenum"]["volume_m3"], h_a_w_k=0.0)
        c["exhaust"]["collector"]["volume_m3"] *= 100.0
        c["exhaust"]["restriction_area_m2"] *= 5.0
        p = tmp_path / f"cell_{t_wall:.0f}.yaml"
        p.write_text(yaml.safe_dump(c))
        return MultiCylinderEngine.from_config("gm42_l6", testcell=p, single_cylinder=True)

    op = load_cases("gm42_l6")["6"]
    ip, ep = op.phases(engine)
    t_int = 298.15
    models = {"mixed": dict(int_runner_cells=0), "runner": dict(int_runner_cells=6, int_runner_inertia=True)}
    runs = []
    for tw in (t_int, 393.15):
        r = cell(tw).run_to_convergence(op, max_cycles=60)
        L = r.last
        assert float(np.mean(L.t_int_k)) == pytest.approx(t_int, abs=1.0)
        inp = dataclasses.replace(sim.default_inputs(), rpm=op.rpm, p_int_pa=L.map_pa, p_exh_pa=L.pexh_pa,
                                  t_int_k=t_int, intake_phase_deg=ip, exhaust_phase_deg=ep,
                                  intake_cam=op.intake_cam, exhaust_cam=op.exhaust_cam, afr=14.5,
                                  t_wall_int_port_k=tw, t_wall_int_runner_far_k=tw,   # a uniform wall, as here
                                  int_pipe_volume_m3=0.25 * np.pi * 0.045 ** 2 * 0.42, int_port_diameter_m=0.045)
        core = {k: sim.run(dataclasses.replace(inp, **m), tol=1e-7, max_cycles=80).t_ivc_k for k, m in models.items()}
        runs.append((float(np.mean(L.t_ivc_k)), core))
    d_tc = runs[1][0] - runs[0][0]
    assert d_tc > 1.0
    ratio = {k: (runs[1][1][k] - runs[0][1][k]) / d_tc for k in models}
    print("core / test cell warming:", ratio, "test cell", d_tc)
    assert 0.5 < ratio["mixed"] < 1.4, ratio
    assert 0.5 < ratio["runner"] < 1.4, ratio


@pytest.mark.parametrize("runner_d_m", [None, 0.0386])
def test_runner_column_on_the_port_volume_rings_at_the_helmholtz_frequency(engine, runner_d_m):
    """Column inertia: with both valves shut, a port (runner cell 0) pressure 2 kPa above the
    boundary's sets the runner column ringing on the port volume. Textbook Helmholtz
    resonator: omega = c sqrt(A / (L V_port)), c = sqrt(gamma R T), A the runner's area, L = V/A
    the column length of a runner of the intake-pipe volume V, V_port = V/N. The pressure
    trace's period (zero crossings of p_0 - p_boundary) must match within 2 %, and the
    oscillation decays (wall friction) without growing. runner_d_m: the engine file's
    imaginary_pipes.intake_diameter_m (None: absent, the runner has the port's diameter)."""
    n = 6
    engine = dataclasses.replace(engine, intake_pipe_diameter_m=runner_d_m)
    sim = SingleCylinderSim(engine, step_deg=0.5)
    inp = sim._resolve(SimInputs(rpm=1500, p_int_pa=1.0e5, t_int_k=298.15, p_exh_pa=1.0e5, ht_mult_cyl=0.0,
                                 ht_mult_exh_pipe=0.0, ht_mult_int_pipe=0.0, injection="di",
                                 injection_start_deg=-300.0, injection_duration_deg=10.0,
                                 int_runner_cells=n, int_runner_inertia=True))
    g, prof, inc, info, st = fixed_valve_setup(sim, inp)
    x = st.x
    x[K.RUN:K.RUN + 5] *= 1.02           # the port cell 2 % denser at the same temperature
    X = np.zeros(K.NX)
    X[:K.NSTATE] = x
    tr = np.zeros((K.NTRACE, sim.n + 1))
    par = sim._params(inp, g, info, st)
    K.run_cycle(X, prof, inc, g.C, par, tr, np.zeros(9), np.zeros(5), np.zeros(5), np.zeros(sim.n, np.int64))
    dp = tr[K.T_P0] - 1.0e5
    t = sim.theta / (6.0 * inp.rpm)
    s = np.nonzero(np.diff(np.sign(dp)) != 0)[0]
    # crossing instants by linear interpolation, period from the mean spacing of the first ones
    tc = t[s] - dp[s] * (t[s + 1] - t[s]) / (dp[s + 1] - dp[s])
    period = 2.0 * np.mean(np.diff(tc[:40]))
    R = R_mass(np.array([1.0, 0.0, 0.0]), g.C)      # DI: the runner holds air
    cp = _air_cp(298.15, g.C)
    c = np.sqrt(cp / (cp - R) * R * 298.15)
    d = engine.intake.port_diameter_m if runner_d_m is None else runner_d_m
    area = 0.25 * np.pi * d * d
    v = engine.intake_pipe_volume_m3
    omega = c * np.sqrt(area / ((v / area) * (v / n)))
    assert period == pytest.approx(2.0 * np.pi / omega, rel=0.02)
    first = np.abs(dp[: len(dp) // 4]).max()
    last = np.abs(dp[3 * len(dp) // 4:]).max()
    assert 0.0 < last < first
