"""GM 13 shared truth: the estimator without the film (the base core, manifold_vapour) with small
changes of one model input (intake port wall temperature, K) on the record of case13_probe.py,
to see whether the suspect solution is reachable from the base too."""
import sys

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

w, t = window_from_record(load_record("out/c13_shared.npz"), cylinder=0)
eng = load_engine("gm42_l6")      # shipped: manifold_vapour
site = truth_intake_temperature_site("shared", None)
for d in (float(x) for x in sys.argv[1].split(",")):
    est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False, intake_temperature_site=site)).estimate(
        w, model={"t_int_port": d})
    print(f"t_int_port {d:+.0f} K: err {100 * (est.rgf - t.rgf):+.3f}", est.converged, est.status[:120], flush=True)
