"""SingleCylinderSim: conservation, textbook limits, step convergence, plausibility.

References are independent of the code under test: Cantera for the isentropic
compression, trapezoidal p dV of the output trace for the work, the closed
first law for the energy balance.
"""

import numpy as np
import pytest

from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.polytropic import polytropic_exponent
from residual_estimator_ros.physics.single_cylinder import SimInputs, SingleCylinderSim

from helpers.core_setup import fixed_valve_setup


def case_inputs(sim, engine, ivo, evc, map_bar, rpm, **kw):
    ip, ep = engine.phases_from_events(ivo, evc)
    return sim.default_inputs(rpm=rpm, p_int_pa=map_bar * 1e5, p_exh_pa=1.0e5, intake_phase_deg=ip,
                              exhaust_phase_deg=ep, **kw)


@pytest.fixture(scope="module")
def case8(sim, engine):
    inp = case_inputs(sim, engine, 308, 443, 0.90, 1400, blowby_fraction=0.02)
    return inp, sim.run(inp, tol=1e-8, max_cycles=80)


@pytest.fixture(scope="module")
def case6(sim, engine):
    inp = case_inputs(sim, engine, 350, 406, 0.89, 1400)
    return inp, sim.run(inp)


@pytest.fixture(scope="module")
def case6_mixed(sim, engine):
    """Case 6 with the mixed intake pipe (int_runner_cells = 0), whose port heat is booked apart."""
    inp = case_inputs(sim, engine, 350, 406, 0.89, 1400, int_runner_cells=0)
    return inp, sim.run(inp)


def test_mass_balance_converged_cycle(case8):
    inp, r = case8
    assert r.converged
    b = r.balance
    # bookkeeping inside the cycle (system = cylinder + both imaginary pipes + intake upstream store)
    assert abs(b["mass_residual_rel"]) < 1e-12
    # converged cycle: what enters leaves (fresh charge + fuel = exhaust + blowby)
    assert abs(b["mass_in_out_rel"]) < 1e-6
    assert b["mass_out_kg"] > 0
    m = r.m_trap_kg
    for sp in ("air", "fuel", "burned"):
        # each stream closes: in + formed = out + change, with no outflow at the intake boundary
        res = b[f"{sp}_in_kg"] + b[f"{sp}_formed_kg"] - b[f"{sp}_out_kg"] - b[f"{sp}_change_kg"]
        assert abs(res) < 1e-12 * m, sp
        assert abs(b[f"{sp}_change_kg"]) < 1e-6 * m, sp           # cyclically converged
    # conversion at the cycle's AFR: burned gas formed = (1 + AFR) x fuel burned
    assert b["burned_formed_kg"] == pytest.approx((1.0 + inp.afr) * b["fuel_burned_kg"], rel=1e-12)
    # converged: the burned gas that leaves through the exhaust (net of what comes back from its far
    # field) and the blowby is what the combustion formed
    assert b["burned_out_kg"] - b["burned_in_kg"] == pytest.approx(b["burned_formed_kg"], rel=1e-5)
    # all fresh air drawn at the intake boundary (the metered air) is trapped: none is lost
    assert r.m_air_kg == pytest.approx(r.airflow_kg_s * 120.0 / inp.rpm, rel=1e-6)


def test_energy_balance_with_trace_work(case8):
    _, r = case8
    b = r.balance
    w_trace = float(np.trapezoid(r.p_pa, r.v_m3))
    assert w_trace == pytest.approx(b["work_j"], rel=2e-4)
    # first law of the cylinder over the cycle, work from the output p-V trace.
    # Enthalpies are absolute (with formation enthalpy), so the fuel's chemical
    # energy (LHV x burned fuel) is inside h_in - h_out + dU; the sensible form
    # "fuel energy = W + Q + H_out - H_in + dU" is the same identity.
    res = b["du_cyl_j"] - (b["h_cyl_in_j"] - b["h_cyl_out_j"] - w_trace - b["q_wall_cyl_j"])
    assert abs(res) < 1e-3 * b["fuel_energy_j"]
    # fuel energy (LHV x burned fuel) is of the size of work + wall heat + exhaust loss
    assert 0.2 < (w_trace + b["q_wall_cyl_j"]) / b["fuel_energy_j"] < 0.8
    # intake side (pipe store, upstream store, flow through the pipe) at constant boundary pressure:
    # boundary enthalpy + port wall heat (through-flow and stored gas) + backflow from the cylinder
    # = enthalpy into the cylinder + change of the stores
    res_i = (b["h_int_boundary_in_j"] + b["q_int_port_flow_j"] + b["q_int_pipe_j"] + b["h_int_valve_rev_j"]
             - b["h_int_valve_fwd_j"] - b["dh_int_stores_j"])
    assert abs(res_i) < 1e-9 * b["fuel_energy_j"]
    # the 393 K port wall heats the 298 K charge (runner: all of it q_int_pipe_j)
    assert b["q_int_port_flow_j"] + b["q_int_pipe_j"] > 0.0


