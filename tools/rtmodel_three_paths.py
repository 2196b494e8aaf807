#!/usr/bin/env python3
"""The real-time model's three evaluators on one calibration: the Python scalar path, the numba kernels and the
exported C (compiled with gcc), at random inputs in and around the calibrated box (issue 11 session 11).

    python tools/rtmodel_three_paths.py [--calibration config/calibration/gm42_l6_demo.json] [-n 20000]

Prints whether the three agree on every in-range flag, their largest value difference, the in-range count
with and without the calibration's pointwise MAP floor, and whether clamps() is empty exactly when in range.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.export_c import export_c
from residual_estimator_ros.rtmodel.model import RtModel


def c_evaluator(m: RtModel, out_dir: Path):
    """The exported C of ``m`` compiled into a shared library; returns f(x) -> (rgf, in_range)."""
    _h, c = export_c(m, out_dir, prefix="rt_three")
    so = out_dir / "librt_three.so"
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", str(c), "-o", str(so),
                    "-lm"], check=True)
    f = ctypes.CDLL(str(so)).rt_three_eval
    f.argtypes = [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    f.restype = ctypes.c_int

    def ev(x):
        o = ctypes.c_double()
        ret = f(*map(float, x), ctypes.byref(o))
        return o.value, ret == 1
    return ev


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", default=str(config_dir() / "calibration" / "gm42_l6_demo.json"))
    ap.add_argument("-n", type=int, default=20000)
    a = ap.parse_args()
    m = RtModel.load(a.calibration)
    m0 = dataclasses.replace(m, calibration_id="", floor_rgf_point=None)
    rng = np.random.default_rng(0)
    lo, hi = np.array([900, -5, -5, 2.8e4, 0.99e5]), np.array([3100, 95, 105, 1.0e5, 1.11e5])
    X = lo + (hi - lo) * rng.uniform(0, 1, (a.n, 5))
    py = np.array([m.evaluate(*x) for x in X])
    py0 = np.array([m0.evaluate(*x) for x in X])
    nb_r, nb_ok = m.evaluate_many(*X.T)
    with tempfile.TemporaryDirectory() as d:
        ev = c_evaluator(m, Path(d))
        cc = np.array([ev(x) for x in X])
    lifted = (py[:, 1] == 1) & (py0[:, 1] == 0)
    tau = m.floor_rgf_point
    bad = sum(bool(ok) != (not m.clamps(*x)[0]) for x, (_r, ok) in zip(X, py))
    print(f"{m.calibration_id}, floor_rgf_point {tau}: {a.n} random inputs "
          f"(rpm {lo[0]:g}-{hi[0]:g}, intake {lo[1]:g}-{hi[1]:g}, exhaust {lo[2]:g}-{hi[2]:g} deg, "
          f"P_int {lo[3] / 1e3:g}-{hi[3] / 1e3:g}, P_exh {lo[4] / 1e3:g}-{hi[4] / 1e3:g} kPa)")
    agree_nb, agree_c = bool((py[:, 1] == nb_ok).all()), bool((py[:, 1] == cc[:, 1]).all())
    d_nb, d_c = np.abs(py[:, 0] - nb_r).max(), np.abs(py[:, 0] - cc[:, 0]).max()
    print(f"flags agree: Python/numba {agree_nb}, Python/C {agree_c}; largest value difference numba {d_nb:.3g}, "
          f"C {d_c:.3g}")
    print(f"in range: {int(py[:, 1].sum())} (without the pointwise floor {int(py0[:, 1].sum())}); lifted points "
          f"with model RGF <= tau: {bool(tau is None or (py[lifted, 0] <= tau).all())}; clamps() contract "
          f"violations: {bad}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
