"""Domain limit of a smooth calibration (rtmodel.domain): a point the fit data support is in range,
one beyond each bound is not, and the clamp says which input, to what and why."""

import json

import numpy as np
import pytest

from helpers.rt_helpers import random_model
from residual_estimator_ros.rtmodel.domain import (CANDIDATES, DomainRule, DomainSpace, choose_rule, domain_limit,
                                                   flagged_loss, with_limit)
from residual_estimator_ros.rtmodel.fit import FitData
from residual_estimator_ros.rtmodel.model import OUTSIDE_MAPPED, RtModel

PE = 1.05e5  # exhaust pressure of every point, Pa


def _cluster_fit() -> FitData:
    """Fit points only in the low-speed, low-overlap part of the box (1000-2000 rpm, 0-20 deg), at
    P_int 50 kPa (and one 45 kPa point), so the rest of the box is unsupported."""
    g = np.array(np.meshgrid([1000.0, 1500.0, 2000.0], [0.0, 10.0, 20.0], [0.0, 10.0, 20.0], indexing="ij"))
    rpm, ip, ep = (a.ravel() for a in g)
    p_int = np.full(rpm.size, 5.0e4)
    p_int[0] = 4.5e4
    return FitData(rpm, ip, ep, p_int, np.full(rpm.size, PE), np.full(rpm.size, 0.1),
                   [f"k{i}" for i in range(rpm.size)])


@pytest.fixture(scope="module")
def limited():
    base = random_model("flow", seed=5, n=(5, 5, 5))        # 1000-3000 rpm, 0-40 deg, P_int 30-95 kPa
    fit = _cluster_fit()
    rule = DomainRule(DomainSpace.CAM, support_quantile=1.0, floor_neighbours=4)
    axes = (base.rpm.tolist(), base.intake_phase_deg.tolist(), base.exhaust_phase_deg.tolist())
    lim = domain_limit(rule, None, fit, axes, base.p_int_range_pa)
    return base, fit, lim, with_limit(base, lim)


def _check(m: RtModel, x, in_range: bool):
    """evaluate, evaluate_many and clamps agree; returns the clamps."""
    r, ok = m.evaluate(*x)
    rv, okv = m.evaluate_many(*[np.array([v]) for v in x])
    clamps, used = m.clamps(*x)
    assert ok is in_range and bool(okv[0]) is in_range and (clamps == []) is in_range
    assert np.isfinite(r) and r == pytest.approx(float(rv[0]), abs=1e-12)
    assert m.evaluate(*used)[0] == pytest.approx(r, abs=1e-12)  # the value is the model at the used inputs
    return clamps


def test_support_radius_is_the_fit_points_largest_neighbour_spacing(limited):
    _base, _fit, lim, _m = limited
    # scaled cam coordinates: speed step 500 of a 1000 range, phaser steps 10 of 20 -> spacing 0.5
    assert lim.support_radius == pytest.approx(0.5)
    assert 0 < lim.n_unsupported < lim.n_nodes


def test_point_inside_the_fitted_region_is_in_range(limited):
    _base, _fit, _lim, m = limited
    assert _check(m, (1500.0, 10.0, 10.0, 6.0e4, PE), True) == []


def test_point_far_from_every_fit_point_is_flagged_outside_the_mapped_domain(limited):
    base, _fit, _lim, m = limited
    x = (3000.0, 40.0, 40.0, 9.0e4, PE)          # inside the box, far from the cluster
    assert base.evaluate(*x)[1]                    # the box alone calls it in range
    (c,) = _check(m, x, False)
    assert c.name == "intake_pressure_pa" and c.reason == OUTSIDE_MAPPED
    assert c.clamped_to == pytest.approx(m.p_int_range_pa[1]) and c.value == 9.0e4