def test_port_heat_against_the_intake_flow_trace(case6_mixed, sim, engine):
    """The port heat booked over a converged cycle against an estimate from the
    output intake-flow trace alone: each instant's forward flow heated with the
    closed-form effectiveness 1 - exp(-h A / (mdot cp)) (Colburn h, A = 4 V / D)
    from T_int towards the wall. The estimate assumes all forward flow comes from
    the boundary; at case 6 the intake backflow that returns from the pipe's store
    is < 2 % of the charge, so the two agree to a few %."""
    import dataclasses
    from residual_estimator_ros.physics.gas import cp_mass
    from residual_estimator_ros.physics.single_cylinder import _fresh_y
    inp, r = case6_mixed
    # the estimate starts from t_int: the fuel as vapour there (the film would cool the boundary)
    inp = dataclasses.replace(inp, port_fuel_model="manifold_vapour")
    r = sim.run(inp)
    b = r.balance
    assert b["m_int_valve_rev_kg"] < 0.02 * (r.m_air_kg + r.m_fuel_kg)
    inp_r = sim._resolve(inp)
    cp = float(cp_mass(inp_r.t_int_k, _fresh_y(inp_r), sim.gas(inp_r.fuel, inp_r.afr).C))
    d = engine.intake_runner_diameter_m   # the runner the engine file states (imaginary_pipes)
    area = 4.0 * engine.intake_pipe_volume_m3 / d
    md = np.clip(r.mdot_int_kg_s, 0.0, None)
    mu = 1.716e-5 * (inp_r.t_int_k / 273.15) ** 0.7
    fwd = md > 0
    h = np.full(md.shape, engine.pipe_h_min_w_m2k)
    h[fwd] = np.maximum(0.023 * (4.0 * md[fwd] / (np.pi * d * mu)) ** 0.8 * 0.7 ** (1.0 / 3.0)
                        * (mu * cp / 0.7) / d, engine.pipe_h_min_w_m2k)
    eps = np.zeros(md.shape)
    eps[fwd] = 1.0 - np.exp(-h[fwd] * area / (md[fwd] * cp))
    q_est = float(np.trapezoid(md * cp * eps * (inp_r.t_wall_int_port_k - inp_r.t_int_k),
                               dx=sim.step_deg / (6.0 * inp_r.rpm)))
    assert b["q_int_port_flow_j"] == pytest.approx(q_est, rel=0.03)
    cold = sim.run(dataclasses.replace(inp, ht_mult_int_pipe=0.0))
    assert cold.balance["q_int_port_flow_j"] == 0.0
    assert cold.t_ivc_k < r.t_ivc_k


def test_motored_adiabatic_closed_matches_cantera(sim):
    """Valves shut, no burn, no heat transfer: the trace must be the frozen
    isentrope of air (Cantera SV state, i.e. the integral of d ln p = -gamma(T)
    d ln V) and polyC the isentropic exponent over the window."""
    ct = pytest.importorskip("cantera")
    inp = sim._resolve(SimInputs(rpm=1500, ht_mult_cyl=0.0, ht_mult_exh_pipe=0.0, ht_mult_int_pipe=0.0))
    g, prof, inc, info, st = fixed_valve_setup(sim, inp)
    st.x[:] = 0.0
    T0, p0 = 900.0, 20e5
    V0 = prof[K.P_V, 0]
    y = np.array([1.0, 0.0, 0.0])
    from residual_estimator_ros.physics.gas import R_mass, u_mass
    m = p0 * V0 / (R_mass(y, g.C) * T0)
    st.x[0] = m
    st.x[4] = m * u_mass(T0, y, g.C)
    par = sim._params(inp, g, info, st)
    X = np.zeros(K.NX)
    X[:K.NSTATE] = st.x
    tr = np.zeros((K.NTRACE, sim.n + 1))
    K.run_cycle(X, prof, inc, g.C, par, tr, np.zeros(9), np.zeros(5), np.zeros(5), np.zeros(sim.n, np.int64))
    sol = ct.Solution("gri30.yaml")
    from residual_estimator_ros.physics.gas import AIR_X
    sol.TPX = T0, p0, AIR_X
    s0 = sol.entropy_mass
    th = sim.theta
    p_ref = np.empty_like(th)
    for i, V in enumerate(prof[K.P_V]):
        sol.SV = s0, V / m
        p_ref[i] = sol.P
    assert np.max(np.abs(tr[K.T_P] / p_ref - 1.0)) < 1e-4
    n_sim = polytropic_exponent(th, tr[K.T_P], prof[K.P_V])
    n_ref = polytropic_exponent(th, p_ref, prof[K.P_V])
    sel = (th >= -90) & (th <= -60)
    gammas = []
    for V in prof[K.P_V][sel]:
        sol.SV = s0, V / m
        gammas.append(sol.cp_mass / sol.cv_mass)
    assert n_sim == pytest.approx(n_ref, abs=2e-4)
    assert n_sim == pytest.approx(np.mean(gammas), abs=0.002)
    # and the cycle closes on itself (reversible)
    assert tr[K.T_P][-1] == pytest.approx(p0, rel=1e-5)


