"""Estimator worker results: failed estimates carry NaN in every float, the engine mean averages every one."""

from __future__ import annotations

import dataclasses
import math

import pytest

from residual_estimator_ros.nodes import estimator_worker as worker
from residual_estimator_ros.nodes.convert import ESTIMATE, to_msg


def _converged(cyl: int, base: float):
    e = worker.failed_estimate(10, 19, cyl, "ok")
    floats = {a: base + i for i, a in enumerate(ESTIMATE.float_attrs())}
    return dataclasses.replace(e, converged=True, iterations=cyl + 3, **floats)


@pytest.mark.ros
def test_failed_estimate_publishes_nan_in_every_float_field():
    m = to_msg(worker.failed_estimate(10, 19, 2, "window rejected: unsteady"))
    doubles = [n for n, t in m.get_fields_and_field_types().items() if t == "double"]
    assert len(doubles) == len(ESTIMATE.float_attrs()) and doubles
    assert all(math.isnan(getattr(m, n)) for n in doubles), [n for n in doubles if not math.isnan(getattr(m, n))]
    assert (m.first_cycle, m.last_cycle, m.cylinder, m.converged, m.iterations) == (10, 19, 2, False, 0)
    assert m.status == "window rejected: unsteady"


def test_failed_estimate_every_message_float_is_nan():
    e = worker.failed_estimate(1, 2, 3, "x")
    assert "rgf_burned" in ESTIMATE.float_attrs()
    assert all(math.isnan(getattr(e, n)) for n in ESTIMATE.float_attrs())
    assert e.stamp_s == 0.0 and not e.converged


def test_engine_mean_averages_every_message_float():
    r1 = worker.CylResult(_converged(1, 1.0), elapsed_s=0.5)
    r2 = worker.CylResult(_converged(2, 2.0), elapsed_s=0.25)
    mean = worker.engine_mean([r1, r2], 10, 19)
    e = mean.estimate
    assert (e.cylinder, e.converged, e.status, e.iterations, mean.elapsed_s) == (0, True, "ok", 5, 0.75)
    for i, a in enumerate(ESTIMATE.float_attrs()):
        assert getattr(e, a) == pytest.approx(1.5 + i), a


def test_engine_mean_fails_when_a_cylinder_failed():
    bad = worker.CylResult(worker.failed_estimate(10, 19, 2, "no trace for cylinder 2 in the window"))
    mean = worker.engine_mean([worker.CylResult(_converged(1, 1.0)), bad], 10, 19)
    e = mean.estimate
    assert not e.converged and e.cylinder == 0 and (e.first_cycle, e.last_cycle) == (10, 19)
    assert e.status == "engine mean not formed: cyl 2: no trace for cylinder 2 in the window"
    assert all(math.isnan(getattr(e, a)) for a in ESTIMATE.float_attrs())
