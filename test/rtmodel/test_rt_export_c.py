"""C export: compiled with the machine's C compiler and checked against the Python evaluation."""

import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.export_c import export_c
from helpers.rt_helpers import random_model

CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")


@pytest.mark.parametrize("form,n", [("fox", (3, 3, 4)), ("fox_ratio", (2, 5, 3)), ("flow_ratio", (4, 3, 3)),
                                    ("flow_ratio", (1, 1, 2)), ("flow", (2, 2, 2)),
                                    ("flow_log", (2, 3, 2))])
def test_compiled_c_matches_python(tmp_path, form, n):
    m = random_model(form, seed=7, n=n, domain=True)
    h, c = export_c(m, tmp_path, prefix="rt_test")
    so = tmp_path / "librt.so"
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", str(c), "-o",
                    str(so), "-lm"], check=True, capture_output=True)
    lib = ctypes.CDLL(str(so))
    f = lib.rt_test_eval
    f.argtypes = [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    f.restype = ctypes.c_int
    rng = np.random.default_rng(1)
    N = 3000

    def u(lo, hi):
        w = (hi - lo) or 0.1 * abs(lo)
        return rng.uniform(lo - 0.2 * w, hi + 0.2 * w, N)

    X = (u(m.rpm[0], m.rpm[-1]), u(m.intake_phase_deg[0], m.intake_phase_deg[-1]),
         u(m.exhaust_phase_deg[0], m.exhaust_phase_deg[-1]), u(*m.p_int_range_pa), u(*m.p_exh_range_pa))
    # Exact grid nodes and range edges too (bracketing at the boundaries).
    X = tuple(np.concatenate([a, [g[0], g[-1]]]) for a, g in
              zip(X, (m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, m.p_int_range_pa, m.p_exh_range_pa)))
    out = ctypes.c_double()
    n_clamped = 0
    for k in range(X[0].size):
        x = [float(a[k]) for a in X]
        ret = f(*x, ctypes.byref(out))
        r, ok = m.evaluate(*x)
        assert out.value == pytest.approx(r, abs=1e-13, rel=1e-12)
        assert ret == (1 if ok else 0)
        n_clamped += not ok
    assert 0 < n_clamped < X[0].size
    assert f(math.nan, 10.0, 10.0, 5e4, 1e5, ctypes.byref(out)) == -1 and math.isnan(out.value)
    assert m.calibration_id in h.read_text()
