"""Calibration from a recorded session, end to end: a simulated DOE session (test cell, window,
estimator, recorder) -> bag -> `rgf rtmodel fit --from-bags` -> the calibration evaluated
against the test cell's own truth at operating points the DOE did not visit.

The truth is the test cell (testcell/: 1-D wave action), the fit target the estimator's
burned-gas RGF (estimate/: single-cylinder simulation fitted to the recorded signals), so
the figure is the whole chain's error: estimator error + the real-time form + interpolation
on a 2 x 2 phaser table. Test-cell runs are cached (out/cache/testcell, and the truth points
in out/cache/doe_truth_<test-cell fingerprint>.jsonl), so only a first run pays the seconds per point."""

import math

import numpy as np
import pytest

from residual_estimator_ros.cli import main
from residual_estimator_ros.paths import config_dir, repo_root
from residual_estimator_ros.rtmodel.doe import DoePlan
from residual_estimator_ros.rtmodel.grid import MapPoint
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.sessions import SPLITS
from residual_estimator_ros.rtmodel.sources import TestCellSource
from residual_estimator_ros.rtmodel.sweep import read_records, run_sweep

pytestmark = [pytest.mark.ros, pytest.mark.slow]

PLAN = config_dir() / "doe" / "gm42_l6_small.yaml"
GRID = config_dir() / "doe" / "gm42_l6_small_grid.yaml"
# inside the DOE's box, none of them visited: phases between the table nodes, MAP between the levels
UNVISITED = [MapPoint(1400.0, 40.0, 50.0, 0.75e5, 1.05e5), MapPoint(1400.0, 35.0, 55.0, 0.8e5, 1.05e5),
             MapPoint(1400.0, 45.0, 45.0, 0.7e5, 1.05e5)]


@pytest.fixture(scope="module")
def doe_calibration(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("doe")
    # half real time: the estimator (busy windows are skipped) keeps up on a loaded machine
    assert main(["doe", "--plan", str(PLAN), "--out", str(tmp), "--bag-name", "doe", "--speedup", "0.5"]) == 0
    cal = tmp / "doe_cal.json"
    # --max-rgf 0.5: the DOE's corner intake 50 / exhaust 60 deg at MAP 0.6 bar is near
    # non-viable (the core: RGF 0.87-0.96, 0.1-0.3 g/s of air); since the intake runner of
    # 2026-12-17 its windows converge (estimate 0.84), and on a 2 x 2 table with 3 coefficients
    # that one corner pulled the unvisited points to -18..+23 % RGF (RMS 20.5 %; 0.44 % without
    # it, measured on the same bag)
    assert main(["rtmodel", "fit", "--from-bags", str(tmp / "doe"), "--grid", str(GRID), "--form", "auto",
                 "--validation-fraction", "0.15", "--test-fraction", "0.15", "--max-rgf", "0.5",
                 "--out", str(cal), "--json"]) == 0
    return tmp / "doe", RtModel.load(cal)


def test_provenance_records_bags_windows_and_a_disjoint_split(doe_calibration):
    bag, model = doe_calibration
    prov = model.provenance
    assert prov["bags"][0]["path"] == str(bag) and all(len(f["sha256"]) == 64 for f in prov["bags"][0]["files"])
    ws = prov["windows"]
    used = [w for w in ws if w["used"]]
    assert used and all(w["split"] in SPLITS for w in used)
    assert all(w["reason"] for w in ws if not w["used"])  # every unused window says why
    pts = prov["split"]["points"]
    assert not (set(pts["fit"]) & set(pts["validation"]) or set(pts["fit"]) & set(pts["test"])
                or set(pts["validation"]) & set(pts["test"]))
    for w in used:  # whole operating points go to one split
        assert w["point"] in pts[w["split"]]
    assert prov["fit"]["n_points_offered"] == prov["split"]["windows"]["fit"] > 0
    # --max-rgf (the fixture) leaves out the fit windows of the near non-viable corner
    assert 0 < prov["fit"]["n_points_used"] <= prov["fit"]["n_points_offered"]
    plan = DoePlan.load(PLAN)
    visited = {(p.intake_phase_deg, p.exhaust_phase_deg) for p in plan.points}
    assert {(w["intake_phase_deg"], w["exhaust_phase_deg"]) for w in used} <= visited


def test_fit_from_the_session_against_truth_at_unvisited_points(doe_calibration, capsys):
    _bag, model = doe_calibration
    visited = DoePlan.load(PLAN).visited()
    assert not {p.key() for p in UNVISITED} & visited
    from residual_estimator_ros.nodes.testcell_worker import code_fingerprint

    # cached per test-cell model (fingerprint of its sources and config files): never a stale truth
    truth_file = repo_root() / "out" / "cache" / f"doe_truth_{code_fingerprint()[:16]}.jsonl"
    run_sweep(UNVISITED, TestCellSource(engine="gm42_l6", template_case="8"), truth_file, backend="serial",
              progress=False, label="doe truth")
    _h, recs = read_records(truth_file)
    by_key = {r["key"]: r for r in recs}
    rows = [by_key[p.key()] for p in UNVISITED]
    assert all(r["ok"] for r in rows), [r.get("error") for r in rows]
    err, in_range = [], []
    for p, r in zip(UNVISITED, rows):
        rgf, ok = model.evaluate(p.rpm, p.intake_phase_deg, p.exhaust_phase_deg, r["p_int_pa"], r["p_exh_pa"])
        err.append(rgf - r["rgf"])
        in_range.append(ok)
    err = np.array(err)
    rms, bias, worst = float(np.sqrt(np.mean(err**2))), float(err.mean()), float(np.abs(err).max())
    with capsys.disabled():
        print(f"\nDOE fit vs test-cell truth at {len(err)} unvisited points: RMS {100 * rms:.2f} % RGF, "
              f"bias {100 * bias:+.2f}, worst {100 * worst:.2f}, in range {sum(in_range)}/{len(err)}; "
              f"errors {[round(100 * e, 2) for e in err]}")
    assert all(math.isfinite(e) for e in err) and all(in_range)
    # A sanity bound, not the accuracy goal: on 2026-12-17 (load 20) the session gave 7-14 usable
    # windows, too few for a 2 x 2 x 3-coefficient table: RMS 2.9 % RGF (bias -0.15, worst 4.1) at
    # half real time, 7.2 % (bias +7.2, worst 7.9) when streamed at real time (docs/rtmodel.md).
    # A broken chain (wrong window attribution, wrong pressures, a mixed-up target) gives tens of %.
    assert rms < 0.12 and worst < 0.15
