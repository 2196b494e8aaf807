"""Fresh-charge short-circuiting during the valve overlap is detected and flagged (issue 13)."""

from __future__ import annotations

import pytest

from residual_estimator_ros.estimate.estimator import BLOW_THROUGH_FLAG, EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.synthetic import synthetic_window
from residual_estimator_ros.testcell.cases import OperatingPoint


def _estimate(engine, map_bar: float, ivo: float, evc: float):
    op = OperatingPoint(name="bt", rpm=1600.0, map_pa=map_bar * 1e5, pexh_pa=1.0e5, ivo_deg=ivo, evc_deg=evc,
                        afr=14.5)
    w, _ = synthetic_window(engine, op)
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False))
    return est, w, est.estimate(w)


def test_boosted_large_overlap_is_flagged(engine):
    # intake 15 kPa above the exhaust through 161 deg of overlap: fresh charge blows through
    est, w, e = _estimate(engine, 1.15, 285.0, 446.0)
    assert e.converged, e.status
    assert "blow-through" in e.status
    frac = float(e.status.split("blow-through: ")[1].split(" %")[0]) / 100.0
    assert frac > BLOW_THROUGH_FLAG


def test_small_overlap_is_not_flagged(engine):
    est, w, e = _estimate(engine, 0.89, 350.0, 406.0)
    assert e.converged, e.status
    assert "blow-through" not in e.status


def test_no_blow_through_with_negative_overlap(engine):
    from residual_estimator_ros.estimate.simadapter import SimAdapter

    op = OperatingPoint(name="nvo", rpm=1200.0, map_pa=0.42e5, pexh_pa=1.0e5, ivo_deg=410.0, evc_deg=360.0)
    w, _ = synthetic_window(engine, op)
    ad = SimAdapter(engine, EstimatorConfig())
    assert ad.has_negative_overlap(w)
    assert ad.blow_through_fraction(w, None) == pytest.approx(0.0)