def test_point_below_the_neighbourhood_p_int_is_flagged_with_the_limit(limited):
    _base, _fit, lim, m = limited
    (c,) = _check(m, (1500.0, 10.0, 10.0, 4.0e4, PE), False)
    assert c.name == "intake_pressure_pa" and c.reason == "below the mapped P_int limit"
    assert c.clamped_to == pytest.approx(lim.p_int_min_pa[1, 1, 1]) and 4.5e4 <= c.clamped_to <= 5.0e4


@pytest.mark.parametrize("i, value, reason", [
    (0, 900.0, "below range"), (0, 3100.0, "above range"), (1, -5.0, "below range"), (1, 45.0, "above range"),
    (2, -5.0, "below range"), (2, 45.0, "above range"), (3, 9.9e4, "above range"), (4, 0.9e5, "below range"),
    (4, 1.2e5, "above range")])
def test_each_box_bound_still_flags_and_names_its_input(limited, i, value, reason):
    _base, _fit, _lim, m = limited
    x = [1500.0, 10.0, 10.0, 6.0e4, PE]
    x[i] = value
    clamps = _check(m, tuple(x), False)
    names = {c.name: c for c in clamps}
    from residual_estimator_ros.rtmodel.model import RT_INPUTS

    assert names[RT_INPUTS[i]].reason == reason and names[RT_INPUTS[i]].value == value


def test_no_floor_neighbours_keeps_the_range_bound_at_supported_nodes(limited):
    base, fit, _lim, _m = limited
    axes = (base.rpm.tolist(), base.intake_phase_deg.tolist(), base.exhaust_phase_deg.tolist())
    lim0 = domain_limit(DomainRule(DomainSpace.CAM, 1.0, 0), None, fit, axes, base.p_int_range_pa)
    lo, hi = base.p_int_range_pa
    assert set(np.unique(lim0.p_int_min_pa)) <= {lo, hi}
    assert with_limit(base, lim0).evaluate(1500.0, 10.0, 10.0, 3.1e4, PE)[1]


def test_flagged_loss_counts_a_flagged_point_as_the_penalty():
    err = np.array([0.0, 0.05])
    assert flagged_loss(err, [True, True]) == pytest.approx(np.sqrt(0.05**2 / 2))
    assert flagged_loss(err, [True, False]) == pytest.approx(np.sqrt(0.015**2 / 2))  # flagging a 5 % miss helps
    assert flagged_loss(np.array([0.01]), [False]) > flagged_loss(np.array([0.01]), [True])  # a 1 % hit does not


def test_choose_rule_takes_the_smallest_validation_loss_and_records_every_candidate(limited):
    base, fit, _lim, _m = limited
    # validation: one good point inside, one point far outside where the model is (made) 10 % off
    rgf_in = base.evaluate(1500.0, 10.0, 10.0, 6.0e4, PE)[0]
    rgf_out = base.evaluate(3000.0, 40.0, 40.0, 9.0e4, PE)[0] + 0.10
    val = FitData(np.array([1500.0, 3000.0]), np.array([10.0, 40.0]), np.array([10.0, 40.0]),
                  np.array([6.0e4, 9.0e4]), np.array([PE, PE]), np.array([rgf_in, rgf_out]), ["v0", "v1"])
    cands = [DomainRule(DomainSpace.CAM, 1.0, 0), DomainRule(DomainSpace.CAM, 0.9, 4)]
    model, comp = choose_rule(base, None, fit, val, candidates=cands)
    assert set(comp["results"]) == {c.label() for c in cands}
    best = min(comp["results"], key=lambda k: comp["results"][k]["loss"])
    assert comp["chosen"] == best
    assert model.evaluate(1500.0, 10.0, 10.0, 6.0e4, PE)[1] and not model.evaluate(3000.0, 40.0, 40.0, 9.0e4, PE)[1]
    assert model.calibration_id != base.calibration_id and model.provenance["domain"]["rule"]["space"] == "cam"


