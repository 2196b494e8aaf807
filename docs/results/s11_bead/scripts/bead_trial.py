"""The estimator on cached intrinsic records with the core's exhaust side as the plug-flow exhaust
runner (engine option exhaust_runner_cells) and the fitted exhaust HT multiplier acting on the
near-valve cell only (engine option exhaust_runner_ht_near_cell_only), the runner cells beyond it
at the correlation's h. Same method as docs/results/s11_exhplug/scripts/exhplug_trial.py: the
engine object is changed in memory (an edit of the engine file would re-key every record).
Prints one JSON line per record: error (% RGF), status, fitted unknowns.

usage: bead_trial.py ENGINE TRUTH GLOB VOLUME_M3|file CELLS near|all|bead
(bead: the multiplier on the thermocouple's gas column only, SimInputs.exh_ht_mult_bead_only, the
bead at the test cell's 0.10 m from the valve; set by wrapping the simulation's input resolution)"""
import dataclasses
import glob
import json
import sys
import time

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

engine, truth, pattern, vol, cells, mode = (sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4],
                                            int(sys.argv[5]), sys.argv[6])
eng = load_engine(engine)
if vol != "file":
    eng = dataclasses.replace(eng, exhaust_pipe_volume_m3=float(vol))
eng = dataclasses.replace(eng, exhaust_runner_cells=cells, exhaust_runner_ht_near_cell_only=(mode == "near"))
if mode == "bead":
    from residual_estimator_ros.physics import single_cylinder as _sc

    eng = dataclasses.replace(eng, thermocouple=dataclasses.replace(eng.thermocouple, from_valve_m=0.10))
    _orig = _sc.SingleCylinderSim._resolve

    def _resolve_bead(self, inp):
        return _orig(self, dataclasses.replace(inp, exh_ht_mult_bead_only=True))

    _sc.SingleCylinderSim._resolve = _resolve_bead
site = truth_intake_temperature_site(truth, None)
for path in sorted(glob.glob(pattern)):
    rec = load_record(path)
    w, t = window_from_record(rec, cylinder=0)
    t0 = time.perf_counter()
    e = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=site)).estimate(w)
    print(json.dumps({"case": str(rec.case), "truth": truth, "exhaust_volume_m3": eng.exhaust_pipe_volume_m3,
                      "exhaust_runner_cells": cells, "ht_near_cell_only": mode == "near",
                      "ht_bead_only": mode == "bead",
                      "tc_from_valve_m": eng.thermocouple.from_valve_m,
                      "rgf_true": t.rgf, "rgf_est": e.rgf,
                      "error_pct": 100 * (e.rgf - t.rgf), "converged": bool(e.converged), "status": e.status,
                      "t_ivc_k": e.temperature_ivc_k, "ht_mult_exh": e.exhaust_ht_multiplier,
                      "p_int_fit_pa": e.fitted_intake_pressure_pa, "p_exh_fit_pa": e.fitted_exhaust_pressure_pa,
                      "wall_s": round(time.perf_counter() - t0, 1)}), flush=True)
