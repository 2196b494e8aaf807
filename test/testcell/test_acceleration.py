"""The cycle-state extrapolator (testcell.acceleration) against exact limits of linear sequences.

Reduced rank extrapolation over N states is exact for a sequence x_j = x* + sum_i a_i lam_i^j v_i
with at most N - 2 geometric modes (N - 1 differences), in any weighted norm: the reference is the x* the sequence
was built from. It must refuse what is not a contracting geometric approach (an alternating
sequence, a jump larger than MAX_REL_JUMP). The extrapolator is off in run_to_convergence
by default (measured, not adopted: docs/results/testcell_kernel_speed.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from residual_estimator_ros.testcell import acceleration as A
from residual_estimator_ros.testcell.engine import MultiCylinderEngine


def _state(v: np.ndarray) -> A.CycleState:
    """A small CycleState whose entries are affine in the vector v (length 4)."""
    q = np.ones((3, 5)) * np.array([1.0, 0.1, 2.5e5, 0.8, 0.0])
    q[:, 0] += 1e-3 * v[0] * np.array([1.0, 0.5, -0.3])
    q[:, 1] += 1e-3 * v[1] * np.array([0.2, -1.0, 0.4])
    q[:, 2] += 50.0 * v[2] * np.array([1.0, 1.0, 0.7])
    q[:, 3] = 0.8 * q[:, 0]
    vm = np.array([[3e-3, 0.0, 1e-4]]) * (1.0 + 1e-3 * v[3])
    vu = np.array([-250.0 + 0.1 * v[2]])
    return A.CycleState(q=q, vm=vm, vu=vu, a_throttle_m2=1.14e-4 * (1.0 + 1e-3 * (v[0] - v[3])))


def _sequence(lams: list[float], amps: list[np.ndarray], n: int) -> list[A.CycleState]:
    return [_state(sum(a * lam ** j for lam, a in zip(lams, amps))) for j in range(n)]


def test_rre_limit_is_exact_for_two_geometric_modes():
    amps = [np.array([4.0, 3.0, 5.0, 2.0]), np.array([0.5, -0.4, 0.2, 0.3])]
    seq = _sequence([0.72, 0.45], amps, A.N_SNAP)
    ex = A.CycleExtrapolator()
    out = [ex.add(s) for s in seq]
    assert out[:-1] == [None] * (A.N_SNAP - 1)
    target, limit = out[-1], _state(np.zeros(4))
    assert target is not None and ex.jumps == 1 and ex.samples == []
    np.testing.assert_allclose(target.q, limit.q, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(target.vm, limit.vm, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(target.vu, limit.vu, rtol=1e-9)
    assert target.a_throttle_m2 == pytest.approx(limit.a_throttle_m2, rel=1e-9)
    # the last sample itself is far from the limit: the extrapolation did the work
    assert abs(seq[-1].q[0, 0] - limit.q[0, 0]) > 1e-3


def test_alternating_sequence_is_refused():
    # a period-2 mode dominates (the throttle loop's overshoot): successive differences point
    # in opposite directions, which is not the geometric approach RRE is meant for here
    amps = [np.array([4.0, 3.0, 5.0, 2.0]), np.array([0.5, -0.4, 0.2, 0.3])]
    ex = A.CycleExtrapolator()
    for s in _sequence([-0.6, 0.3], amps, A.N_SNAP + 2):
        assert ex.add(s) is None
    assert ex.jumps == 0 and ex.refused == 3 and len(ex.samples) == A.N_SNAP - 1


def test_jump_larger_than_the_bound_is_refused():
    # a slow mode (0.97 per cycle) whose limit lies ~10 % of the density away
    amps = [np.array([120.0, 3.0, 5.0, 2.0])]
    ex = A.CycleExtrapolator()
    assert all(ex.add(s) is None for s in _sequence([0.97], amps, A.N_SNAP))
    assert ex.refused == 1


def test_engine_runs_without_extrapolation_by_default():
    eng = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
    assert eng.accelerate is False and eng.throttle_secant is False


def test_three_modes_are_not_exact_with_four_states():
    # the reference check above can fail: one mode more than N - 2 leaves an error
    amps = [np.array([4.0, 3.0, 5.0, 2.0]), np.array([0.5, -0.4, 0.2, 0.3]), np.array([-0.2, 0.1, 0.3, -0.1])]
    ex = A.CycleExtrapolator()
    target = [ex.add(s) for s in _sequence([0.72, 0.45, 0.2], amps, A.N_SNAP)][-1]
    assert target is not None
    assert abs(target.q[0, 0] - _state(np.zeros(4)).q[0, 0]) > 1e-7