def test_precomputed_limits_give_the_same_choice_and_must_match_the_candidates(limited):
    from residual_estimator_ros.rtmodel.domain import candidate_limits

    base, fit, _lim, _m = limited
    val = FitData(np.array([1500.0, 3000.0]), np.array([10.0, 40.0]), np.array([10.0, 40.0]),
                  np.array([6.0e4, 9.0e4]), np.array([PE, PE]), np.array([0.1, 0.3]), ["v0", "v1"])
    cands = [DomainRule(DomainSpace.CAM, 1.0, 0), DomainRule(DomainSpace.CAM, 0.9, 4)]
    m1, c1 = choose_rule(base, None, fit, val, candidates=cands)
    lims = candidate_limits(base, None, fit, cands)
    m2, c2 = choose_rule(base, None, fit, val, candidates=cands, limits=lims)
    assert c1 == c2 and m1.calibration_id == m2.calibration_id
    with pytest.raises(ValueError, match="precomputed limits"):
        choose_rule(base, None, fit, val, candidates=cands, limits=lims[::-1])


def test_limit_survives_save_and_load(limited, tmp_path):
    _base, _fit, _lim, m = limited
    p = m.save(tmp_path / "cal.json")
    back = RtModel.load(p)
    assert back.calibration_id == m.calibration_id
    np.testing.assert_array_equal(back.p_int_min_pa, m.p_int_min_pa)
    assert json.loads(p.read_text())["provenance"]["domain"]["n_unsupported_nodes"] == _lim.n_unsupported


def test_physical_space_runs_on_the_engine_valve_gear():
    """The default rule's coordinates (the smooth form's inputs) from the engine file's valve gear."""
    from residual_estimator_ros.rtmodel.overlap import ValveGear

    fit = _cluster_fit()
    base = random_model("flow", seed=5, n=(3, 3, 3))
    axes = (base.rpm.tolist(), base.intake_phase_deg.tolist(), base.exhaust_phase_deg.tolist())
    lim = domain_limit(DomainRule(), ValveGear("gm42_l6"), fit, axes, base.p_int_range_pa)
    assert lim.support_radius > 0 and lim.p_int_min_pa.shape == (3, 3, 3)
    assert with_limit(base, lim).evaluate(1500.0, 10.0, 10.0, 6.0e4, PE)[1]
    assert len({c.space for c in CANDIDATES}) == 2


def test_bad_rules_are_refused(limited):
    base, fit, _lim, _m = limited
    axes = (base.rpm.tolist(), base.intake_phase_deg.tolist(), base.exhaust_phase_deg.tolist())
    for rule in (DomainRule(DomainSpace.CAM, 0.0, 4), DomainRule(DomainSpace.CAM, 1.0, -1)):
        with pytest.raises(ValueError, match="bad domain rule"):
            domain_limit(rule, None, fit, axes, base.p_int_range_pa)


