"""The output limit ``rgf_max``: one definition of "in range" (a model RGF above the limit is flagged
and published unclamped) in the Python path, the numba kernels and the exported C; clamps() names it;
the content hash covers it only when set."""

import ctypes
import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.export_c import export_c
from residual_estimator_ros.rtmodel.model import ABOVE_RGF_MAX, RGF_LIMITED, RtModel
from helpers.rt_helpers import random_model

CC = shutil.which("gcc") or shutil.which("cc")
LIMIT = 0.4


def _node_model(rgf_max):
    """A linear-link (flow) model whose RGF at each grid node is exactly A0 there (A1 = A2 = 0), the
    nodes' A0 spanning 0.2 .. 0.6: exactly below, at and above the limit 0.4 at known nodes."""
    rpm, ip, ep = np.array([1000.0, 3000.0]), np.array([0.0, 40.0]), np.array([0.0, 20.0, 40.0])
    coef = np.zeros((2, 2, 3, 3))
    coef[..., 0] = np.array([0.2, LIMIT, 0.6])[None, None, :] + np.zeros((2, 2, 1))
    return RtModel(form="flow", rpm=rpm, intake_phase_deg=ip, exhaust_phase_deg=ep, coef=coef,
                   p_int_range_pa=(3.0e4, 9.5e4), p_exh_range_pa=(1.0e5, 1.1e5), engine="test", rgf_max=rgf_max)


# exhaust-phase nodes of _node_model: RGF 0.2 (below), 0.4 (exactly at), 0.6 (above the limit)
NODES = {"below": 0.0, "at": 20.0, "above": 40.0}


