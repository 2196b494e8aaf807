"""The estimator on cached intrinsic records with the core's exhaust side as the plug-flow exhaust
runner (engine option exhaust_runner_cells) of the engine's exhaust runner volume (valve to
collector), without editing the engine file (whose edit would re-key every record). Prints one
JSON line per record: error (% RGF), status, fitted unknowns.

usage: exhplug_trial.py ENGINE TRUTH GLOB VOLUME_M3|file CELLS [TC_FROM_VALVE_M|none [noht]]
(TC_FROM_VALVE_M: the engine's thermocouple.from_valve_m, the bead seeing the gas in flow order;
noht: the exhaust HT multiplier not fitted, held at 1, a diagnostic; fit: fitted (default);
FAR: with "far1" the runner cells beyond the bead's keep the correlation's h (multiplier 1), the
fitted multiplier acting up to the bead only (SimInputs.ht_mult_exh_runner_far, set for the trial
by wrapping the simulation's input resolution))"""
import dataclasses
import glob
import json
import sys
import time

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

engine, truth, pattern, vol, cells = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
eng = load_engine(engine)
if vol != "file":
    eng = dataclasses.replace(eng, exhaust_pipe_volume_m3=float(vol))
eng = dataclasses.replace(eng, exhaust_runner_cells=cells)
if len(sys.argv) > 6 and sys.argv[6] != "none":
    eng = dataclasses.replace(eng, thermocouple=dataclasses.replace(eng.thermocouple, from_valve_m=float(sys.argv[6])))
site = truth_intake_temperature_site(truth, None)
fit_ht = not (len(sys.argv) > 7 and sys.argv[7] == "noht")
far1 = len(sys.argv) > 8 and sys.argv[8] == "far1"
if far1:
    from residual_estimator_ros.physics import single_cylinder as _sc

    _orig = _sc.SingleCylinderSim._resolve

    def _resolve_far1(self, inp):
        return _orig(self, dataclasses.replace(inp, ht_mult_exh_runner_far=1.0))

    _sc.SingleCylinderSim._resolve = _resolve_far1
for path in sorted(glob.glob(pattern)):
    rec = load_record(path)
    w, t = window_from_record(rec, cylinder=0)
    t0 = time.perf_counter()
    e = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=site,
                                                fit_exhaust_ht=fit_ht)).estimate(w)
    print(json.dumps({"case": str(rec.case), "truth": truth, "exhaust_volume_m3": eng.exhaust_pipe_volume_m3,
                      "exhaust_runner_cells": cells,
                      "tc_from_valve_m": eng.thermocouple.from_valve_m, "fit_exhaust_ht": fit_ht,
                      "runner_far_ht_1": far1,
                      "rgf_true": t.rgf, "rgf_est": e.rgf,
                      "error_pct": 100 * (e.rgf - t.rgf), "converged": bool(e.converged), "status": e.status,
                      "t_ivc_k": e.temperature_ivc_k, "ht_mult_exh": e.exhaust_ht_multiplier,
                      "p_int_fit_pa": e.fitted_intake_pressure_pa, "p_exh_fit_pa": e.fitted_exhaust_pressure_pa,
                      "wall_s": round(time.perf_counter() - t0, 1)}), flush=True)
