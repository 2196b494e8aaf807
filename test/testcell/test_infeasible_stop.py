"""A point the engine cannot run is ended early with its reason, never reported as converged."""

from __future__ import annotations

from residual_estimator_ros.rtmodel.grid import MapPoint
from residual_estimator_ros.rtmodel.sources import TestCellSource


def test_throttle_shut_above_target_map_stops_early_as_failed():
    # 1000 rpm, exhaust retarded 75 deg, 0.3 bar MAP: the overlap re-breathes so much exhaust
    # that the intake stays above the target with the throttle shut
    r = TestCellSource()(MapPoint(1000.0, 20.0, 75.0, 30000.0, 110000.0))
    assert not r.ok and not r.meta["converged"]
    assert r.meta["cycles"] < 40                       # the cap is 60
    assert "stopped after" in r.meta["message"] and "throttle closed" in r.meta["message"]
    assert r.p_int_pa > 30000.0 + 500.0                # the target really was missed