def test_step_halving_changes_rgf_little(engine, sim, case8):
    inp, r = case8
    fine = SingleCylinderSim(engine, step_deg=0.25).run(inp, tol=1e-7, max_cycles=80)
    assert abs(fine.rgf - r.rgf) < 0.0005           # < 0.05 % RGF
    assert fine.airflow_kg_s == pytest.approx(r.airflow_kg_s, rel=2e-3)


def test_plausibility_case8(case8):
    # GM 4.2 L, EIVC, IVO 308 / EVC 443 (135 deg overlap), MAP 0.90 bar, 1400 rpm,
    # constant Pexh 1.0 bar: large exhaust backflow and blow-through to the intake.
    # Accepted: RGF 0.20-0.65, fresh-air VE 0.15-0.50, exhaust TC 700-1000 K,
    # polyC 1.25-1.36, gross IMEP 1.5-5 bar.
    _, r = case8
    assert 0.20 < r.rgf < 0.65
    assert 0.15 < r.volumetric_efficiency < 0.50
    assert 700.0 < r.t_exh_tc_k < 1000.0
    assert r.t_exh_tc_k < r.t_exh_gas_k          # radiation/conduction losses read low
    assert 1.25 < r.polyc < 1.36
    assert 1.5e5 < r.imep_gross_pa < 5e5
    assert r.rgf_no_fuel > r.rgf


def test_plausibility_case6(case6):
    # IVO 350 / EVC 406 (56 deg overlap), MAP 0.89 bar, 1400 rpm, 10 bar NMEP in the
    # paper. Accepted: RGF 0.04-0.15, VE 0.65-0.95, exhaust TC 850-1200 K, net IMEP 7-12 bar.
    _, r = case6
    assert r.converged and r.cycles < 15
    assert 0.04 < r.rgf < 0.15
    assert 0.65 < r.volumetric_efficiency < 0.95
    assert 850.0 < r.t_exh_tc_k < 1200.0
    assert 7e5 < r.imep_net_pa < 12e5


def test_trends_overlap_and_map(sim, engine, case6):
    _, r6 = case6
    more_overlap = sim.run(case_inputs(sim, engine, 330, 426, 0.89, 1400))
    lower_map = sim.run(case_inputs(sim, engine, 350, 406, 0.60, 1400))
    assert more_overlap.rgf > r6.rgf
    assert lower_map.rgf > r6.rgf


def test_warm_start_converges_fast(sim, case6):
    inp, r = case6
    w = sim.run(inp, warm=r.state)
    assert w.cycles == 1                     # compared with the warm state's last cycle
    assert w.rgf == pytest.approx(r.rgf, abs=2e-5)
    import dataclasses
    w2 = sim.run(dataclasses.replace(inp, p_int_pa=inp.p_int_pa * 1.01), warm=r.state)
    assert w2.converged and w2.cycles <= 4


def test_residual_modes_move_rgf(sim, engine, case6):
    inp, r = case6
    m = r.m_trap_kg
    import dataclasses
    up_a = sim.run(dataclasses.replace(inp, resid_mode="a_intake_backflow", resid_source_kg=0.05 * m))
    up_late = sim.run(dataclasses.replace(inp, resid_mode="a_late_evc", resid_source_kg=0.05 * m))
    up_b = sim.run(dataclasses.replace(inp, resid_mode="b", backflow_area_scale_exh=2.0,
                                       backflow_area_scale_int=2.0))
    for x in (up_a, up_late, up_b):
        assert x.converged
        assert x.rgf > r.rgf + 0.005
    dn = sim.run(dataclasses.replace(inp, resid_mode="a_late_evc", resid_source_kg=-0.02 * m))
    assert dn.rgf < r.rgf
    with pytest.raises(ValueError, match="negative valve overlap"):
        sim.run(dataclasses.replace(inp, resid_mode="a_nvo", resid_source_kg=1e-5))
    with pytest.raises(ValueError):
        sim.run(dataclasses.replace(inp, resid_mode="c", resid_source_kg=1e-5))


