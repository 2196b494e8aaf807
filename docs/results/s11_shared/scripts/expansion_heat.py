# ruff: noqa: E501
"""Closed-period wall heat implied by each trace (cell, core at the cell's port traces), in
compression (IVC+5 .. -40, fresh+residual charge) and late expansion (+70 .. EVO-2, burned gas)."""
import sys
import pickle
import dataclasses
import json
import numpy as np
sys.path.insert(0, "tools")
import charge_audit as ca
from residual_estimator_ros.estimate import simadapter as sa
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator, _Problem
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

engine, case = sys.argv[1], sys.argv[2]
rec, th_tc, tr = pickle.load(open(f"out/s11/cell_{engine}_{case}.pkl", "rb"))
w, t = window_from_record(rec, cylinder=0)
eng = load_engine(engine)
est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=truth_intake_temperature_site("shared", None)))
prob = _Problem(est, w, {})
c = sa.Controls(p_int_pa=w.map_pa, p_exh_pa=w.pexh_pa, resid_mode="none", ht_mult_exh_pipe=1.0, peg_pa=0.0)
inp = est.adapter.inputs(w, {}, c, prob.afr, prob.burn_in, prob.cr)
inp = dataclasses.replace(inp, trace_theta_deg=th_tc, p_int_trace_pa=tr["p_int_port_pa"].copy(), p_exh_trace_pa=tr["p_exh_port_pa"].copy())
r = est.adapter.sim.run(inp)
th_c = (r.theta_deg + 360.0) % 720.0 - 360.0
oc = np.argsort(th_c, kind="stable")
tc = {k: getattr(r, k)[oc] for k in ("p_pa", "t_k", "m_kg")}
ev = est.adapter.valve_events(w)
c_gas = est.adapter.sim.gas(inp.fuel, inp.afr).C
evo = ev["evo"]
out = {"case": case, "q_wall_core_balance_j": r.balance.get("q_wall_j", r.balance.get("q_cyl_j")),
       "balance_keys": sorted(k for k in r.balance if k.startswith("q"))}
# late expansion, burned gas: the recompression audit's formula on a window (a, b) = (+70, EVO - 2)
out["expansion"] = ca._recompression_audit(eng, inp, {"evc": 70.0 - 2.0, "ivo": evo - 2.0 + 2.0}, th_tc, tr, th_c[oc], tc, w.rpm, c_gas)
print(json.dumps(out, default=float))