def _c_eval(m, tmp_path):
    _h, c = export_c(m, tmp_path, prefix="rt_lim")
    so = tmp_path / "librt_lim.so"
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", str(c), "-o",
                    str(so), "-lm"], check=True, capture_output=True)
    f = ctypes.CDLL(str(so)).rt_lim_eval
    f.argtypes = [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    f.restype = ctypes.c_int

    def ev(*x):
        out = ctypes.c_double()
        ret = f(*map(float, x), ctypes.byref(out))
        return out.value, ret == 1
    return ev


def _three_paths(m, tmp_path, X):
    """(rgf, in_range) arrays of the Python scalar path, the numba kernel and the C export at X."""
    py = [m.evaluate(*x) for x in X]
    nb_r, nb_ok = m.evaluate_many(*np.array(X).T)
    c = _c_eval(m, tmp_path)
    cc = [c(*x) for x in X]
    return (np.array([r for r, _ in py]), np.array([o for _, o in py]), nb_r, nb_ok,
            np.array([r for r, _ in cc]), np.array([o for _, o in cc]))


@pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
def test_python_numba_and_c_agree_below_at_and_above_the_limit(tmp_path):
    m = _node_model(LIMIT)
    X = [(2000.0, 20.0, ep, 6.0e4, 1.05e5) for ep in NODES.values()]
    py_r, py_ok, nb_r, nb_ok, c_r, c_ok = _three_paths(m, tmp_path, X)
    # the inputs are inside the calibration: only the output limit flags, and exactly above it
    assert py_r.tolist() == [0.2, LIMIT, 0.6]
    for ok in (py_ok, nb_ok, c_ok):
        assert ok.tolist() == [True, True, False]
    # the value above the limit is the model's own, in every path (not held at the limit)
    assert nb_r.tolist() == py_r.tolist() == c_r.tolist()
    # without the limit the same point is in range: the limit is what flags it
    assert _node_model(None).evaluate(*X[2]) == (0.6, True)
    # random points in and around the box: the three paths flag the same points, some of them
    # only through the output limit
    rng = np.random.default_rng(3)
    lo = np.array([900.0, -5.0, -5.0, 2.5e4, 0.98e5])
    hi = np.array([3100.0, 45.0, 45.0, 9.8e4, 1.12e5])
    X = [tuple(lo + (hi - lo) * rng.uniform(0, 1, 5)) for _ in range(400)]
    py_r, py_ok, nb_r, nb_ok, c_r, c_ok = _three_paths(m, tmp_path, X)
    assert (py_ok == nb_ok).all() and (py_ok == c_ok).all()
    assert np.allclose(nb_r, py_r, rtol=1e-12, atol=1e-13) and np.allclose(c_r, py_r, rtol=1e-12, atol=1e-13)
    free = _node_model(None).evaluate_many(*np.array(X).T)[1]
    limited_only = free & ~py_ok
    assert limited_only.sum() > 10 and (py_r[limited_only] > LIMIT).all()
    assert (py_r[py_ok] <= LIMIT).all()


def test_clamps_name_the_limited_output_and_keep_the_contract():
    """clamps() is empty exactly when evaluate says in range, also with the output limit; the limited
    output is the last entry, named "rgf", with the model's value and the limit."""
    m = random_model("flow", seed=4, domain=True)
    r_all = m.evaluate_many(*np.array([(2000.0, 20.0, 20.0, p, 1.05e5) for p in (5e4, 9e4)]).T)[0]
    m = RtModel(form=m.form, rpm=m.rpm, intake_phase_deg=m.intake_phase_deg, exhaust_phase_deg=m.exhaust_phase_deg,
                coef=m.coef, p_int_range_pa=m.p_int_range_pa, p_exh_range_pa=m.p_exh_range_pa,
                p_int_min_pa=m.p_int_min_pa, rgf_max=float(np.median(r_all)) if r_all[0] != r_all[1] else 0.05)
    rng = np.random.default_rng(8)
    lo = np.array([m.rpm[0], m.intake_phase_deg[0], m.exhaust_phase_deg[0], m.p_int_range_pa[0], m.p_exh_range_pa[0]])
    hi = np.array([m.rpm[-1], m.intake_phase_deg[-1], m.exhaust_phase_deg[-1], m.p_int_range_pa[1],
                   m.p_exh_range_pa[1]])
    n_limited = n_inputs_and_limited = 0
    for _ in range(400):
        x = lo + (hi - lo) * rng.uniform(-0.1, 1.1, 5)
        r, ok = m.evaluate(*x)
        clamps, used = m.clamps(*x)
        assert ok == (not clamps)
        names = [c.name for c in clamps]
        assert (RGF_LIMITED in names) == (r > m.rgf_max)
        if RGF_LIMITED in names:
            c = clamps[-1]
            assert c.name == RGF_LIMITED and c.value == r and c.clamped_to == m.rgf_max and c.reason == ABOVE_RGF_MAX
            assert "> limit" in c.describe()
            n_limited += 1
            n_inputs_and_limited += len(clamps) > 1
    assert n_limited > 20 and n_inputs_and_limited > 0


def test_hash_covers_the_limit_only_when_set_and_the_file_keeps_it(tmp_path):
    base = random_model("flow_ratio", seed=9)
    kw = dict(form=base.form, rpm=base.rpm, intake_phase_deg=base.intake_phase_deg,
              exhaust_phase_deg=base.exhaust_phase_deg, coef=base.coef, p_int_range_pa=base.p_int_range_pa,
              p_exh_range_pa=base.p_exh_range_pa, engine="test")
    none = RtModel(**kw)
    assert none.content_hash() == base.content_hash() and "rgf_max" not in none.to_dict()
    a, b = RtModel(**kw, rgf_max=0.5), RtModel(**kw, rgf_max=0.6)
    assert len({none.content_hash(), a.content_hash(), b.content_hash()}) == 3
    p = a.save(tmp_path / "cal.json")
    back = RtModel.load(p)
    assert back.rgf_max == 0.5 and back.calibration_id == a.calibration_id
    d = json.loads(p.read_text())
    d["rgf_max"] = 0.7  # an edited limit no longer matches the id
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="does not match"):
        RtModel.load(p)
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(ValueError, match="rgf_max"):
            RtModel(**kw, rgf_max=bad)