def test_nvo_source(sim, engine):
    inp = case_inputs(sim, engine, 410, 360, 0.42, 1200)       # case 23
    base = sim.run(inp)
    import dataclasses
    up = sim.run(dataclasses.replace(inp, resid_mode="a_nvo", resid_source_kg=0.03 * base.m_trap_kg))
    assert up.rgf > base.rgf + 0.01
    assert base.rgf > 0.08            # 50 deg NVO at 0.42 bar MAP traps a fair amount


def test_bad_inputs_rejected(sim):
    with pytest.raises(ValueError):
        sim.run(sim.default_inputs(p_int_pa=-1.0))
    with pytest.raises(ValueError):
        sim.run(sim.default_inputs(resid_mode="zz"))
    with pytest.raises(ValueError):
        sim.run(sim.default_inputs(ca50_deg=-200.0))


def test_phaser_helper_roundtrip(engine):
    ip, ep = engine.phases_from_events(308, 443)
    ivo, ivc = engine.intake_events(ip)
    evo, evc = engine.exhaust_events(ep)
    assert ivo == pytest.approx(308) and evc == pytest.approx(443)
    assert ivc == pytest.approx(518)
    ip2, _ = engine.phases_from_events(290, 406, intake_cam="conventional")
    assert engine.intake_events(ip2, "conventional")[0] == pytest.approx(290)
    with pytest.raises(ValueError):
        engine.phases_from_events(200, 443)


def test_phaser_helper_other_engines():
    d = load_engine("diesel05_sc")
    ip, ep = d.phases_from_events(355.0, 370.0 - 64.0)      # exhaust cam advanced 64 deg
    assert ip == pytest.approx(0.0) and ep == pytest.approx(-64.0)
    g = load_engine("gdi16_i4")
    ip, _ = g.phases_from_events(375.0 - 65.0, 380.0)       # full 65 deg intake advance
    assert ip == pytest.approx(65.0)
    with pytest.raises(ValueError):
        g.phases_from_events(375.0 - 70.0, 380.0)


def test_diesel_di_definitions_differ():
    e = load_engine("diesel05_sc")
    s = SingleCylinderSim(e, 0.5)
    r = s.run(s.default_inputs(rpm=1500, p_int_pa=1.1e5, p_exh_pa=1.2e5, exhaust_phase_deg=-64.0, afr=40.0,
                               ca50_deg=8.0, burn_10_90_deg=25.0))
    assert r.converged
    assert 0.2 < r.rgf < 0.7
    assert r.rgf_no_fuel > r.rgf
    assert r.m_fuel_kg == pytest.approx(r.m_air_kg / 40.0, rel=1e-3)


def test_port_pressure_traces(sim, case6):
    import dataclasses
    inp, r = case6
    th = np.arange(-360.0, 360.0, 1.0)
    flat = sim.run(dataclasses.replace(inp, trace_theta_deg=th, p_int_trace_pa=np.full(th.size, 7e4),
                                       p_exh_trace_pa=np.full(th.size, 1.3e5)))
    # flat traces are re-centred on p_int_pa / p_exh_pa: identical to constant boundaries
    assert flat.rgf == pytest.approx(r.rgf, abs=1e-9)
    wave = 0.1e5 * np.sin(np.deg2rad(3 * th))      # 3rd order (six-cylinder firing frequency / 2)
    pulsed = sim.run(dataclasses.replace(inp, trace_theta_deg=th, p_int_trace_pa=0.89e5 + wave,
                                         p_exh_trace_pa=1.0e5 - wave))
    assert pulsed.converged
    assert abs(pulsed.balance["mass_in_out_rel"]) < 1e-4
    assert abs(pulsed.rgf - r.rgf) > 1e-4           # the pulsation matters
    assert abs(pulsed.rgf - r.rgf) < 0.1
    with pytest.raises(ValueError):
        sim.run(dataclasses.replace(inp, p_int_trace_pa=np.full(th.size, 7e4)))   # no theta


def test_default_inputs_lash_is_nominal_and_lash_moves_events(sim, case6):
    import dataclasses
    inp, r = case6
    assert sim.default_inputs().valve_lash_m == pytest.approx(0.08e-3)
    more = sim.run(dataclasses.replace(inp, valve_lash_m=0.12e-3))
    assert more.converged and more.theta_ivc_deg < r.theta_ivc_deg   # intake closes earlier


