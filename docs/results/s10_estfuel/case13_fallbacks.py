"""GM 13 shared truth, the core with the port fuel film (f_w 0.5): each of the estimator's fallback set-ups
run on its own (cold) on the record of case13_probe.py (out/c13_shared.npz)."""
import dataclasses
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine
rec = load_record("out/c13_shared.npz")
w, t = window_from_record(rec, cylinder=0)
eng = dataclasses.replace(load_engine("gm42_l6"), port_fuel_model="film")
for fb in EstimatorConfig().fallbacks:
    site = truth_intake_temperature_site("shared", None)
    cfg = EstimatorConfig(compute_sigma=False, intake_temperature_site=site, **fb)
    est = ResidualEstimator(eng, cfg).estimate(w)
    print(fb, f"err {100*(est.rgf-t.rgf):+.3f}", est.converged, est.status[:160], flush=True)
