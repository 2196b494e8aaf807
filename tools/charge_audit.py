"""Mass, work and energy audit of the trapped charge: the estimator's core vs the test cell.

Measurements behind docs/findings/intrinsic_error.md (sections of 2026-12-17 on). Three sub-commands:

    .venv/bin/python tools/charge_audit.py fit RECORD.npz --truth shared|independent
                                                 [--boundary constant|int-trace|both-traces]
                                                 [--no-ht-fit] [--method port-pressure]
                                                 [--site manifold|air-box] [--t-int-k K]
                                                 [--cfg NAME=JSON ...]
    .venv/bin/python tools/charge_audit.py forward --engine gm42_l6 --case 10 --truth shared
                                                 [--dynamic-head-d-m 0.0373] [--cases-file FILE]
                                                 [--woschni-c1-by-period default|off|on|both]
                                                 [--core NAME=VALUE ...]
    .venv/bin/python tools/charge_audit.py unfitted RECORD.npz [--site air-box] [--dp-int-kpa 0 5 10]

``unfitted``: the core at constant boundaries P_int = MAP + dp, P_exh = measured (exhaust HT
multiplier 1, no residual control) on a record: airflow over the metered, RGF, trapped and
burned mass against the record's truth (how far the core's breathing is from the test cell's
before any fit).

``fit``: the estimator on a perfect-sensor test-cell record (as ``rgf intrinsic --record-dir``
writes them; ``--truth`` names the record's truth, so that the estimator is told where it measured
the intake air temperature, as ``rgf intrinsic`` tells it); prints one JSON line: error, trapped
masses (core at its solution / truth), piston work from gas-exchange TDC to IVC (core trace / the
record's true-pegged trace), fitted P_int - MAP, pegging offset, exhaust HT multiplier, backflow
area scale. ``--boundary`` imposes the record's port-pressure traces (re-centred on the fitted
means) as the core's boundaries.

``forward``: runs the test cell at the case (minutes), then the core, unfitted, at the measured
means with cylinder 1's own port-pressure traces as boundaries (``--dynamic-head-d-m``: plus
mdot^2 / (2 rho A^2) of the inflow at a port of that diameter, the stagnation pressure the
valve sees); prints RGF, airflow and the state at IVC of both, and the energy audit of the main
induction (exhaust valve closed .. IVC) with one formula on both traces:
U_b - U_a = h_in (m_b - m_a) - W - Q_wall (Woschni on the trace, the engine file's walls);
the states at the gas-exchange events, the intake backflow (mass and temperature both sides; the
core's burned fraction and re-inducted burned gas) and the core's upstream store at the cycle's
end. ``--core`` overrides a SimInputs field of the core (a variant under audit).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from residual_estimator_ros.estimate import simadapter as sa
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator, _Problem
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics import gas
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.heat_transfer import (WOSCHNI_C1_CLOSED, WOSCHNI_C1_GAS_EXCHANGE,
                                                          cylinder_wall_heat, woschni_h)


def _work(theta: np.ndarray, p: np.ndarray, v: np.ndarray, a: float, b: float) -> float:
    s = (theta >= a) & (theta <= b)
    return float(np.trapezoid(p[s], v[s]))


def _site(args: argparse.Namespace) -> str:
    """Where the estimator is told T_int was measured: --site, else the --truth's site."""
    if args.site is not None:
        return args.site
    if args.truth is None:
        raise SystemExit("charge_audit fit: give --truth independent|shared (or --site)")
    return truth_intake_temperature_site(args.truth, None)


