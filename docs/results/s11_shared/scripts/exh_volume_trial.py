"""The estimator on cached intrinsic records with the engine file's exhaust imaginary-pipe volume
replaced (the engine's exhaust runner, valve to collector, instead of the 75 mm transducer pipe):
a trial of the engine-file change on the decision sets without touching the file (whose edit
would re-key every record). Prints one JSON line per record: error (% RGF), status."""
import dataclasses
import glob
import json
import sys

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

engine, truth, pattern, vol = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
eng = load_engine(engine)
if vol != "file":
    eng = dataclasses.replace(eng, exhaust_pipe_volume_m3=float(vol))
site = truth_intake_temperature_site(truth, None)
for path in sorted(glob.glob(pattern)):
    rec = load_record(path)
    w, t = window_from_record(rec, cylinder=0)
    e = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=site)).estimate(w)
    print(json.dumps({"case": str(rec.case), "truth": truth, "exhaust_volume_m3": eng.exhaust_pipe_volume_m3,
                      "rgf_true": t.rgf, "rgf_est": e.rgf, "error_pct": 100 * (e.rgf - t.rgf),
                      "converged": bool(e.converged), "status": e.status}), flush=True)