def test_di_energy_balance_and_source_mode(sim):
    e = load_engine("diesel05_sc")
    s = SingleCylinderSim(e, 0.5)
    inp = s.default_inputs(rpm=1500, p_int_pa=1.1e5, p_exh_pa=1.2e5, exhaust_phase_deg=-64.0, afr=40.0,
                           ca50_deg=8.0, burn_10_90_deg=25.0)
    base = s.run(inp, tol=1e-8, max_cycles=80)
    import dataclasses
    src = s.run(dataclasses.replace(inp, resid_mode="a_nvo", resid_source_kg=0.02 * base.m_trap_kg),
                tol=1e-8, max_cycles=80)
    for r in (base, src):
        b = r.balance
        w = float(np.trapezoid(r.p_pa, r.v_m3))
        res = b["du_cyl_j"] - (b["h_cyl_in_j"] - b["h_cyl_out_j"] - w - b["q_wall_cyl_j"])
        assert abs(res) < 1e-3 * b["fuel_energy_j"]
        assert abs(b["mass_in_out_rel"]) < 1e-6
    assert src.rgf > base.rgf


def test_plot_writes_png(case6, tmp_path):
    from residual_estimator_ros.physics.plots import plot_sim
    _, r = case6
    out = tmp_path / "sim.png"
    plot_sim(r, str(out), "case 6")
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize("eta", [1.0, 0.9])
def test_burned_species_residual_vs_not_fresh(sim, engine, eta):
    """Burned species at IVC vs trapped-minus-fresh: at stoichiometric AFR the exhaust is
    burned gas plus the unburned share 1 - eta of the charge (mass balance of the conversion),
    so the carried-over residual is that share unburned: m_burned = eta * m_resid."""
    from residual_estimator_ros.physics.gas import stoich_afr
    # without blowby: blowby takes mostly unburned charge out before the exhaust, a second term
    inp = case_inputs(sim, engine, 335, 385, 0.89, 1400, afr=stoich_afr("gasoline"), combustion_efficiency=eta,
                      blowby_fraction=0.0)
    res = sim.run(inp, tol=1e-8, max_cycles=80)
    assert res.m_trap_ivc_kg == pytest.approx(res.m_air_kg + res.m_fuel_kg + res.m_resid_kg, rel=1e-6)
    assert res.m_burned_ivc_kg == pytest.approx(eta * res.m_resid_kg, rel=0.01)


def test_thermocouple_gas_cools_to_the_wall_between_pulses():
    """Gas at rest in a pipe of diameter d: dT/dt = -4 h (T - T_w) / (rho cp d), so over an
    empty-store interval T - T_w decays as exp(-4 h t / (rho cp d)) from the last flowing
    sample; flowing samples are untouched; the interval may wrap round the cycle end."""
    from residual_estimator_ros.physics.single_cylinder import _tc_gas_between_pulses
    n, dt, h, d, tw = 720, 1e-4, 25.0, 0.04, 673.0
    rho, cp = np.full(n, 0.37), np.full(n, 1200.0)
    t_gas = np.full(n, 1050.0)
    t_gas[100:200] = np.linspace(1200.0, 980.0, 100)
    empty = np.ones(n, bool)
    empty[100:200] = False
    out = _tc_gas_between_pulses(t_gas, empty, rho, cp, tw, h, d, dt)
    np.testing.assert_array_equal(out[100:200], t_gas[100:200])
    k = 4.0 * h / (0.37 * 1200.0 * d)
    j = np.arange(1, n - 100 + 1)                    # samples after the last flowing one (199), wrapping
    idx = (199 + j) % n
    np.testing.assert_allclose(out[idx], tw + (980.0 - tw) * np.exp(-k * dt * j), rtol=1e-12)
    # no heat transfer or no empty store: unchanged
    np.testing.assert_array_equal(_tc_gas_between_pulses(t_gas, empty, rho, cp, tw, 0.0, d, dt), t_gas)
    np.testing.assert_array_equal(_tc_gas_between_pulses(t_gas, np.zeros(n, bool), rho, cp, tw, h, d, dt), t_gas)