def fit(args: argparse.Namespace) -> dict:
    """The estimator on a record; its final simulation against the record's truth."""
    rec = load_record(args.record)
    w, t = window_from_record(rec, cylinder=0)
    if args.t_int_k is not None:     # the estimator told another intake temperature (a sensitivity)
        w = dataclasses.replace(w, t_int_k=args.t_int_k)
    eng = load_engine(str(rec.engine))
    kw = {"compute_sigma": False, "fit_exhaust_ht": not args.no_ht_fit, "method": args.method,
          # where the record's truth measured T_int, as rgf intrinsic tells the estimator
          "intake_temperature_site": _site(args)}
    for kv in args.cfg:     # EstimatorConfig fields (JSON values), e.g. resid_mode="a", fallbacks=[]
        name, val = kv.split("=", 1)
        v = json.loads(val)
        kw[name] = tuple(v) if isinstance(v, list) else v
    est = ResidualEstimator(eng, EstimatorConfig(**kw))
    last: dict = {}
    run, inputs = sa.SimAdapter.run, sa.SimAdapter.inputs

    def run_capture(self, w_, model, c, afr, burn, cr, warm, max_cycles=None):
        out = run(self, w_, model, c, afr, burn, cr, warm, max_cycles)
        last.update(model=model, c=c, afr=afr, burn=burn, cr=cr, out=out)
        return out

    def inputs_traces(self, w_, model, c, afr, burn, cr):
        inp = inputs(self, w_, model, c, afr, burn, cr)
        kw_t: dict = {"trace_theta_deg": w_.theta_deg(), "p_int_trace_pa": np.asarray(w_.p_int_port_pa, float)}
        if args.boundary == "both-traces":
            kw_t["p_exh_trace_pa"] = np.asarray(w_.p_exh_port_pa, float)
        return dataclasses.replace(inp, **kw_t)

    sa.SimAdapter.run = run_capture
    if args.boundary != "constant":
        sa.SimAdapter.inputs = inputs_traces
    try:
        e = est.estimate(w)
        ad = est.adapter
        res = ad.sim.run(ad.inputs(w, last["model"], last["c"], last["afr"], last["burn"], last["cr"]),
                         warm=last["out"].state)
    finally:
        sa.SimAdapter.run, sa.SimAdapter.inputs = run, inputs
    a = rec.arrays
    ivc = ad.ivc_deg(w, last["model"])
    peg_true = t.pegging_offset_pa if np.isfinite(t.pegging_offset_pa) else 0.0
    th = w.theta_deg()
    out = last["out"]
    c = last["c"]
    return {"engine": str(rec.engine), "case": str(rec.case), "boundary": args.boundary,
            "error_pct": 100 * (e.rgf - t.rgf), "status": e.status,
            "m_trap_core_mg": 1e6 * res.m_trap_ivc_kg, "m_trap_true_mg": 1e6 * a["m_trap_kg"].mean(),
            "m_burned_core_mg": 1e6 * res.m_burned_ivc_kg, "m_resid_true_mg": 1e6 * a["m_resid_kg"].mean(),
            "work_tdc_ivc_core_j": _work(out.theta_deg, out.p_pa, out.v_m3, -360.0, ivc),
            "work_tdc_ivc_true_j": _work(th, w.mean_trace() + peg_true, ad.volume(th, last["cr"]), -360.0, ivc),
            "p_int_minus_map_kpa": (c.p_int_pa - w.map_pa) / 1e3,
            "p_exh_minus_measured_kpa": (c.p_exh_pa - w.pexh_pa) / 1e3,
            "pegging_offset_kpa": e.pegging_offset_pa / 1e3, "ht_mult_exh": c.ht_mult_exh_pipe,
            "backflow_area_scale": c.area_scale, "t_int_k": w.t_int_k,
            # the core's intake overflow beyond its runner into the upstream store (one cycle)
            "m_int_overflow_core_mg": 1e6 * res.balance.get("m_int_overflow_kg", float("nan")),
            "airflow_core_mg": 1e6 * res.airflow_kg_s * 120.0 / w.rpm,
            "t_ivc_core_k": res.t_ivc_k, "p_ivc_core_kpa": res.p_ivc_pa / 1e3,
            "t_exh_tc_core_k": res.t_exh_tc_k, "t_exh_tc_measured_k": w.t_exh_tc_k,
            "t_exh_valve_core_k": res.t_exh_valve_k, "resid_mode": str(c.resid_mode), "source_mg": 1e6 * c.source_kg,
            "exhaust_temperature_mismatch_k": e.exhaust_temperature_mismatch_k,
            "compression": _compression(res, th, w.mean_trace() + e.pegging_offset_pa, ivc, w.rpm)}


