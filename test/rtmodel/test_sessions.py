"""Recorded-session windows -> fit data: steadiness and convergence checks with reasons, the
split by whole operating points, attribution to the table axes, and the DOE plan."""

import math

import pytest

from types import SimpleNamespace

from residual_estimator_ros.rtmodel.doe import DoePlan
from residual_estimator_ros.rtmodel.sessions import (SplitFractions, assign_splits, fit_data, session_windows,
                                                     snap_to_axes)

from helpers.synth import averages


def est(first, last, rgf=0.2, converged=True, cylinder=0, status="ok"):
    """The ResidualEstimate record attributes the session reader uses (estimate.estimator.Estimate)."""
    return SimpleNamespace(first_cycle=first, last_cycle=last, cylinder=cylinder, rgf=rgf, rgf_sigma=0.01,
                           rgf_burned=rgf, converged=converged, status=status)


def session():
    avs = [averages(c, intake_phase=30.2) for c in range(1, 11)]                 # point A, steady
    avs += [averages(c, intake_phase=30.2 + (5.0 if c == 15 else 0)) for c in range(11, 21)]  # cam jumps
    avs += [averages(c, intake_phase=50.1, map_pa=0.6e5) for c in range(21, 31)]  # point B
    avs += [averages(c, intake_phase=50.1, map_pa=0.6e5) for c in range(31, 35)]  # 35..40 missing
    ests = [est(1, 10), est(11, 20), est(21, 30, rgf=0.3), est(31, 40), est(1, 10, cylinder=1),
            est(41, 50, converged=False, status="max_iterations")]
    return session_windows("bag1", ests, avs)


def test_windows_used_only_when_converged_and_steady_with_the_reason():
    ws = session()
    assert len(ws) == 5  # engine mean only
    used = {(w.first_cycle, w.last_cycle): w for w in ws if w.used}
    assert set(used) == {(1, 10), (21, 30)}
    why = {(w.first_cycle, w.last_cycle): w.reason for w in ws if not w.used}
    assert "not steady: intake_phase_deg spread 5" in why[(11, 20)]
    assert "only 4 of 10 cycles" in why[(31, 40)]
    assert "not converged (max_iterations)" in why[(41, 50)]
    a = used[(1, 10)]
    assert a.intake_phase_deg == pytest.approx(30.2) and a.p_int_pa == pytest.approx(0.9e5) and a.rgf == 0.2


def test_split_keeps_operating_points_whole_and_is_reproducible():
    ws = session() + session()  # the same two points twice (a second bag of the same plan)
    pts = assign_splits(ws, SplitFractions(0.3, 0.3))
    assert sum(len(v) for v in pts.values()) == 2
    for key in {w.point for w in ws if w.used}:
        assert len({w.split for w in ws if w.point == key}) == 1
    again = session() + session()
    assert assign_splits(again, SplitFractions(0.3, 0.3)) == pts
    with pytest.raises(ValueError, match="sum below 1"):
        SplitFractions(0.6, 0.5)


def test_snap_to_axes_and_fit_data():
    ws = session()
    snap_to_axes(ws, [1400.0], [30.0, 50.0], [0.0, 20.0], tol_rpm=20.0, tol_phase_deg=1.0)
    used = [w for w in ws if w.used]
    assert {w.intake_phase_deg for w in used} == {30.0, 50.0}
    assert used[0].spread["intake_phase_deg_measured"] == pytest.approx(30.2)
    assert used[0].exhaust_phase_deg == 5.0  # 5 deg off the nodes: kept as measured
    assign_splits(ws, SplitFractions(0.0, 0.0))
    d = fit_data(ws, "fit")
    assert len(d) == 2 and sorted(d.rgf.tolist()) == [0.2, 0.3]
    off = session()
    snap_to_axes(off, [2000.0], [30.0, 50.0], [0.0], tol_rpm=20.0, tol_phase_deg=1.0)
    assert not any(w.used for w in off) and "not within 20 of a calibrated speed" in off[0].reason


def test_doe_plan_points_schedule_and_bad_plans(tmp_path):
    p = tmp_path / "plan.yaml"
    p.write_text("hold_s: 3\npoints:\n  - {rpm: 1400, intake_phase_deg: 30, exhaust_phase_deg: 40, map_bar: 0.6, "
                 "p_exh_pa: 105000}\nfactorial:\n  rpm: [1400]\n  intake_phase_deg: [30, 50]\n"
                 "  exhaust_phase_deg: [40]\n  map_bar: [0.9]\n  p_exh_bar: [1.05]\n")
    plan = DoePlan.load(p)
    assert len(plan.points) == 3 and plan.points[0].p_int_pa == pytest.approx(0.6e5)
    sp = plan.schedule_params()
    assert sp["schedule.rpm"] == [1400.0] * 3 and sp["schedule.duration_s"] == [3.0] * 3
    assert sp["schedule.p_exh_pa"][1] == pytest.approx(1.05e5)
    with pytest.raises(ValueError, match="looks like bar"):
        DoePlan.from_dict({"points": [{"rpm": 1400, "intake_phase_deg": 0, "exhaust_phase_deg": 0,
                                       "map_pa": 0.9, "p_exh_pa": 1.0}]})
    with pytest.raises(ValueError, match="needs map_pa or map_bar"):
        DoePlan.from_dict({"points": [{"rpm": 1400, "intake_phase_deg": 0, "exhaust_phase_deg": 0,
                                       "p_exh_pa": 1e5}]})
    with pytest.raises(ValueError, match="no operating points"):
        DoePlan.from_dict({"hold_s": 2})
    with pytest.raises(ValueError, match="unknown keys"):
        DoePlan.from_dict({"point": []})


def test_a_doe_schedule_step_needs_every_input():
    from residual_estimator_ros.nodes.testcell_worker import build_point, schedule_from_params

    base = {"schedule.case": ["8"], "schedule.intake_phase_deg": [30.0], "schedule.exhaust_phase_deg": [40.0],
            "schedule.map_pa": [0.6e5], "schedule.duration_s": [2.0]}
    (step,) = schedule_from_params({**base, "schedule.rpm": [1600.0], "schedule.p_exh_pa": [1.05e5]})
    op = build_point("gm42_l6", step)
    assert (op.rpm, op.map_pa, op.pexh_pa, op.nmep_pa) == (1600.0, 0.6e5, 1.05e5, None)
    assert (op.intake_phase_deg, op.exhaust_phase_deg) == (30.0, 40.0)
    (plain,) = schedule_from_params({**base, "schedule.rpm": [math.nan], "schedule.p_exh_pa": [math.nan]})
    assert not plain.is_doe and set(plain.key()) == {"case", "ip", "ep", "map"}  # cache keys unchanged
    with pytest.raises(ValueError, match="DOE step"):
        schedule_from_params({**base, "schedule.map_pa": [math.nan], "schedule.rpm": [1600.0],
                              "schedule.p_exh_pa": [1.05e5]})
