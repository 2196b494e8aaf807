"""A cached test-cell result must not outlive the model that produced it."""

from __future__ import annotations

import shutil

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.testcell.fingerprint import model_fingerprint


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
