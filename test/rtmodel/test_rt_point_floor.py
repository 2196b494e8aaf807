"""The pointwise MAP floor ``floor_rgf_point`` (issue 11 session 11): a P_int below a supported node
limit is kept, and not flagged, exactly where the model's own RGF at that point is at most tau; an
unsupported limit (the upper P_int bound) always flags. One definition in the Python path, the numba
kernels and the exported C; clamps() keeps its contract; the content hash covers tau only when set;
the fit ranks it with the domain rule and keeps it only when it lowers the validation loss."""

import ctypes
import dataclasses
import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from helpers.rt_helpers import random_model
from residual_estimator_ros.rtmodel.domain import (DomainRule, DomainSpace, choose_rule, domain_limit,
                                                   with_limit, with_point_floor)
from residual_estimator_ros.rtmodel.export_c import export_c
from residual_estimator_ros.rtmodel.fit import FitData
from residual_estimator_ros.rtmodel.model import RtModel

CC = shutil.which("gcc") or shutil.which("cc")
PE = 1.05e5  # exhaust pressure, Pa


def _floored(tau, seed=5, unsupported_corner=True):
    """A random flow model with a non-box P_int floor (30-70 kPa rising with overlap) and, optionally, the
    high-overlap corner unsupported (limit at the upper P_int bound), with the pointwise floor tau."""
    m = random_model("flow", seed=seed, n=(3, 4, 5), domain=True)
    plo = m.p_int_min_pa.copy()
    if unsupported_corner:
        plo[:, -1, -2:] = m.p_int_range_pa[1]
    return dataclasses.replace(m, p_int_min_pa=plo, calibration_id="", floor_rgf_point=tau)


def _points(m, n=3000, seed=2):
    """Random inputs in and around the calibrated box, most of them in the P_int range (so the floor acts)."""
    rng = np.random.default_rng(seed)
    lo = np.array([m.rpm[0], m.intake_phase_deg[0], m.exhaust_phase_deg[0], m.p_int_range_pa[0], m.p_exh_range_pa[0]])
    hi = np.array([m.rpm[-1], m.intake_phase_deg[-1], m.exhaust_phase_deg[-1], m.p_int_range_pa[1],
                   m.p_exh_range_pa[1]])
    return [tuple(lo + (hi - lo) * rng.uniform(-0.05, 1.05, 5)) for _ in range(n)]


def _tau_between(m, X):
    """A tau that splits the floored points' own raw RGF values (some read above it, some below)."""
    raw = m.tables_only()
    r = [raw.evaluate(*x)[0] for x in X if x[3] < m._p_int_min_at(*np.clip(x[:3], [m.rpm[0], m.intake_phase_deg[0],
         m.exhaust_phase_deg[0]], [m.rpm[-1], m.intake_phase_deg[-1], m.exhaust_phase_deg[-1]]))]
    return float(np.median(r))


def test_lift_is_exactly_where_the_model_reads_at_most_tau_at_a_supported_limit():
    base = _floored(None)
    X = _points(base)
    tau = _tau_between(base, X)
    m = dataclasses.replace(base, calibration_id="", floor_rgf_point=tau)
    raw = base.tables_only()
    n_lifted = n_kept_flag = n_unsupported = 0
    for x in X:
        r0, ok0 = base.evaluate(*x)
        r, ok = m.evaluate(*x)
        rr, okr = raw.evaluate(*x)
        clamps0, used0 = base.clamps(*x)
        floored = any(c.name == "intake_pressure_pa" and c.reason != "below range" for c in clamps0)
        box_ok = okr  # the raw tables flag only the box (and no output limit here)
        if not floored:
            assert (r, ok) == (r0, ok0)  # the option changes nothing where the floor does not act
            continue
        unsupported = any("outside the mapped domain" in c.reason for c in clamps0)
        if unsupported:
            assert (r, ok) == (r0, ok0)
            n_unsupported += 1
        elif rr <= tau:
            assert r == pytest.approx(rr, abs=1e-14) and ok == box_ok  # kept: the model at the unraised P_int
            n_lifted += 1
        else:
            assert (r, ok) == (r0, ok0) and not ok  # reads high: flagged at the limit as before
            n_kept_flag += 1
    assert n_lifted > 50 and n_kept_flag > 50 and n_unsupported > 20


