"""The shipped demo calibration: loadable, made by a real simulation sweep, with its provenance."""

import json

import numpy as np
import pytest

from residual_estimator_ros.paths import config_dir, repo_root
from residual_estimator_ros.rtmodel.forms import FORMS
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.model import RtModel

CAL = config_dir() / "calibration" / "gm42_l6_demo.json"


@pytest.fixture(scope="module")
def demo() -> RtModel:
    return RtModel.load("gm42_l6_demo")  # checks the id against the tables


def test_made_from_a_simulation_sweep_on_the_stated_grid(demo):
    prov = demo.provenance
    assert demo.engine == "gm42_l6" and demo.form in FORMS
    kind = prov["data_source"]["kind"]
    assert kind.startswith(("testcell", "physics.single_cylinder")), kind
    for f in prov["data_files"]:
        assert f["code"]["commit"] and f["code"]["sim_code_dirty"] is False
    grid = MapGrid.load(config_dir() / "calibration" / "grids" / "gm42_l6_demo.yaml")
    assert prov["grid"]["rpm"] == grid.rpm and demo.rpm.tolist() == grid.rpm
    assert demo.rpm[0] <= 1000 and demo.rpm[-1] >= 3000
    assert demo.intake_phase_deg.tolist() == grid.intake_phase_deg
    assert len(prov["form_comparison"]["results"]) >= 2
    assert prov["fit"]["n_points_used"] > 0.5 * len(grid)


def test_accuracy_on_heldout_points_is_recorded(demo):
    """The stored figures add up and are the ones the README quotes (a re-calibration that does
    not update the docs fails here; the numbers themselves are re-computed in test_shipped_heldout)."""
    acc = demo.provenance["accuracy"]
    ir = acc["in_range"]
    assert acc["calibration_id"] == demo.calibration_id
    assert acc["n_heldout"] == acc["all"]["n"] == ir["n"] + acc["n_out_of_range"]
    assert (acc["std"], acc["max_abs"], acc["frac_within_2pct"]) == (ir["std"], ir["max_abs"], ir["frac_within_2pct"])
    within = ir["frac_within_2pct"] * ir["n"]
    assert abs(within - round(within)) < 1e-9  # a count of points over n, not a free number
    readme = (repo_root() / "README.md").read_text()
    assert f"std is {100 * ir['std']:.2f} % RGF" in readme
    assert f"{round(100 * ir['frac_within_2pct'])} % within +/-2 %" in readme


def test_demo_values_are_plausible_and_monotone_in_map(demo):
    # Near docs/method.md §3 case 8 timing (IVO 308 -> 52 deg advance, EVC 443 -> 61 deg retard) but in range.
    rgf = [demo.evaluate(1400.0, 50.0, 40.0, p, 1.02e5) for p in (0.8e5, 0.9e5, 0.99e5)]
    assert all(ok for _r, ok in rgf)
    vals = [r for r, _ok in rgf]
    assert all(0.02 < v < 0.6 for v in vals)
    assert vals[0] > vals[1] > vals[2]  # lower MAP, more residual (docs/method.md section 3 trend)
    # More overlap, more residual at fixed MAP.
    assert demo.evaluate(2000.0, 40.0, 40.0, 0.9e5, 1.02e5)[0] > demo.evaluate(2000.0, 0.0, 0.0, 0.9e5, 1.02e5)[0]
    r, ok = demo.evaluate(6000.0, 30.0, 30.0, 0.9e5, 1.02e5)
    assert not ok and np.isfinite(r)


def test_file_is_plain_json_with_units():
    d = json.loads(CAL.read_text())
    assert d["units"]["pressure"] == "Pa" and d["format"] == "rgf-rtmodel-calibration"


def test_readme_eval_example_is_an_in_range_point(capsys):
    """The README's `rgf rtmodel eval` example runs in range (no input clamped)."""
    import re
    import shlex

    from residual_estimator_ros.cli import main

    line = next(ln for ln in (repo_root() / "README.md").read_text().splitlines() if "rtmodel eval --" in ln)
    argv = shlex.split(re.sub(r"^\$R\s+", "", line.split("#")[0].strip()))
    capsys.readouterr()
    assert main(argv + ["--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["in_range"] and ev["clamped"] == [] and 0 < ev["rgf"] < 1