def test_woschni_c1_by_period_in_nvo_recompression():
    """woschni_c1_by_period: C1 by the cycle's period (gas exchange EVO -> IVC: 6.18, high
    pressure IVC -> EVO: 2.28; the default) gives a closed NVO recompression the gas-exchange
    value; the valve-state rule (False) gives it 2.28. With positive overlap both are the same profile."""
    import dataclasses

    from residual_estimator_ros.physics.heat_transfer import WOSCHNI_C1_CLOSED, WOSCHNI_C1_GAS_EXCHANGE

    e = load_engine("diesel05_sc")
    s = SingleCylinderSim(e, 0.5)
    inp = s.default_inputs(rpm=1500, p_int_pa=1.1e5, p_exh_pa=1.2e5, exhaust_phase_deg=-64.0, afr=40.0,
                           ca50_deg=8.0, burn_10_90_deg=25.0)
    assert inp.woschni_c1_by_period is None   # default: WOSCHNI_C1_BY_PERIOD (the period rule since 2026-12-18)
    old = dataclasses.replace(inp, woschni_c1_by_period=False)
    inp = dataclasses.replace(inp, woschni_c1_by_period=True)
    prof, _, _ = s._setup(s._resolve(inp))
    prof_old, _, _ = s._setup(s._resolve(old))
    th = s.theta
    shut = prof[K.P_CLOSED] > 0
    nvo = shut & (th > 180.0)              # both valves shut before gas-exchange TDC: the NVO recompression
    main = shut & (th > -180.0) & (th < 90.0)   # compression and combustion
    assert nvo.sum() > 20 and main.sum() > 100
    assert np.all(prof[K.P_C1][nvo] == WOSCHNI_C1_GAS_EXCHANGE)
    assert np.all(prof_old[K.P_C1][nvo] == WOSCHNI_C1_CLOSED)
    assert np.all(prof[K.P_C1][main] == WOSCHNI_C1_CLOSED) and np.all(prof_old[K.P_C1][main] == WOSCHNI_C1_CLOSED)
    # the recompression loses more heat: a cooler retained charge, and the first law still closes
    new_r, old_r = s.run(inp, tol=1e-8, max_cycles=80), s.run(old, tol=1e-8, max_cycles=80)
    j = np.argmin(abs(new_r.theta_deg - 355.0))
    assert new_r.t_k[j] < old_r.t_k[j] - 5.0
    b = new_r.balance
    res = b["du_cyl_j"] - (b["h_cyl_in_j"] - b["h_cyl_out_j"] - float(np.trapezoid(new_r.p_pa, new_r.v_m3))
                           - b["q_wall_cyl_j"])
    assert abs(res) < 1e-3 * b["fuel_energy_j"]
    # positive overlap (GM case 8): the valves are open exactly from EVO to IVC, one profile
    g = load_engine("gm42_l6")
    sg = SingleCylinderSim(g, 0.5)
    i8 = case_inputs(sg, g, 308, 443, 0.90, 1400)
    p8, _, _ = sg._setup(sg._resolve(i8))
    p8_old, _, _ = sg._setup(sg._resolve(dataclasses.replace(i8, woschni_c1_by_period=False)))
    assert np.array_equal(p8[K.P_C1], p8_old[K.P_C1])


@pytest.fixture(scope="module")
def nvo_store():
    """The diesel's NVO backflow point at 64 deg exhaust advance, where the runner overflows into
    the upstream store: (sim, inputs, run with the adiabatic store, run at the manifold temperature)."""
    import dataclasses

    s = SingleCylinderSim(load_engine("diesel05_sc"), 0.5)
    inp = s.default_inputs(rpm=1500, p_int_pa=1.1e5, p_exh_pa=1.5e5, exhaust_phase_deg=-64.0, afr=40.0,
                           ca50_deg=8.0, burn_10_90_deg=25.0, t_int_k=330.0)
    off = s.run(dataclasses.replace(inp, int_store_at_manifold_temperature=False), tol=1e-8, max_cycles=80)
    on = s.run(dataclasses.replace(inp, int_store_at_manifold_temperature=True), tol=1e-8, max_cycles=80)
    return s, inp, off, on


def _intake_first_law_residual(r):
    b = r.balance
    return (b["h_int_boundary_in_j"] + b["q_int_port_flow_j"] + b["q_int_pipe_j"] + b["h_int_valve_rev_j"]
            - b["h_int_valve_fwd_j"] - b["dh_int_stores_j"])


def test_int_store_at_manifold_temperature(nvo_store):
    """int_store_at_manifold_temperature: gas pushed beyond the runner (here the diesel's NVO
    backflow at 64 deg exhaust advance) returns from the upstream store at the manifold
    temperature t_int_k instead of its own; its burned mass is kept, the enthalpy difference is
    booked as q_int_port_flow_j, so the intake side's first law still closes, and the charge
    at IVC is cooler than with the adiabatic store (whose gas is far hotter than the manifold)."""
    _, inp, off, on = nvo_store
    assert inp.int_store_at_manifold_temperature is None   # default: INT_STORE_AT_MANIFOLD_T
    assert off.converged and on.converged
    # the runner overflows at this point: gas sits in the upstream store at the cycle's end
    assert on.balance["m_int_upstream_store_kg"] > 0.1 * on.m_trap_kg
    assert off.balance["q_int_port_flow_j"] == 0.0                   # runner model: nothing booked there
    assert on.balance["q_int_port_flow_j"] < 0.0                     # the store gas gives heat to the manifold
    for r in (off, on):
        b = r.balance
        assert abs(_intake_first_law_residual(r)) < 1e-6 * b["fuel_energy_j"]
        assert abs(b["mass_residual_rel"]) < 1e-12
        assert abs(b["burned_change_kg"]) < 1e-6 * r.m_trap_kg      # cyclically converged, burned gas kept
    assert on.t_ivc_k < off.t_ivc_k - 5.0