def test_unsupported_limits_are_never_lifted():
    m = _floored(0.99)
    hi = m.p_int_range_pa[1]
    x = (2000.0, m.intake_phase_deg[-1], m.exhaust_phase_deg[-1], 0.5 * (m.p_int_range_pa[0] + hi), PE)
    r, ok = m.evaluate(*x)
    clamps, used = m.clamps(*x)
    assert not ok and used[3] == pytest.approx(hi) and "outside the mapped domain" in clamps[0].reason
    # a supported node with tau above every value: the floor no longer flags
    x2 = (2000.0, 20.0, 20.0, m.p_int_range_pa[0] + 1.0e3, PE)
    assert _floored(None).clamps(*x2)[0] and m.evaluate(*x2)[1] and m.clamps(*x2) == ([], x2)


def test_clamps_keep_the_contract_and_the_used_inputs_give_the_value():
    base = _floored(None)
    X = _points(base, 1500, seed=4)
    m = dataclasses.replace(base, calibration_id="", floor_rgf_point=_tau_between(base, X), rgf_max=0.9 *
                            max(base.evaluate(*x)[0] for x in X))
    for x in X:
        r, ok = m.evaluate(*x)
        clamps, used = m.clamps(*x)
        assert ok == (not clamps)
        assert m.evaluate(*used)[0] == pytest.approx(r, abs=1e-14)


def _c_eval(m, tmp_path, prefix):
    _h, c = export_c(m, tmp_path, prefix=prefix)
    so = tmp_path / f"lib{prefix}.so"
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", str(c), "-o",
                    str(so), "-lm"], check=True, capture_output=True)
    f = getattr(ctypes.CDLL(str(so)), f"{prefix}_eval")
    f.argtypes = [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    f.restype = ctypes.c_int

    def ev(*x):
        out = ctypes.c_double()
        ret = f(*map(float, x), ctypes.byref(out))
        return out.value, ret == 1
    return ev


@pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
@pytest.mark.parametrize("form", ["flow", "flow_ratio", "flow_log", "fox"])
def test_python_numba_and_c_agree_with_the_pointwise_floor(tmp_path, form):
    base = random_model(form, seed=11, n=(3, 4, 5), domain=True)
    plo = base.p_int_min_pa.copy()
    plo[:, -1, -2:] = base.p_int_range_pa[1]
    base = dataclasses.replace(base, p_int_min_pa=plo, calibration_id="")
    X = _points(base, 2500, seed=6)
    tau = _tau_between(base, X)
    for k, (t, rmax) in enumerate(((tau, None), (tau, 1.02 * tau), (None, None))):
        m = dataclasses.replace(base, calibration_id="", floor_rgf_point=t, rgf_max=rmax)
        py = np.array([m.evaluate(*x) for x in X])
        nb_r, nb_ok = m.evaluate_many(*np.array(X).T)
        nb1 = np.array([m.evaluate_compiled(*x) for x in X[:200]])
        c = _c_eval(m, tmp_path, f"rt_pf{k}")
        cc = np.array([c(*x) for x in X])
        assert (py[:, 1] == nb_ok).all() and (py[:, 1] == cc[:, 1]).all() and (nb1[:, 1] == py[:200, 1]).all()
        assert np.allclose(nb_r, py[:, 0], rtol=1e-12, atol=1e-13)
        assert np.allclose(cc[:, 0], py[:, 0], rtol=1e-12, atol=1e-13)
        assert np.allclose(nb1[:, 0], py[:200, 0], rtol=1e-12, atol=1e-13)
        if t is not None:  # the option acts on these points (more in range than without it)
            without = dataclasses.replace(m, calibration_id="", floor_rgf_point=None)
            assert py[:, 1].sum() > without.evaluate_many(*np.array(X).T)[1].sum() + 20
    h = (tmp_path / "rt_pf0.h").read_text()
    assert f"RT_PF0_FLOOR_RGF_POINT {tau!r}" in h and "RT_PF2_FLOOR_RGF_POINT (-HUGE_VAL)" in (
        tmp_path / "rt_pf2.h").read_text()


def test_hash_covers_tau_only_when_set_and_the_file_keeps_it(tmp_path):
    none = _floored(None)
    assert "floor_rgf_point" not in none.to_dict()
    a, b = _floored(0.25), _floored(0.3)
    assert len({none.content_hash(), a.content_hash(), b.content_hash()}) == 3
    # never the same id as an output limit of the same value
    assert dataclasses.replace(none, calibration_id="", rgf_max=0.25).content_hash() != a.content_hash()
    p = a.save(tmp_path / "cal.json")
    back = RtModel.load(p)
    assert back.floor_rgf_point == 0.25 and back.calibration_id == a.calibration_id
    d = json.loads(p.read_text())
    d["floor_rgf_point"] = 0.35
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="does not match"):
        RtModel.load(p)
    for bad in (0.0, 1.0, math.nan, -0.2):
        with pytest.raises(ValueError, match="floor_rgf_point"):
            _floored(bad)


