# ruff: noqa: E501
"""Temperature of the re-breathed exhaust (gas flowing back into the cylinder through the exhaust
valve): the core's (its exhaust-pipe gas, t_exh_port_k, weighted by the inflow) against a
last-out-first-back estimate from the test cell's own traces (the cylinder temperature of the
last gas that left before the backflow, as much mass as came back; the upper bound of what a
plug-flow runner returns before any port-wall cooling)."""
import dataclasses
import json
import pickle
import sys

import numpy as np

from residual_estimator_ros.estimate import simadapter as sa
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator, _Problem
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import window_from_record
from residual_estimator_ros.physics.engine_config import load_engine


def lifo_estimate(th, md, tk, rpm):
    """Per backflow interval (md > 0) of the exhaust valve: the mass back and the mass-weighted
    cylinder T of the same mass of outflow just before it (last out, first back)."""
    dt = np.gradient(th) / (6.0 * rpm)
    dm = md * dt
    back = dm > 0
    m_back = float(dm[back].sum())
    t_core_in = float((dm[back] * tk[back]).sum() / max(m_back, 1e-30))
    # walk backwards from the first backflow step, collecting outflow mass up to m_back
    first = int(np.argmax(back))
    acc, acc_t = 0.0, 0.0
    j = first - 1
    while acc < m_back and j > -len(th):
        if dm[j] < 0:
            take = min(-dm[j], m_back - acc)
            acc += take
            acc_t += take * tk[j]
        j -= 1
    return m_back, t_core_in, acc_t / max(acc, 1e-30)


engine, case = sys.argv[1], sys.argv[2]
rec, th_tc, tr = pickle.load(open(f"out/s11/cell_{engine}_{case}.pkl", "rb"))
w, t = window_from_record(rec, cylinder=0)
eng = load_engine(engine)
est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=truth_intake_temperature_site("shared", None)))
prob = _Problem(est, w, {})
c = sa.Controls(p_int_pa=w.map_pa, p_exh_pa=w.pexh_pa, resid_mode="none", ht_mult_exh_pipe=1.0, peg_pa=0.0)
inp = dataclasses.replace(est.adapter.inputs(w, {}, c, prob.afr, prob.burn_in, prob.cr), trace_theta_deg=th_tc,
                          p_int_trace_pa=tr["p_int_port_pa"].copy(), p_exh_trace_pa=tr["p_exh_port_pa"].copy())
r = est.adapter.sim.run(inp)
th_c = (r.theta_deg + 360.0) % 720.0 - 360.0
o = np.argsort(th_c, kind="stable")
# the exhaust stroke's end lies just before gas-exchange TDC (-360): order the cycle from firing TDC
def from_firing(th):
    return np.where(th < 0.0, th + 720.0, th)


oc = np.argsort(from_firing(th_c[o]), kind="stable")
thc, mdc, tpc, tcy = from_firing(th_c[o])[oc], r.mdot_exh_kg_s[o][oc], r.t_exh_port_k[o][oc], r.t_k[o][oc]
ot = np.argsort(from_firing(th_tc), kind="stable")
tht, mdt, tkt = from_firing(th_tc)[ot], np.asarray(tr["mdot_exh_kg_s"])[ot], np.asarray(tr["t_k"])[ot]
dt_c = np.gradient(thc) / (6.0 * w.rpm)
inflow = np.clip(mdc, 0, None) * dt_c
core_back_t = float((inflow * tpc).sum() / max(inflow.sum(), 1e-30))
m_b_cell, _, t_lifo_cell = lifo_estimate(tht, mdt, tkt, w.rpm)
m_b_core, _, t_lifo_core = lifo_estimate(thc, mdc, tcy, w.rpm)
print(json.dumps({"case": case, "core_back_mg": 1e6 * float(inflow.sum()), "core_back_t_k (exhaust pipe gas)": core_back_t,
                  "cell_back_mg": 1e6 * m_b_cell, "cell_last_out_t_k (upper bound, no wall cooling)": t_lifo_cell,
                  "core_last_out_t_k": t_lifo_core}))
