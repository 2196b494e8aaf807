"""A regular (not editable) install works: wheel -> fresh venv -> rgf info --selftest, rgf simulate.

The wheel is built from a copy of only what setup.py packages (no checkout around it), so
config/ must come from the wheel's data files. The fresh venv reuses the project venv's
site-packages for the heavy dependencies (ROS wheels, numba, the message package) through a
.pth line, so the test runs offline; the package itself and its config come only from the
wheel. Run from a directory outside the checkout."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from residual_estimator_ros.paths import repo_root

pytestmark = pytest.mark.slow


def _run(cmd, cwd, env, timeout=1200):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stdout, r.stderr


def test_wheel_installs_into_a_fresh_venv_and_runs(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    root = repo_root()
    for f in ("setup.py", "package.xml"):
        shutil.copy(root / f, src / f)
    for d in ("resource", "config", "residual_estimator_ros"):
        shutil.copytree(root / d, src / d, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RGF_CONFIG_DIR", "RGF_WORK_DIR",
                                                             "VIRTUAL_ENV")}
    rc, out, err = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                         "-w", str(tmp_path / "dist"), str(src)], tmp_path, env)
    assert rc == 0, err
    wheel = next((tmp_path / "dist").glob("residual_estimator_ros-*.whl"))
    venv = tmp_path / "venv"
    rc, out, err = _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    assert rc == 0, err
    site = Path(subprocess.check_output([str(venv / "bin" / "python"), "-c",
                                         "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                        text=True).strip())
    (site / "_rgf_reuse_project_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    rc, out, err = _run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                         str(wheel)], tmp_path, env)
    assert rc == 0, err
    py = str(venv / "bin" / "python")
    rc, out, err = _run([py, "-c", "import residual_estimator_ros, residual_estimator_ros.paths as p; "
                                   "print(residual_estimator_ros.__file__); print(p.config_dir()); "
                                   "print(p.in_checkout())"],
                        tmp_path, env)
    assert rc == 0, err
    pkg_file, cfg, in_checkout = out.split()
    assert pkg_file.startswith(str(site)) and in_checkout == "False"
    assert Path(cfg) == venv / "share" / "residual_estimator_ros" / "config"
    assert (Path(cfg) / "engines" / "gm42_l6.yaml").is_file() and (Path(cfg) / "exchange" / "kibox_like.yaml").is_file()
    rc, out, err = _run([str(venv / "bin" / "rgf"), "info", "--selftest"], tmp_path, env, timeout=300)
    assert rc == 0 and "selftest ok" in out, out + err
    rc, out, err = _run([str(venv / "bin" / "rgf"), "simulate", "--engine", "gm42_l6", "--case", "8",
                         "--max-cycles", "3", "--json", "--quiet"], tmp_path, env)
    assert rc in (0, 1), err            # 1 = not converged within the 3 cycles asked for
    res = json.loads(out.strip().splitlines()[-1])
    assert res["case"] == "8" and 0.0 < res["rgf_true"] < 1.0, res
