"""LatencyStats (nodes/common.py): the ring buffer keeps the last values in order, and its
percentiles are numpy's (method "linear") bit for bit, from one partition."""

import math

import numpy as np
import pytest

from residual_estimator_ros.nodes.common import LatencyStats, percentiles_linear


@pytest.mark.parametrize("n", [1, 2, 3, 10, 999, 2000])
def test_percentiles_equal_numpy_bit_for_bit(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        a = rng.lognormal(-7.0, 1.0, n)
        qs = (0, 1, 50, 99, 99.9, 100, float(rng.uniform(0, 100)))
        assert percentiles_linear(a, qs) == [float(v) for v in np.percentile(a, qs)]


def test_ties_and_non_finite_values_follow_numpy():
    a = np.array([1.0, 1.0, 2.0, 2.0, 2.0])
    assert percentiles_linear(a, (0, 25, 50, 75, 100)) == [float(v) for v in np.percentile(a, (0, 25, 50, 75, 100))]
    b = np.array([1.0, np.nan, 3.0])
    assert all(math.isnan(v) for v in percentiles_linear(b, (50, 99)))


def test_ring_keeps_the_last_values_oldest_first():
    s = LatencyStats(4)
    assert len(s) == 0 and all(math.isnan(v) for v in s.percentiles_ms((50, 99)))
    for v in (1.0, 2.0, 3.0):
        s.add(v)
    assert len(s) == 3 and s.values().tolist() == [1.0, 2.0, 3.0]
    for v in (4.0, 5.0, 6.0):
        s.add(v)
    assert len(s) == 4 and s.values().tolist() == [3.0, 4.0, 5.0, 6.0]
    assert s.percentiles_ms((0, 50, 100)) == [3000.0, 4500.0, 6000.0]
    assert s.percentile_ms(100) == 6000.0