def test_rtmodel_eval_names_the_out_of_domain_input_and_its_limit(limited, tmp_path, capsys):
    """`rgf rtmodel eval` says which input was clamped, to what and why (issue 11's bad-input contract)."""
    from residual_estimator_ros.cli import main

    _base, _fit, _lim, m = limited
    cal = m.save(tmp_path / "cal.json")
    capsys.readouterr()
    args = ["rtmodel", "eval", "--calibration", str(cal), "--intake", "40", "--exhaust", "40", "--p-exh", str(PE)]
    assert main(args + ["--rpm", "3000", "--p-int", "90000", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert not ev["in_range"] and ev["clamped"] == [
        {"input": "intake_pressure_pa", "value": 90000.0, "clamped_to": pytest.approx(m.p_int_range_pa[1]),
         "reason": OUTSIDE_MAPPED}]
    assert main(args + ["--rpm", "3000", "--p-int", "90000"]) == 0
    assert "outside the mapped domain" in capsys.readouterr().out


def test_output_limit_is_chosen_with_the_rule_only_where_it_lowers_the_loss(limited):
    """choose_rule ranks every rule with and without the output limit: the limit wins when it flags a
    validation point the model misses by more than the flag penalty, and loses (ties go to none)
    when it flags nothing."""
    from residual_estimator_ros.rtmodel.domain import rgf_max_candidates

    base, fit, _lim, _m = limited
    cands = [DomainRule(DomainSpace.CAM, 1.0, 0)]
    x = [(1500.0, 10.0, 10.0, 6.0e4, PE), (1200.0, 5.0, 15.0, 5.5e4, PE)]
    pred = [base.evaluate(*p)[0] for p in x]
    assert all(base.evaluate(*p)[1] for p in x)
    cut = 0.5 * (pred[0] + pred[1])        # between the two points' model values
    hi = int(np.argmax(pred))
    true = list(pred)
    true[hi] = pred[hi] + 0.05             # the model misses the point above the cut by 5 % RGF
    val = FitData(*[np.array(a) for a in zip(*x)], np.array(true), ["v0", "v1"])
    m, comp = choose_rule(base, None, fit, val, candidates=cands, rgf_maxes=rgf_max_candidates(cut))
    assert len(comp["results"]) == 2 and comp["chosen"].endswith(f"rgf_max {cut:g}") and m.rgf_max == cut
    assert not m.evaluate(*x[hi])[1] and m.evaluate(*x[1 - hi])[1]
    assert m.provenance["output_limit"]["rgf_max"] == cut
    # a limit above every validation value flags nothing: the tie goes to no limit
    m2, comp2 = choose_rule(base, None, fit, val, candidates=cands, rgf_maxes=rgf_max_candidates(0.99))
    assert m2.rgf_max is None and "rgf_max" not in comp2["chosen"]
    assert rgf_max_candidates(None) == (None,)


def test_rtmodel_eval_names_the_limited_output(limited, tmp_path, capsys):
    """An in-range input whose model RGF is above the output limit: `rgf rtmodel eval` says the RGF
    was limited and to what, and publishes the model's value."""
    from residual_estimator_ros.cli import main

    base, _fit, lim, _m = limited
    x = (1500.0, 10.0, 10.0, 6.0e4, PE)
    r, _ok = base.evaluate(*x)
    m = with_limit(base, lim, rgf_max=0.9 * r)
    cal = m.save(tmp_path / "cal.json")
    capsys.readouterr()
    args = ["rtmodel", "eval", "--calibration", str(cal), "--rpm", "1500", "--intake", "10", "--exhaust", "10",
            "--p-int", "60000", "--p-exh", str(PE)]
    assert main(args + ["--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert not ev["in_range"] and ev["rgf"] == r
    assert ev["clamped"] == [{"input": "rgf", "value": r, "clamped_to": 0.9 * r,
                              "reason": "model RGF above the calibration's output limit (published unclamped)"}]
    assert main(args) == 0
    assert "output limited: rgf" in capsys.readouterr().out


def test_low_rgf_floor_is_where_the_model_falls_to_the_threshold(limited):
    """low_rgf_floor: at every node, the model read at the upper P_exh bound is above the threshold
    just below the floor (one 0.5 kPa step) and at most the threshold from the floor up (checked on a
    few P_int values); a threshold above every model value gives the lower P_int bound."""
    from residual_estimator_ros.rtmodel.domain import LOW_RGF_FLOOR_STEP_PA, low_rgf_floor

    base, _fit, _lim, _m = limited
    pe_hi = base.p_exh_range_pa[1]
    rr, ii, ee = np.meshgrid(base.rpm, base.intake_phase_deg, base.exhaust_phase_deg, indexing="ij")
    lo, hi = base.p_int_range_pa
    mid = float(np.median([base.evaluate(r, i, e, 0.5 * (lo + hi), pe_hi)[0]
                           for r, i, e in zip(rr.ravel(), ii.ravel(), ee.ravel())]))
    floor = low_rgf_floor(base, mid)
    assert floor.shape == base.p_int_min_pa.shape and np.all((floor >= lo) & (floor <= hi))
    assert np.any(floor > lo + 1.0) and np.any(floor < hi - 1.0)  # the threshold binds at some nodes only
    for n in range(rr.size):
        x, f = (rr.ravel()[n], ii.ravel()[n], ee.ravel()[n]), floor.ravel()[n]
        if f < hi - 1.0:
            assert all(base.evaluate(*x, p, pe_hi)[0] <= mid + 1e-12 for p in np.linspace(f, hi, 7))
        if f > lo + 1.0:
            assert base.evaluate(*x, f - LOW_RGF_FLOOR_STEP_PA, pe_hi)[0] > mid
    assert np.all(low_rgf_floor(base, 0.999) == lo)


def test_relaxed_floor_flags_only_where_the_model_reads_high(limited):
    """relax_floor lowers a supported node's MAP floor to where the model reads at most floor_rgf,
    never raises it, leaves unsupported nodes at the upper bound, and names itself in the rule; a
    point below the old floor is in range after it exactly when the model there reads low."""
    from residual_estimator_ros.rtmodel.domain import low_rgf_floor, relax_floor

    base, _fit, lim, m_old = limited
    tau = 0.3
    rel = relax_floor(lim, base, tau)
    hi = base.p_int_range_pa[1]
    q0, q1 = lim.p_int_min_pa, rel.p_int_min_pa
    unsupported = q0 >= hi * (1 - 1e-9)
    assert np.all(q1 <= q0) and np.all(q1[unsupported] == q0[unsupported])
    assert np.allclose(q1[~unsupported], np.minimum(q0, low_rgf_floor(base, tau))[~unsupported])
    assert rel.rule.floor_rgf == tau and rel.rule.label().endswith("/floor_rgf 0.3")
    assert relax_floor(lim, base, None) is lim and "floor_rgf" not in lim.rule.to_dict()
    x = (1500.0, 10.0, 10.0, 4.0e4, PE)        # below the fitted 50 kPa of its (supported) region
    assert not m_old.evaluate(*x)[1]
    # the model reads below 99.9 % everywhere: no floor left where there is support, and none added
    assert with_limit(base, relax_floor(lim, base, 0.999)).evaluate(*x)[1]
    assert not with_limit(base, relax_floor(lim, base, 0.999)).evaluate(3000.0, 40.0, 40.0, 9.0e4, PE)[1]
    # a threshold below every model value leaves the floor as it was
    assert np.array_equal(relax_floor(lim, base, 1e-6).p_int_min_pa, q0)
    with pytest.raises(ValueError):
        relax_floor(lim, base, 1.5)


def test_choose_rule_ranks_the_relaxed_floor_and_keeps_it_only_when_it_wins(limited):
    """A validation point below the fitted MAP that the model gets right: the relaxed floor brings it
    in range and wins; with a wrong truth there it costs more than the flag, and the floor stays."""
    from residual_estimator_ros.rtmodel.domain import relax_floor

    base, fit, lim, _m = limited
    cands = [lim.rule]
    x = (1500.0, 10.0, 10.0, 4.0e4, PE)
    r, _ = base.evaluate(*x)
    tau = float(min(0.95, base.evaluate(*x[:4], base.p_exh_range_pa[1])[0] + 0.05))  # the point reads low
    assert with_limit(base, relax_floor(lim, base, tau)).evaluate(*x)[1]
    for err, relaxed in ((0.0, True), (0.05, False)):
        val = FitData(*[np.array([v]) for v in x], np.array([r - err]), ["v0"])
        m, comp = choose_rule(base, None, fit, val, candidates=cands, floor_rgfs=(None, tau))
        assert len(comp["results"]) == 2 and ("floor_rgf" in comp["chosen"]) is relaxed
        assert m.evaluate(*x)[1] is relaxed
