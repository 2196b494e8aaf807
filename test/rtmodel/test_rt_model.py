"""Evaluation: scalar vs compiled vs vectorised, interpolation, clamping, persistence."""

import json
import math

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.forms import basis_scalar, link_scalar, get_form
from residual_estimator_ros.rtmodel.model import RtModel
from helpers.rt_helpers import random_model


def _rand_inputs(m: RtModel, n: int, seed: int, margin: float = 0.15):
    """Random inputs, some outside the calibrated box by up to `margin` of each range."""
    rng = np.random.default_rng(seed)

    def u(lo, hi):
        w = hi - lo if hi > lo else abs(lo) * 0.1
        return rng.uniform(lo - margin * w, hi + margin * w, n)

    return (u(m.rpm[0], m.rpm[-1]), u(m.intake_phase_deg[0], m.intake_phase_deg[-1]),
            u(m.exhaust_phase_deg[0], m.exhaust_phase_deg[-1]), u(*m.p_int_range_pa), u(*m.p_exh_range_pa))


@pytest.mark.parametrize("form", ["fox", "fox_ratio", "flow_ratio", "flow", "flow_log"])
def test_scalar_compiled_vector_agree(form):
    m = random_model(form, seed=3, domain=True)
    X = _rand_inputs(m, 500, 1)
    vec, okv = m.evaluate_many(*X)
    for n in range(0, 500, 5):
        x = [a[n] for a in X]
        r1, ok1 = m.evaluate(*x)
        r2, ok2 = m.evaluate_compiled(*x)
        assert r1 == pytest.approx(vec[n], abs=1e-14) and r2 == pytest.approx(vec[n], abs=1e-14)
        assert ok1 == ok2 == bool(okv[n])
    assert (~okv).any() and okv.any()


def test_node_values_are_the_form_of_the_node_coefficients(any_model):
    m = any_model
    f = get_form(m.form)
    for k, i, j in [(0, 0, 0), (1, 2, 3), (2, 1, 2)]:
        pi, pe = 6.0e4, 1.05e5
        g = basis_scalar(f.basis_id, pi, pe)
        expect = link_scalar(f.form_id, float(np.dot(m.coef[k, i, j], g)))
        r, ok = m.evaluate(m.rpm[k], m.intake_phase_deg[i], m.exhaust_phase_deg[j], pi, pe)
        assert ok and r == pytest.approx(expect, abs=1e-15)


def test_bilinear_in_phase_and_linear_in_speed():
    m = random_model("fox", seed=5)  # RGF link: output linear in the coefficients when unclipped
    pi, pe = 5.0e4, 1.0e5
    node = lambda k, i, j: m.evaluate(m.rpm[k], m.intake_phase_deg[i], m.exhaust_phase_deg[j], pi, pe)[0]  # noqa
    ipm = 0.5 * (m.intake_phase_deg[0] + m.intake_phase_deg[1])
    epm = 0.25 * m.exhaust_phase_deg[1] + 0.75 * m.exhaust_phase_deg[2]
    # bilinear: weights (0.5, 0.5) x (0.25, 0.75) on cell (0..1, 1..2) at speed 0
    exp = 0.5 * (0.25 * node(0, 0, 1) + 0.75 * node(0, 0, 2)) + 0.5 * (0.25 * node(0, 1, 1) + 0.75 * node(0, 1, 2))
    assert m.evaluate(m.rpm[0], ipm, epm, pi, pe)[0] == pytest.approx(exp, abs=1e-15)
    # speed: 30 % of the way from speed 1 to 2 at a node
    rpm = m.rpm[1] + 0.3 * (m.rpm[2] - m.rpm[1])
    exp = 0.7 * node(1, 2, 3) + 0.3 * node(2, 2, 3)
    assert m.evaluate(rpm, m.intake_phase_deg[2], m.exhaust_phase_deg[3], pi, pe)[0] == pytest.approx(exp, abs=1e-15)


def test_speed_interpolates_rgf_not_coefficients_for_ratio_link():
    m = random_model("flow_ratio", seed=2)
    a = m.evaluate(m.rpm[0], 10, 10, 4e4, 1e5)[0]
    b = m.evaluate(m.rpm[1], 10, 10, 4e4, 1e5)[0]
    mid = m.evaluate(0.5 * (m.rpm[0] + m.rpm[1]), 10, 10, 4e4, 1e5)[0]
    assert mid == pytest.approx(0.5 * (a + b), abs=1e-15)


@pytest.mark.parametrize("arg,value", [(0, 500.0), (0, 9000.0), (1, -5.0), (1, 60.0), (2, -1.0), (2, 45.0),
                                       (3, 1e4), (3, 1.5e5), (4, 0.9e5), (4, 1.3e5)])
def test_out_of_range_is_clamped_and_flagged(arg, value):
    m = random_model("flow_ratio", seed=4)
    x = [2000.0, 20.0, 20.0, 6e4, 1.05e5]
    clamp_to = [m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, m.p_int_range_pa, m.p_exh_range_pa][arg]
    lo, hi = float(np.min(clamp_to)), float(np.max(clamp_to))
    y = list(x)
    y[arg] = value
    z = list(x)
    z[arg] = min(max(value, lo), hi)
    r, ok = m.evaluate(*y)
    rz, okz = m.evaluate(*z)
    assert not ok and okz
    assert r == rz  # the clamped value, not an extrapolation
    vec, okv = m.evaluate_many(*[np.array([v]) for v in y])
    assert not okv[0] and vec[0] == pytest.approx(r, abs=1e-15)


