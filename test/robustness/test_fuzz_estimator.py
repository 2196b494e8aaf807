"""Fuzz of the estimator with garbage-but-finite windows: every kind must come back not
converged (NaN rgf and sigma, a reason in the status), never as a number marked good, and
the estimator must not raise. The clean window of the same point converges (the control).

The window is paper case 8 (docs/method.md §3) from the core simulation (estimate/synthetic.py), 40 kPa piezo
offset. Kinds that pass the window node's checks (a window node would refuse the others
before they reach the estimator) are the ones that matter most; a few that the window node
refuses are included to show the estimator refuses them on its own too.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def setup():
    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
    from residual_estimator_ros.estimate.synthetic import synthetic_window
    from residual_estimator_ros.physics.engine_config import load_engine
    from residual_estimator_ros.testcell.cases import load_cases

    eng = load_engine("gm42_l6")
    w, truth = synthetic_window(eng, load_cases("gm42_l6")["8"], offset_pa=40e3)
    return ResidualEstimator(eng, EstimatorConfig(compute_sigma=False)), w, truth


def _p(fn):
    return lambda w: dataclasses.replace(w, pressure_pa=fn(np.asarray(w.pressure_pa, dtype=float)))


_RNG = np.random.default_rng(15)
KINDS = {
    # passes the window node's trace checks
    "tdc_shift_late_10deg": _p(lambda p: np.roll(p, 20)),
    "tdc_shift_late_5deg": _p(lambda p: np.roll(p, 10)),
    "gain_1.3": _p(lambda p: 1.3 * p),
    "gain_0.7": _p(lambda p: 0.7 * p),
    "noise_29kpa": _p(lambda p: p + _RNG.normal(0.0, 29e3, p.size)),
    "noise_100kpa": _p(lambda p: p + _RNG.normal(0.0, 100e3, p.size)),
    "airflow_x3": lambda w: dataclasses.replace(w, airflow_cyl_kg_s=3.0 * w.airflow_cyl_kg_s),
    "airflow_x0.2": lambda w: dataclasses.replace(w, airflow_cyl_kg_s=0.2 * w.airflow_cyl_kg_s),
    "fuel_x3": lambda w: dataclasses.replace(w, afr=w.afr_value() / 3.0, fuel_flow_cyl_kg_s=None),
    "t_exh_300k": lambda w: dataclasses.replace(w, t_exh_tc_k=300.0),
    "speed_x2": lambda w: dataclasses.replace(w, rpm=2.0 * w.rpm),
    # refused by the window node already; the estimator must refuse them too
    "sign_inverted": _p(lambda p: -p),
    "half_cycle_roll": _p(lambda p: np.roll(p, p.size // 2)),
    "constant_trace": _p(lambda p: np.full_like(p, 1e5)),
    "random_walk": _p(lambda p: 1e5 + np.cumsum(_RNG.normal(0.0, 2e3, p.size))),
    "kpa_trace": _p(lambda p: p / 1e3),
}


def test_clean_control(setup):
    est, w, truth = setup
    e = est.estimate(w)
    assert e.converged and abs(e.rgf - truth.rgf) < 0.01, e.status


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_garbage_window_is_not_converged(setup, kind):
    est, w, _truth = setup
    e = est.estimate(KINDS[kind](w))
    assert not e.converged, f"{kind}: published as converged: rgf {e.rgf} status {e.status}"
    assert math.isnan(e.rgf) and math.isnan(e.rgf_sigma) and e.status and e.status != "ok"
