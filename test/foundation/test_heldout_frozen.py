"""The held-out validation set stays frozen: its content matches the manifest's hash, and it
has at least 20 GM points off the paper's case grid (docs/method.md §3) (issue 13)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import yaml

from residual_estimator_ros.testcell.cases import load_cases

CFG = Path(__file__).resolve().parents[2] / "config"


def test_heldout_points_unchanged_since_frozen():
    man = yaml.safe_load((CFG / "heldout" / "manifest.yaml").read_text())
    gm = next(s for s in man["sets"] if s["engine"] == "gm42_l6")
    digest = hashlib.sha256((CFG.parent / gm["cases_file"]).read_bytes()).hexdigest()[:16]
    assert digest == man["sha256_16"], "config/heldout/gm42_l6.yaml changed after it was frozen"


def test_heldout_points_are_off_the_table_grid():
    held = load_cases("gm42_l6", CFG / "heldout" / "gm42_l6.yaml")
    table = load_cases("gm42_l6")
    grid = {(op.rpm, round(op.map_pa)) for op in table.values()}
    assert len(held) >= 20
    assert all((op.rpm, round(op.map_pa)) not in grid for op in held.values())