def test_intake_side_defaults_of_the_shipped_engines():
    """The shipped engine files state the runner's wall at its plenum end (thermal.
    t_wall_int_runner_far_k, the runner model's far-end wall instead of the manifold air) and the
    store returns at the manifold temperature by default; an explicit value still wins."""
    import dataclasses

    from residual_estimator_ros.physics import single_cylinder as sc

    assert sc.INT_STORE_AT_MANIFOLD_T is True
    for name in ("gm42_l6", "diesel05_sc", "gdi16_i4"):
        s = SingleCylinderSim(load_engine(name), 1.0)
        assert s.engine.thermal["t_wall_int_runner_far_k"] == 320.0
        r = s._resolve(s.default_inputs(t_int_k=305.0))
        assert r.t_wall_int_runner_far_k == 320.0
        g = s.gas(r.fuel, r.afr)
        info = s._setup(r)[2]
        par = s._params(r, g, info, s._cold_state(r, g, info))
        assert par[K.Q_TW_FAR] == 320.0 and par[K.Q_UPS_AT_TINT] == 1.0
        r2 = s._resolve(dataclasses.replace(s.default_inputs(t_int_k=305.0), t_wall_int_runner_far_k=300.0))
        assert r2.t_wall_int_runner_far_k == 300.0


def test_mixing_plenum_between_the_adiabatic_store_and_the_manifold_temperature(nvo_store):
    """int_plenum_mix_volume_m3: gas pushed beyond the runner mixes with the plenum's manifold gas
    (this volume at P_int, t_int_k) and returns at the mixing-cup temperature. Its limits are the
    two store models (volume 0: the adiabatic store, bit for bit; an infinite plenum: the store at
    the manifold temperature); between them the charge at IVC lies between theirs; mass, burned gas
    and the intake side's first law close (the heat the gas leaves with the plenum's gas booked as
    q_int_port_flow_j, as the manifold's heat exchange)."""
    import dataclasses

    s, inp, off, on = nvo_store
    assert s.engine.intake_plenum_mix_volume_m3 == 0.0      # the shipped files: no mixing plenum
    kw = dict(int_store_at_manifold_temperature=False)
    pars = []
    for v in (0.0, None):
        r = s._resolve(dataclasses.replace(inp, int_plenum_mix_volume_m3=v, **kw))
        g = s.gas(r.fuel, r.afr)
        info = s._setup(r)[2]
        pars.append(s._params(r, g, info, s._cold_state(r, g, info)))
    assert pars[0][K.Q_UPS_MIX_KG] == 0.0 and np.array_equal(pars[0], pars[1])   # volume 0: the adiabatic store
    big = s.run(dataclasses.replace(inp, int_plenum_mix_volume_m3=1.0e6, **kw), tol=1e-8, max_cycles=80)
    mid = s.run(dataclasses.replace(inp, int_plenum_mix_volume_m3=0.3e-3, **kw), tol=1e-8, max_cycles=80)
    assert big.converged and mid.converged
    # an infinite plenum: the store at the manifold temperature (the same gas, to the tolerance)
    assert abs(big.m_trap_kg / on.m_trap_kg - 1.0) < 1e-6
    assert abs(big.rgf - on.rgf) < 1e-6 and abs(big.t_ivc_k - on.t_ivc_k) < 1e-3
    assert big.balance["q_int_port_flow_j"] == pytest.approx(on.balance["q_int_port_flow_j"], rel=1e-4)
    # a plenum of the runner's size: between the two, and it does mix (not at either limit)
    assert on.t_ivc_k + 1.0 < mid.t_ivc_k < off.t_ivc_k - 1.0
    assert on.balance["q_int_port_flow_j"] < mid.balance["q_int_port_flow_j"] < 0.0
    for r in (big, mid):
        b = r.balance
        assert abs(_intake_first_law_residual(r)) < 1e-6 * b["fuel_energy_j"]
        assert abs(b["mass_residual_rel"]) < 1e-12
        assert abs(b["burned_change_kg"]) < 1e-6 * r.m_trap_kg      # burned gas kept, cyclically converged
    with pytest.raises(ValueError, match="int_plenum_mix_volume_m3"):
        s.run(dataclasses.replace(inp, int_plenum_mix_volume_m3=-1e-3))


