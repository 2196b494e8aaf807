"""GM case 13 probe: the estimator with the core's port-fuel film at several wall-film fractions
on one test-cell record, printing the gain check's IMEP ratio of each fit.

    python docs/results/s10_estfuel/case13_probe.py 13 shared 0.3,0.4,0.5,0.6,0.8 [manifold]

The record is made once (out/c<case>_<truth>.npz) and reused; the engine config is changed in
memory (dataclasses.replace), so the engine file stays as it is. "manifold" adds the
estimator without the film (manifold_vapour).
"""
import dataclasses
import os
import sys

from residual_estimator_ros.estimate import plausibility as plaus
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, record_case, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

_assess = plaus.assess


def _print_ratio(*a, **k):
    r = _assess(*a, **k)
    print(f"   imep_ratio {r.imep_ratio:.4f}", flush=True)
    return r


def main(case: str, truth: str, fractions: str, extra: list[str]) -> None:
    plaus.assess = _print_ratio
    path = f"out/c{case}_{truth}.npz"
    if os.path.isfile(path):
        rec = load_record(path)
    else:
        rec = record_case("gm42_l6", case, n_cycles=3, perfect=True, truth=truth)
        rec.save(path)
    w, t = window_from_record(rec, cylinder=0)
    eng = load_engine("gm42_l6")
    runs = [("film", float(x)) for x in fractions.split(",")]
    if "manifold" in extra:
        runs.insert(0, ("manifold_vapour", 0.5))
    for model, fw in runs:
        e = dataclasses.replace(eng, port_fuel_model=model, port_wall_film_fraction=fw)
        cfg = EstimatorConfig(compute_sigma=False, intake_temperature_site=truth_intake_temperature_site(truth, None))
        est = ResidualEstimator(e, cfg).estimate(w)
        print(model, fw, f"err {100 * (est.rgf - t.rgf):+.3f}", est.converged, est.status[:200], flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:])
