"""The NVO cases' own low-lift intake lobe (issue 13 item 1, docs/findings/testcell_breathing.md).

The four NVO cases of the paper's table run on the engine file's `nvo` lobe (190 deg, 5 mm): the
case file must select it, the phaser must reach the table's IVO with it, and at case 25 (the case
the lobe was chosen for: 1.26 of the paper's NMEP on the EIVC lobe) the test cell must make the
paper's NMEP within +/-10 % at the paper's MAP (measured 1.06 with the independent truth).
"""

from __future__ import annotations

import numpy as np
import pytest

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import TESTCELL_DIR, MultiCylinderEngine

NVO_CASES = ("23", "24", "25", "26")


def test_nvo_cases_run_on_the_low_lift_lobe_within_the_phaser_authority():
    eng = load_engine("gm42_l6")
    cases = load_cases("gm42_l6")
    nvo, eivc = eng.intake.cam("nvo"), eng.intake.cam("eivc")
    assert nvo.max_lift_m < eivc.max_lift_m and nvo.duration_deg < eivc.duration_deg
    assert sorted(k for k, op in cases.items() if op.mode == "NVO") == sorted(NVO_CASES)
    for k in NVO_CASES:
        op = cases[k]
        assert op.intake_cam == "nvo", k
        adv, _ = op.phases(eng)
        assert eng.intake.phase_min_deg <= adv <= eng.intake.phase_max_deg, (k, adv)
        # the phased lobe opens (zero cam lift) at the table's IVO
        assert nvo.open_deg(-adv) % 720.0 == pytest.approx(op.ivo_deg % 720.0, abs=1e-6), k


def test_case_25_makes_the_papers_nmep_within_10_percent():
    import yaml

    cell = yaml.safe_load((TESTCELL_DIR / "gm42_l6.yaml").read_text())
    op = load_cases("gm42_l6")["25"]
    r = MultiCylinderEngine(load_engine("gm42_l6"), cell, truth="independent").run_to_convergence(
        op, nmep_control="afr")
    assert r.converged, r.message
    ratio = float(np.mean(r.last.nmep_pa)) / op.nmep_pa
    assert abs(ratio - 1.0) <= 0.10, f"case 25 NMEP {ratio:.3f} of the paper's"