def _check_pipes_key(tmp_path, d: dict, key: str, cases, read) -> None:
    """Engine file ``d`` with imaginary_pipes.``key`` set to each value: accepted ones load as
    ``read`` gives them back, refused ones raise a ValueError naming the key."""
    import yaml

    p = tmp_path / "e.yaml"
    for val, ok in cases:
        d["imaginary_pipes"][key] = val
        p.write_text(yaml.safe_dump(d))
        if ok:
            assert read(load_engine(p)) == val
        else:
            with pytest.raises(ValueError, match=key):
                load_engine(p)


def test_engine_file_plenum_volume_checked(tmp_path):
    """imaginary_pipes.intake_plenum_mix_volume_m3 in an engine file: read as the plenum's
    default volume; a negative or non-numeric value is refused naming the key."""
    import yaml

    from residual_estimator_ros.paths import config_dir

    d = yaml.safe_load((config_dir() / "engines" / "gm42_l6.yaml").read_text())
    _check_pipes_key(tmp_path, d, "intake_plenum_mix_volume_m3", ((0.5e-3, True), (-1e-3, False), ("big", False)),
                     lambda e: e.intake_plenum_mix_volume_m3)


def test_thermocouple_downstream_of_the_valve_sees_the_gas_in_front_of_the_blowdown(engine, case8):
    """The engine file's thermocouple.from_valve_m (an option): the bead sees the gas at that place in flow
    order, so the first gas past it after EVO is the cooled gas that sat in front of it, not
    the blowdown at the mixed pipe's state; the reading is therefore lower than at the valve and
    the cycle itself (masses, RGF) is the same (the probe only reads the exhaust)."""
    import dataclasses

    from residual_estimator_ros.physics import single_cylinder as scm

    assert engine.thermocouple.from_valve_m is None          # the shipped file: the mixed pipe (not adopted)
    inp, r = case8
    at_valve = engine
    engine = dataclasses.replace(engine, thermocouple=dataclasses.replace(engine.thermocouple, from_valve_m=0.10))
    seen: list = []
    orig = scm.thermocouple_reading

    def capture(dt, tg, *a):
        seen.append(np.array(tg))
        return orig(dt, tg, *a)

    scm.thermocouple_reading = capture
    try:
        r_probe = SingleCylinderSim(engine, step_deg=0.5).run(inp, tol=1e-8, max_cycles=80)
        r_valve = SingleCylinderSim(at_valve, step_deg=0.5).run(inp, tol=1e-8, max_cycles=80)
    finally:
        scm.thermocouple_reading = orig
    assert r_probe.rgf == pytest.approx(r_valve.rgf, abs=1e-12)
    assert len(seen) == 2                                             # one reading per run
    th = (r_probe.theta_deg + 360.0) % 720.0 - 360.0
    evo = np.argmax((r_probe.mdot_exh_kg_s < 0.0) & (th > 90.0))     # the blowdown starts
    first = slice(evo + 2, evo + 12)                                  # 5 deg into it
    assert np.all(seen[0][first] < r_probe.t_k[first] - 100.0)      # the probe: older, cooled gas
    assert np.mean(seen[1][first]) > np.mean(seen[0][first]) + 100.0   # at the valve: the blowdown
    assert 700.0 < r_probe.t_exh_tc_k < r_valve.t_exh_tc_k


def test_engine_file_intake_runner_diameter_checked(tmp_path):
    """imaginary_pipes.intake_diameter_m in an engine file: the cylinder-pressure method's
    runner diameter (absent: the intake port's), used for the runner's column and wall; zero,
    negative or non-numeric is refused naming the key."""
    import yaml

    from residual_estimator_ros.paths import config_dir

    d = yaml.safe_load((config_dir() / "engines" / "gdi16_i4.yaml").read_text())
    d["imaginary_pipes"].pop("intake_diameter_m", None)
    p = tmp_path / "e.yaml"
    p.write_text(yaml.safe_dump(d))
    e = load_engine(p)
    assert e.intake_pipe_diameter_m is None and e.intake_runner_diameter_m == e.intake.port_diameter_m
    _check_pipes_key(tmp_path, d, "intake_diameter_m", ((0.0386, True), (0.0, False), (-0.04, False), ("wide", False)),
                     lambda e: e.intake_runner_diameter_m)
