"""An exhaust back-pressure target below what the open exhaust gives is reported, not chased."""

from __future__ import annotations

import dataclasses
import math

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine


def test_unreachable_pexh_target_ends_at_the_open_exhaust_with_a_reason():
    cell = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
    # ambient is 100 kPa: friction in the downpipe and tailpipe keeps the collector above it
    op = dataclasses.replace(load_cases("gm42_l6")["6"], nmep_pa=None, map_pa=0.6e5, pexh_pa=1.0e5)
    r = cell.run_to_convergence(op, max_cycles=60)
    tail = cell.cell.exhaust.tailpipe.d_out_m
    assert r.controls["a_restriction_m2"] == 0.25 * math.pi * tail ** 2    # fully open, no further
    assert r.last.pexh_pa > op.pexh_pa
    assert r.converged and r.cycles < 60
    assert "below the back pressure of the fully open exhaust" in r.message
    # a reachable target is still hit within the controller's tolerance
    op2 = dataclasses.replace(op, pexh_pa=r.last.pexh_pa + 5e3)
    r2 = cell.run_to_convergence(op2, max_cycles=60)
    assert r2.converged and abs(r2.last.pexh_pa - op2.pexh_pa) <= 500.0
    assert "fully open exhaust" not in r2.message