def test_domain_lower_limit_is_interpolated_and_clamped():
    m = random_model("flow_ratio", seed=8, domain=True)
    k, i, j = 1, 2, 3
    lim = m.p_int_min_pa[k, i, j]
    assert lim > m.p_int_range_pa[0]
    node = (m.rpm[k], m.intake_phase_deg[i], m.exhaust_phase_deg[j])
    r_at, ok_at = m.evaluate(*node, lim * 1.0001, 1.05e5)
    r_lo, ok_lo = m.evaluate(*node, lim * 0.8, 1.05e5)
    r_clamped, _ = m.evaluate(*node, lim, 1.05e5)
    assert ok_at and not ok_lo and r_lo == r_clamped
    # Between nodes the limit is the bilinear/linear blend of the node limits.
    rpm = 0.5 * (m.rpm[0] + m.rpm[1])
    ip = 0.5 * (m.intake_phase_deg[1] + m.intake_phase_deg[2])
    ep = m.exhaust_phase_deg[2]
    blend = 0.25 * (m.p_int_min_pa[0, 1, 2] + m.p_int_min_pa[0, 2, 2] + m.p_int_min_pa[1, 1, 2]
                    + m.p_int_min_pa[1, 2, 2])
    assert m.evaluate(rpm, ip, ep, blend * 1.001, 1.05e5)[1]
    assert not m.evaluate(rpm, ip, ep, blend * 0.999, 1.05e5)[1]


def test_non_finite_input_gives_nan_and_not_in_range():
    m = random_model("fox_ratio")
    for bad in (math.nan, math.inf):
        r, ok = m.evaluate(2000.0, bad, 20.0, 6e4, 1e5)
        assert math.isnan(r) and not ok
    r, ok = m.evaluate_many([2000.0, 2000.0], [10.0, 10.0], [5.0, 5.0], [6e4, math.nan], [1e5, 1e5])
    assert not math.isnan(r[0]) and ok[0] and math.isnan(r[1]) and not ok[1]


def test_single_speed_and_single_phase_calibrations():
    coef = np.full((1, 1, 2, 3), 0.01)
    coef[0, 0, 1] = 0.02
    m = RtModel(form="flow_ratio", rpm=np.array([1500.0]), intake_phase_deg=np.array([0.0]),
                exhaust_phase_deg=np.array([0.0, 20.0]), coef=coef, p_int_range_pa=(5e4, 9e4),
                p_exh_range_pa=(1e5, 1e5))
    r, ok = m.evaluate(1500.0, 0.0, 10.0, 6e4, 1e5)
    assert ok and 0 < r < 1
    assert not m.evaluate(1600.0, 0.0, 10.0, 6e4, 1e5)[1]
    assert m.evaluate(1600.0, 0.0, 10.0, 6e4, 1e5)[0] == r
    assert m.evaluate_many([1500.0], [0.0], [10.0], [6e4], [1e5])[0][0] == pytest.approx(r, abs=1e-15)


def test_save_load_roundtrip_and_tamper_detection(tmp_path):
    m = random_model("flow_ratio", seed=9)
    m.provenance = {"note": "test"}
    p = m.save(tmp_path / "cal.json")
    m2 = RtModel.load(p)
    assert m2.calibration_id == m.calibration_id and m2.provenance == {"note": "test"}
    x = (1700.0, 13.0, 27.0, 7e4, 1.04e5)
    assert m2.evaluate(*x) == m.evaluate(*x)
    d = json.loads(p.read_text())
    d["coef"][0][0][0][0] += 1e-3
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="does not match"):
        RtModel.load(p)
    d["format"] = "other"
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="not a real-time model calibration"):
        RtModel.load(p)


def test_bad_grids_are_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        RtModel(form="fox", rpm=np.array([2000.0, 1000.0]), intake_phase_deg=np.array([0.0]),
                exhaust_phase_deg=np.array([0.0]), coef=np.zeros((2, 1, 1, 3)),
                p_int_range_pa=(5e4, 9e4), p_exh_range_pa=(1e5, 1e5))
    with pytest.raises(ValueError, match="coef shape"):
        RtModel(form="fox", rpm=np.array([1000.0]), intake_phase_deg=np.array([0.0]),
                exhaust_phase_deg=np.array([0.0]), coef=np.zeros((2, 1, 1, 3)),
                p_int_range_pa=(5e4, 9e4), p_exh_range_pa=(1e5, 1e5))


def test_clamps_name_exactly_what_evaluate_clamps():
    """``clamps`` lists an input iff ``evaluate`` flags the point, and evaluating the model at the
    values it reports gives the same RGF, in range."""
    m = random_model("flow_log", seed=5)
    rng = np.random.default_rng(11)
    lo = np.array([m.rpm[0], m.intake_phase_deg[0], m.exhaust_phase_deg[0], m.p_int_range_pa[0], m.p_exh_range_pa[0]])
    hi = np.array([m.rpm[-1], m.intake_phase_deg[-1], m.exhaust_phase_deg[-1], m.p_int_range_pa[1],
                   m.p_exh_range_pa[1]])
    n_out = 0
    for _ in range(400):
        x = lo + (hi - lo) * rng.uniform(-0.2, 1.2, 5)
        r, ok = m.evaluate(*x)
        clamps, used = m.clamps(*x)
        assert ok == (not clamps)
        n_out += not ok
        r_used, ok_used = m.evaluate(*used)
        assert ok_used and r_used == pytest.approx(r, abs=1e-12)
        for c in clamps:
            assert c.clamped_to == used[["engine_speed_rpm", "intake_cam_phase_deg", "exhaust_cam_phase_deg",
                                         "intake_pressure_pa", "exhaust_pressure_pa"].index(c.name)]
            assert c.name in c.describe() and c.reason
    assert 50 < n_out < 400
    clamps, used = m.clamps(2000.0, math.nan, 20.0, 6e4, 1e5)  # non-finite: invalid, not a clamp
    assert clamps == [] and all(math.isnan(v) for v in used)
