"""A picklable synthetic source that takes a while per point (for the kill-and-resume sweep tests)."""

from __future__ import annotations

import time

from residual_estimator_ros.rtmodel.grid import MapPoint
from residual_estimator_ros.rtmodel.sources import SourceResult, SyntheticSource


class SlowSynthetic:
    """The Fox synthetic source, ``delay_s`` per point (a stand-in for a test-cell point)."""

    name = "slow_synthetic"

    def __init__(self, delay_s: float = 0.3) -> None:
        self.delay_s = float(delay_s)
        self.inner = SyntheticSource()

    def __call__(self, p: MapPoint) -> SourceResult:
        time.sleep(self.delay_s)
        return self.inner(p)

    def describe(self) -> dict:
        return {"kind": "slow_synthetic", "inner": self.inner.describe()}
