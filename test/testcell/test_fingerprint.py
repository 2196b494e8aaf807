"""A cached test-cell result must not outlive the model that produced it."""

from __future__ import annotations

import shutil
from pathlib import Path

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.testcell.fingerprint import model_fingerprint, model_sources


def test_fingerprint_follows_engine_testcell_and_case_files(tmp_path, monkeypatch):
    cfg = tmp_path / "config"
    for sub in ("engines", "testcell", "cases"):
        shutil.copytree(config_dir() / sub, cfg / sub)
    monkeypatch.setenv("RGF_CONFIG_DIR", str(cfg))
    base = model_fingerprint()
    assert base == model_fingerprint()                    # deterministic
    for rel in ("engines/gm42_l6.yaml", "testcell/gm42_l6.yaml", "cases/gm42_l6.yaml"):
        f = cfg / rel
        text = f.read_text()
        f.write_text(text.replace("ramp_deg: 36.0", "ramp_deg: 35.0") + "\n# edited\n")
        assert model_fingerprint() != base, rel
        f.write_text(text)
        assert model_fingerprint() == base, rel


def test_fingerprint_covers_every_module_the_test_cell_loads():
    """The source list (found by reading imports) holds every package module that importing the
    test cell and running its CLI module loads (found by Python itself), and not the core's
    crank-angle kernel, whose edits must leave the truth records valid."""
    import json
    import subprocess
    import sys

    code = ("import json, sys\n"
            "import residual_estimator_ros.testcell.engine, residual_estimator_ros.testcell.cli\n"
            "print(json.dumps(sorted(m.__file__ for n, m in sys.modules.items()\n"
            "      if n.startswith('residual_estimator_ros') and getattr(m, '__file__', None))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    loaded = {str(Path(f).resolve()) for f in json.loads(out.stdout.strip().splitlines()[-1])}
    sources = {str(p) for p in model_sources()}
    assert loaded <= sources, sorted(loaded - sources)
    names = {Path(p).name for p in sources}
    assert {"gas.py", "valves.py", "heat_transfer.py", "kernel.py", "pipe1d.py"} <= names
    assert "cylinder_kernel.py" not in names and "single_cylinder.py" not in names