def _cluster():
    """Fit points at 1000-2000 rpm, 0-20 deg, P_int 50 kPa: a supported floor at 50 kPa there."""
    g = np.array(np.meshgrid([1000.0, 1500.0, 2000.0], [0.0, 10.0, 20.0], [0.0, 10.0, 20.0], indexing="ij"))
    rpm, ip, ep = (a.ravel() for a in g)
    return FitData(rpm, ip, ep, np.full(rpm.size, 5.0e4), np.full(rpm.size, PE), np.full(rpm.size, 0.1),
                   [f"k{i}" for i in range(rpm.size)])


def test_choose_rule_ranks_tau_and_keeps_it_only_when_it_lowers_the_loss():
    """A validation point below the fitted MAP: with a right truth there the pointwise floor brings it in
    range and wins; with a truth 5 % RGF off it costs more than the flag, and none (first) is kept."""
    base = random_model("flow", seed=5, n=(5, 5, 5))
    fit = _cluster()
    rule = DomainRule(DomainSpace.CAM, support_quantile=1.0, floor_neighbours=4)
    axes = (base.rpm.tolist(), base.intake_phase_deg.tolist(), base.exhaust_phase_deg.tolist())
    lim = domain_limit(rule, None, fit, axes, base.p_int_range_pa)
    x = (1500.0, 10.0, 10.0, 4.0e4, PE)
    r, _ = base.evaluate(*x)
    tau = float(min(0.95, r + 0.01))
    assert not with_limit(base, lim).evaluate(*x)[1] and with_limit(base, with_point_floor(lim, tau)).evaluate(*x)[1]
    for err, lifted in ((0.0, True), (0.05, False)):
        val = FitData(*[np.array([v]) for v in x], np.array([r - err]), ["v0"])
        m, comp = choose_rule(base, None, fit, val, candidates=[rule], floor_rgf_points=(None, tau))
        assert len(comp["results"]) == 2 and ("floor_rgf_point" in comp["chosen"]) is lifted
        assert (m.floor_rgf_point == tau) is lifted and m.evaluate(*x)[1] is lifted
        if lifted:
            assert m.evaluate(*x) == (r, True)  # the model's own value at the unraised P_int
        if lifted:
            assert m.provenance["domain"]["rule"]["floor_rgf_point"] == tau
    assert "floor_rgf_point" not in rule.to_dict() and rule.label() == "cam/q 1/k 4"
    assert with_point_floor(lim, 0.25).rule.label() == "cam/q 1/k 4/floor_rgf_point 0.25"
    with pytest.raises(ValueError):
        with_point_floor(lim, 1.2)


def test_correction_keeps_tau():
    from residual_estimator_ros.rtmodel.correction import CorrectionSpec, fit_correction

    m = _floored(0.25)
    rng = np.random.default_rng(0)
    n = 60
    x = [rng.uniform(lo, hi, n) for lo, hi in ((1000, 3000), (0, 40), (0, 40), (6e4, 9e4), (1.0e5, 1.1e5))]
    data = FitData(*x, m.tables_only().evaluate_many(*x)[0] + 0.001, [f"c{i}" for i in range(n)])
    out = fit_correction(m, data, CorrectionSpec(2, 2, 2, smooth=1.0, coefficients=(0,)))
    assert out.floor_rgf_point == 0.25


def test_cli_parses_the_option():
    from residual_estimator_ros.rtmodel.cli import _floor_rgf_points
    from residual_estimator_ros.rtmodel.domain import FLOOR_RGF_POINT_CANDIDATES

    assert _floor_rgf_points("none") == (None,) and _floor_rgf_points("auto") == FLOOR_RGF_POINT_CANDIDATES
    assert FLOOR_RGF_POINT_CANDIDATES[0] is None and _floor_rgf_points("0.25") == (0.25,)
    for bad in ("x", "0", "1.5"):
        with pytest.raises(SystemExit):
            _floor_rgf_points(bad)