def _compression(out, th_meas: np.ndarray, p_meas_pegged: np.ndarray, ivc: float, rpm: float) -> dict:
    """Cylinder pressure of the fitted core against the record's pegged trace from IVC to
    -30 deg (kPa), and the core's T and m there: where in compression the two part."""
    th_c = (np.asarray(out.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(th_c, kind="stable")
    rows = []
    for a in (ivc - 20.0, ivc - 10.0, ivc, ivc + 5.0, ivc + 10.0, ivc + 30.0, ivc + 50.0, ivc + 70.0, -60.0, -30.0):
        j = int(np.argmin(abs(th_c[o] - a)))
        k = int(np.argmin(abs(th_meas - a)))
        rows.append({"deg": float(a), "p_core_kpa": float(out.p_pa[o][j]) / 1e3,
                     "p_meas_pegged_kpa": float(p_meas_pegged[k]) / 1e3,
                     "t_core_k": float(out.t_k[o][j]),
                     "m_core_mg": 1e6 * float(out.m_kg[o][j])})
    md = np.asarray(out.mdot_int_kg_s)[o]
    dt = np.gradient(th_c[o]) / (6.0 * rpm)
    after = th_c[o] >= ivc
    flowing = np.nonzero((np.abs(md) > 1e-6) & (th_c[o] < 0.0) & (th_c[o] > -300.0))[0]
    return {"angles": rows, "int_valve_net_after_ivc_mg": 1e6 * float((md * dt)[after].sum()),
            "int_valve_last_flow_deg": float(th_c[o][flowing].max()) if flowing.size else float("nan")}


def _induction_audit(eng, inp, theta, p, t_k, m, m_burned_ivc, a_deg, ivc_deg, rpm, c_gas) -> dict:
    """Effective temperature of the gas entering between a_deg and IVC (intake valve only open)."""
    s = (theta >= a_deg) & (theta <= ivc_deg)
    geo = eng.geometry
    v, _, al = geo.arrays(theta[s])
    dt = float(np.median(np.diff(theta[s]))) / (6.0 * rpm)
    sp = 2.0 * geo.stroke_m * rpm / 60.0
    a_head, a_piston = geo.fixed_wall_area_m2
    q = [cylinder_wall_heat(woschni_h(geo.bore_m, pp, tt, WOSCHNI_C1_GAS_EXCHANGE * sp), tt, aa, inp.t_wall_cyl_k,
                            a_head, inp.t_wall_head_k, a_piston, inp.t_wall_piston_k)
         for pp, tt, aa in zip(p[s], t_k[s], al)]
    work = float(np.trapezoid(p[s], v))
    q_wall = float(np.trapezoid(q, dx=dt))
    y_f = np.array([inp.afr / (1 + inp.afr), 1 / (1 + inp.afr), 0.0])

    def comp(m_tot):   # burned mass constant over the interval (fresh charge in)
        yb = min(m_burned_ivc / m_tot, 1.0)
        return np.array([(1 - yb) * y_f[0], (1 - yb) * y_f[1], yb])

    ma, mb = m[s][0], m[s][-1]
    du = mb * gas.u_mass(t_k[s][-1], comp(mb), c_gas) - ma * gas.u_mass(t_k[s][0], comp(ma), c_gas)
    h_in = (du + work + q_wall) / (mb - ma)
    return {"m_a_mg": 1e6 * ma, "m_b_mg": 1e6 * mb, "work_j": work, "q_wall_j": q_wall,
            "t_inflow_k": float(gas.T_from_h(h_in, y_f, c_gas, 320.0))}


def forward(args: argparse.Namespace) -> dict:
    """The core, unfitted, at the test cell's means and cylinder 1's port traces, against the test cell."""
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import MultiCylinderEngine
    from residual_estimator_ros.testcell.sensors import SensorConfig

    cell = MultiCylinderEngine.from_config(args.engine, truth=args.truth)
    op = load_cases(args.engine, args.cases_file)[args.case]
    run = cell.run_to_convergence(op, progress=True)
    rec = cell.record(op, n_cycles=1, sensors=SensorConfig.perfect(), run=run)
    w, t = window_from_record(rec, cylinder=0)
    th_tc = (np.asarray(run.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(th_tc)
    th_tc = th_tc[o]
    tr = {k: np.asarray(v)[0][o] for k, v in run.traces.items()}
    eng = load_engine(args.engine)
    # the estimator is told where its truth measures the intake air (as rgf intrinsic does)
    site = truth_intake_temperature_site(args.truth, None)
    est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=site))
    prob = _Problem(est, w, {})
    c = sa.Controls(p_int_pa=w.map_pa, p_exh_pa=w.pexh_pa, resid_mode="none", ht_mult_exh_pipe=1.0, peg_pa=0.0)
    inp = est.adapter.inputs(w, {}, c, prob.afr, prob.burn_in, prob.cr)
    for kv in args.core:     # the core's SimInputs overridden (NAME=number), e.g. a variant under audit
        name, val = kv.split("=", 1)
        inp = dataclasses.replace(inp, **{name: float(val)})
    p_int, p_exh = tr["p_int_port_pa"].copy(), tr["p_exh_port_pa"].copy()
    if args.dynamic_head_d_m:
        area = 0.25 * np.pi * args.dynamic_head_d_m ** 2
        md = np.clip(tr["mdot_int_kg_s"], 0.0, None)
        p_int += md * md / (2.0 * p_int / (287.0 * w.t_int_k) * area * area)
    rules = {"default": [None], "off": [False], "on": [True], "both": [False, True]}[args.woschni_c1_by_period]
    runs = {}
    for by_period in rules:
        inp_r = dataclasses.replace(inp, trace_theta_deg=th_tc, p_int_trace_pa=p_int, p_exh_trace_pa=p_exh,
                                    woschni_c1_by_period=by_period)
        runs[{None: "default", False: "off", True: "on"}[by_period]] = _core_vs_cell(eng, est, w, rec, inp_r, th_tc, tr)
    head = {"engine": args.engine, "case": args.case, "truth": args.truth, "dynamic_head_d_m": args.dynamic_head_d_m,
            "intake_temperature_site": str(site),
            "rgf_true_cyl1": float(rec.arrays["rgf_true_per_cyl"][0, 0])}
    if len(runs) == 1:
        return {**head, **next(iter(runs.values()))}
    return {**head, "woschni_c1_by_period": runs}


def _core_vs_cell(eng, est, w, rec, inp, th_tc: np.ndarray, tr: dict) -> dict:
    """The core run on the inputs (the test cell's port traces as boundaries) against the test cell."""
    r = est.adapter.sim.run(inp)
    th_c = (r.theta_deg + 360.0) % 720.0 - 360.0
    oc = np.argsort(th_c, kind="stable")
    ivc = est.adapter.ivc_deg(w, {})
    ev = est.adapter.valve_events(w)
    # main induction: from the later of EVC and IVO (events after firing TDC, 0..720, put in the
    # trace's frame by -720; an EVC before gas-exchange TDC, negative overlap, falls before -360)
    a_deg = max(ev["evc"] - 720.0, ev["ivo"] - 720.0) + 5.0
    c_gas = est.adapter.sim.gas(inp.fuel, inp.afr).C
    j_tc, j_c = np.argmin(abs(th_tc - ivc)), np.argmin(abs(th_c[oc] - ivc))
    audit_tc = _induction_audit(eng, inp, th_tc, tr["p_pa"], tr["t_k"], tr["m_kg"],
                                float(rec.arrays["m_resid_kg"].mean()), a_deg, ivc, w.rpm, c_gas)
    audit_c = _induction_audit(eng, inp, th_c[oc], r.p_pa[oc], r.t_k[oc], r.m_kg[oc], r.m_burned_ivc_kg,
                               a_deg, ivc, w.rpm, c_gas)
    tc = {k: getattr(r, k)[oc] for k in ("p_pa", "t_k", "m_kg")}
    return {"rgf_core": r.m_burned_ivc_kg / r.m_trap_ivc_kg,
            "airflow_core_over_measured": r.airflow_kg_s / w.airflow_cyl_kg_s,
            "core_runner_overflow_mg": 1e6 * r.balance["m_int_overflow_kg"],
            "core_upstream_store_mg": 1e6 * r.balance["m_int_upstream_store_kg"],
            "ivc": {"p_kpa": [tr["p_pa"][j_tc] / 1e3, r.p_pa[oc][j_c] / 1e3], "t_k": [tr["t_k"][j_tc], r.t_k[oc][j_c]],
                    "m_mg": [1e6 * tr["m_kg"][j_tc], 1e6 * r.m_kg[oc][j_c]], "order": "test cell, core"},
            "induction_audit": {"from_deg": a_deg, "test_cell": audit_tc, "core": audit_c},
            "states": _states(ev, ivc, th_tc, tr, th_c[oc], tc),
            "intake_backflow": _intake_backflow(ev, ivc, th_tc, tr, th_c[oc], r.mdot_int_kg_s[oc], r.t_k[oc],
                                                r.burned_fraction[oc], r.m_kg[oc], w.rpm),
            "nvo_recompression": _recompression_audit(eng, inp, ev, th_tc, tr, th_c[oc], tc, w.rpm, c_gas),
            "exhaust": _exhaust_side(w, th_tc, tr, r, th_c[oc], oc)}


def _exhaust_side(w, th_tc: np.ndarray, tr: dict, r, th_c: np.ndarray, oc: np.ndarray) -> dict:
    """Exhaust side, test cell / core: the gas leaving through the exhaust valve (mass and
    mass-weighted temperature over the cycle, the cylinder's temperature where the valve flow
    is outwards), the gas pushed back into the cylinder, and the thermocouple reading (the
    record's against the core's at its exhaust HT multiplier)."""
    out: dict = {"t_tc_k": [float(w.t_exh_tc_k), float(r.t_exh_tc_k)], "order": "test cell, core"}
    for name, th, md, tk in (("test_cell", th_tc, np.asarray(tr["mdot_exh_kg_s"]), np.asarray(tr["t_k"])),
                             ("core", th_c, r.mdot_exh_kg_s[oc], r.t_k[oc])):
        dt = np.gradient(th) / (6.0 * w.rpm)
        outw = np.clip(-md, 0.0, None) * dt
        back = np.clip(md, 0.0, None) * dt
        out[name] = {"out_mg": 1e6 * float(outw.sum()), "back_mg": 1e6 * float(back.sum()),
                     "out_t_k": float((outw * tk).sum() / max(outw.sum(), 1e-30))}
    if "t_exh_tc_gas_k" in tr:
        out["test_cell"]["tc_gas_mean_k"] = float(np.mean(tr["t_exh_tc_gas_k"]))
    out["core"]["t_exh_valve_k"] = float(r.t_exh_valve_k)
    out["core"]["t_exh_gas_k"] = float(r.t_exh_gas_k)
    return out


def _recompression_audit(eng, inp, ev, th_tc, tr, th_c, tc, rpm, c_gas) -> dict | None:
    """Closed-valve NVO recompression (EVC + 2 .. IVO - 2 deg, both valves shut): the wall heat
    each trace implies, Q = -(m du + W) with burned gas (the mass lost to blowby leaves at the
    gas's own state), against Woschni (closed-period C1, no combustion term) on the same trace."""
    a, b = ev["evc"] + 2.0, ev["ivo"] - 2.0
    if b <= a:
        return None     # positive overlap: no closed recompression
    def frame(x: float) -> float:
        return (x + 360.0) % 720.0 - 360.0

    geo = eng.geometry
    burned = np.array([0.0, 0.0, 1.0])
    out = {"from_deg": frame(a), "to_deg": frame(b)}
    for name, th, d in (("test_cell", th_tc, tr), ("core", th_c, tc)):
        ang = (th % 720.0)
        s = (ang >= a) & (ang <= b)
        s_idx = np.nonzero(s)[0]
        s_idx = s_idx[np.argsort(ang[s_idx])]
        th_s = ang[s_idx]
        p, t_k, m = d["p_pa"][s_idx], d["t_k"][s_idx], d["m_kg"][s_idx]
        v, _, al = geo.arrays(th_s)
        dt = float(np.median(np.diff(th_s))) / (6.0 * rpm)
        sp = 2.0 * geo.stroke_m * rpm / 60.0
        a_head, a_piston = geo.fixed_wall_area_m2
        q = [cylinder_wall_heat(woschni_h(geo.bore_m, pp, tt, WOSCHNI_C1_CLOSED * sp), tt, aa, inp.t_wall_cyl_k,
                                a_head, inp.t_wall_head_k, a_piston, inp.t_wall_piston_k)
             for pp, tt, aa in zip(p, t_k, al)]
        u = [gas.u_mass(tt, burned, c_gas) for tt in t_k]
        du = m[-1] * u[-1] - m[0] * u[0] - float(np.trapezoid(u, m))   # = integral of m du
        work = float(np.trapezoid(p, v))
        out[name] = {"t_k": [float(t_k[0]), float(t_k[-1])], "m_mg": [1e6 * m[0], 1e6 * m[-1]],
                     "work_j": work, "q_implied_j": -(du + work), "q_woschni_closed_j": float(np.trapezoid(q, dx=dt))}
    return out


def _intake_backflow(ev: dict, ivc: float, th_tc: np.ndarray, tr: dict, th_c: np.ndarray, md_c: np.ndarray,
                     t_c: np.ndarray, xb_c: np.ndarray, m_c: np.ndarray, rpm: float) -> dict:
    """Cylinder gas pushed back into the intake (valve flow < 0) from IVO to IVO + 60 deg and
    over the whole cycle: its mass and mass-weighted temperature as it leaves (both sides);
    for the core also its burned-gas fraction and the burned gas the intake valve brings (back)
    in from EVC + 2 deg to IVC, from the cylinder's burned-mass balance there (exhaust valve
    shut, no combustion; blowby neglected): d(m x_b) + burned mass pushed back. (The test
    cell's cylinder traces carry the Wiebe fraction burned, not the composition, so its
    burned-gas share is not measured here; its truth is the record's m_resid_kg.) Angles in
    the trace frame; the re-induction window needs EVC + 2 after IVO in that frame (negative
    or small overlap)."""
    ivo = (ev["ivo"] + 360.0) % 720.0 - 360.0
    a = (ev["evc"] + 2.0 + 360.0) % 720.0 - 360.0
    out: dict = {"ivo_deg": ivo, "reinduction_from_deg": a if ivo <= a < ivc else None}
    for name, th, md, tk in (("test_cell", th_tc, tr["mdot_int_kg_s"], tr["t_k"]), ("core", th_c, md_c, t_c)):
        dt = np.gradient(th) / (6.0 * rpm)
        back = np.clip(-np.asarray(md), 0.0, None) * dt
        early = (th >= ivo) & (th <= ivo + 60.0)
        out[name] = {"early_mg": 1e6 * float(back[early].sum()), "cycle_mg": 1e6 * float(back.sum()),
                     "early_t_k": float((back[early] * tk[early]).sum() / max(back[early].sum(), 1e-30)),
                     "cycle_t_k": float((back * tk).sum() / max(back.sum(), 1e-30)),
                     "inflow_mg": 1e6 * float((np.clip(md, 0.0, None) * dt).sum())}
        if name == "core":
            back_b = back * xb_c
            out[name]["cycle_xb"] = float(back_b.sum() / max(back.sum(), 1e-30))
            if out["reinduction_from_deg"] is not None:
                ind = (th >= a) & (th <= ivc)
                ja, jb = int(np.argmin(abs(th - a))), int(np.argmin(abs(th - ivc)))
                out[name]["induction_back_mg"] = 1e6 * float(back[ind].sum())
                out[name]["induction_back_burned_mg"] = 1e6 * float(back_b[ind].sum())
                out[name]["induction_burned_in_mg"] = 1e6 * float(m_c[jb] * xb_c[jb] - m_c[ja] * xb_c[ja]
                                                                  + back_b[ind].sum())
    return out


def _states(ev: dict, ivc: float, th_tc: np.ndarray, tr: dict, th_c: np.ndarray, tc: dict) -> dict:
    """p, T, m of the test cell and the core at the gas-exchange events and TDC (the NVO
    recompression: EVC, gas-exchange TDC, IVO), in combustion and expansion (firing TDC -30 /
    +30 / +60 deg, EVO - 2, EVO + 30: where a residual-temperature difference is born), angles in
    the trace frame [-360, 360)."""
    def frame(x: float) -> float:
        return (x + 360.0) % 720.0 - 360.0

    out = {}
    for name, a in (("evc+2", frame(ev["evc"] + 2.0)), ("tdc_gx", -360.0 + 0.5), ("ivo-2", frame(ev["ivo"] - 2.0)),
                    ("ivo+30", frame(ev["ivo"] + 30.0)), ("ivo+60", frame(ev["ivo"] + 60.0)), ("ivc", ivc),
                    ("tdc_firing-30", -30.0), ("tdc_firing+30", 30.0), ("tdc_firing+60", 60.0),
                    ("evo-2", frame(ev["evo"] - 2.0)), ("evo+30", frame(ev["evo"] + 30.0))):
        j_tc, j_c = int(np.argmin(abs(th_tc - a))), int(np.argmin(abs(th_c - a)))
        out[name] = {"deg": a, "p_kpa": [tr["p_pa"][j_tc] / 1e3, tc["p_pa"][j_c] / 1e3],
                     "t_k": [tr["t_k"][j_tc], tc["t_k"][j_c]], "m_mg": [1e6 * tr["m_kg"][j_tc], 1e6 * tc["m_kg"][j_c]]}
    out["order"] = "test cell, core"
    return out


def unfitted(args: argparse.Namespace) -> dict:
    """The core, unfitted, at constant boundaries (P_int = MAP + dp, P_exh = measured, exhaust HT
    multiplier 1, no residual control) on a record, against the record's truth."""
    rec = load_record(args.record)
    w, t = window_from_record(rec, cylinder=0)
    est = ResidualEstimator(load_engine(str(rec.engine)),
                            EstimatorConfig(compute_sigma=False, intake_temperature_site=args.site))
    prob = _Problem(est, w, {})
    a = rec.arrays
    out: dict = {"engine": str(rec.engine), "case": str(rec.case), "site": args.site, "rgf_true": t.rgf,
                 "m_trap_true_mg": 1e6 * a["m_trap_kg"].mean(), "m_resid_true_mg": 1e6 * a["m_resid_kg"].mean(),
                 "t_exh_tc_measured_k": w.t_exh_tc_k, "runs": []}
    for dp in args.dp_int_kpa:
        c = sa.Controls(p_int_pa=w.map_pa + 1e3 * dp, p_exh_pa=w.pexh_pa, resid_mode="none",
                        ht_mult_exh_pipe=1.0, peg_pa=0.0)
        r = est.adapter.sim.run(est.adapter.inputs(w, {}, c, prob.afr, prob.burn_in, prob.cr))
        out["runs"].append({"p_int_minus_map_kpa": dp,
                            "airflow_core_over_measured": r.airflow_kg_s / w.airflow_cyl_kg_s,
                            "rgf_core": r.m_burned_ivc_kg / r.m_trap_ivc_kg, "m_trap_core_mg": 1e6 * r.m_trap_ivc_kg,
                            "m_burned_core_mg": 1e6 * r.m_burned_ivc_kg, "t_exh_tc_core_k": r.t_exh_tc_k})
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit")
    f.add_argument("record")
    f.add_argument("--boundary", choices=("constant", "int-trace", "both-traces"), default="constant")
    f.add_argument("--no-ht-fit", action="store_true")
    f.add_argument("--method", default="cylinder-pressure")
    f.add_argument("--truth", choices=("independent", "shared"), default=None,
                   help="the record's truth: where it measured the intake air temperature (the estimator is told)")
    f.add_argument("--site", choices=("manifold", "air-box"), default=None,
                   help="override: where the estimator is told T_int was measured (default: the --truth's site)")
    f.add_argument("--t-int-k", type=float, default=None, help="intake temperature given to the estimator, K")
    f.add_argument("--cfg", action="append", default=[], metavar="NAME=JSON",
                   help='override an EstimatorConfig field, e.g. resid_mode=\'"a"\' or fallbacks=[]')
    g = sub.add_parser("forward")
    g.add_argument("--engine", default="gm42_l6")
    g.add_argument("--case", required=True)
    g.add_argument("--cases-file", default=None, help="other case file (YAML), e.g. a development set")
    g.add_argument("--truth", choices=("independent", "shared"), default="shared")
    g.add_argument("--dynamic-head-d-m", type=float, default=0.0)
    g.add_argument("--woschni-c1-by-period", choices=("default", "off", "on", "both"), default="default",
                   help="the core's Woschni C1 rule: on = by the period (as the test cell), off = by the "
                        "valves' state, both = the core run with each on the same test-cell run")
    g.add_argument("--core", action="append", default=[], metavar="NAME=VALUE",
                   help="override a SimInputs field of the core (number), e.g. t_wall_int_runner_far_k=320")
    u = sub.add_parser("unfitted")
    u.add_argument("record")
    u.add_argument("--site", choices=("manifold", "air-box"), default="manifold")
    u.add_argument("--dp-int-kpa", type=float, nargs="+", default=[0.0, 5.0, 10.0])
    args = ap.parse_args(argv)
    cmd = {"fit": fit, "forward": forward, "unfitted": unfitted}[args.cmd]
    print(json.dumps(cmd(args), default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
