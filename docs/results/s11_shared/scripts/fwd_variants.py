# ruff: noqa: E501
"""The core at the test cell's port traces (as charge_audit forward), the cell run cached, with
variants of the core's SimInputs: which core term moves its state at IVC to the cell's."""
import sys
import os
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

engine, case, cases_file = sys.argv[1], sys.argv[2], (sys.argv[3] if sys.argv[3] != "-" else None)
variants = [v for v in sys.argv[4:]]
cache = f"out/s11/cell_{engine}_{case}.pkl"
if os.path.isfile(cache):
    rec, th_tc, tr = pickle.load(open(cache, "rb"))
else:
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import MultiCylinderEngine
    from residual_estimator_ros.testcell.sensors import SensorConfig
    cell = MultiCylinderEngine.from_config(engine, truth="shared")
    op = load_cases(engine, cases_file)[case]
    run = cell.run_to_convergence(op, progress=False)
    rec = cell.record(op, n_cycles=1, sensors=SensorConfig.perfect(), run=run)
    th = (np.asarray(run.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(th)
    th_tc = th[o]
    tr = {k: np.asarray(v)[0][o] for k, v in run.traces.items()}
    pickle.dump((rec, th_tc, tr), open(cache, "wb"))
w, t = window_from_record(rec, cylinder=0)
eng = load_engine(engine)
est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=truth_intake_temperature_site("shared", None)))
prob = _Problem(est, w, {})
true = float(rec.arrays["rgf_true_per_cyl"][0, 0])
for v in ["base", *variants]:
    c = sa.Controls(p_int_pa=w.map_pa, p_exh_pa=w.pexh_pa, resid_mode="none", ht_mult_exh_pipe=1.0, peg_pa=0.0)
    kw = {}
    if v != "base":
        for kv in v.split("+"):
            n, x = kv.split("=")
            kw[n] = float(x)
    inp = est.adapter.inputs(w, {}, c, prob.afr, prob.burn_in, prob.cr)
    inp = dataclasses.replace(inp, trace_theta_deg=th_tc, p_int_trace_pa=tr["p_int_port_pa"].copy(),
                              p_exh_trace_pa=tr["p_exh_port_pa"].copy(), **kw)
    r = ca._core_vs_cell(eng, est, w, rec, inp, th_tc, tr)
    s = r["states"]
    print(json.dumps({"case": case, "variant": v, "rgf_core_minus_true_pct": 100 * (r["rgf_core"] - true),
                      "air_ratio": r["airflow_core_over_measured"],
                      "T_ivc_core_minus_cell": s["ivc"]["t_k"][1] - s["ivc"]["t_k"][0],
                      "m_ivc_core_minus_cell_pct": 100 * (s["ivc"]["m_mg"][1] / s["ivc"]["m_mg"][0] - 1),
                      "T_evo_core_minus_cell": s["evo+30"]["t_k"][1] - s["evo+30"]["t_k"][0],
                      "T_evc_core_minus_cell": s["evc+2"]["t_k"][1] - s["evc+2"]["t_k"][0],
                      "exh_back_mg": [r["exhaust"]["test_cell"]["back_mg"], r["exhaust"]["core"]["back_mg"]],
                      "int_back_mg": [r["intake_backflow"]["test_cell"]["cycle_mg"], r["intake_backflow"]["core"]["cycle_mg"]]}), flush=True)
