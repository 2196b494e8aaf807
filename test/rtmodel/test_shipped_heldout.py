"""The shipped calibrations reproduce their stored held-out accuracy from the shipped held-out points.

Guards the calibration files and the evaluation code together: a change to either that moves the
model's answers shows up here. gm42_l6_demo (current test cell): its two test sets
(config/calibration/maps/gm42_l6_tc_test.jsonl and gm42_l6_tc_test_b.jsonl, never used for a choice);
gm42_l6_demo_oldcell (the previous calibration, mapped on the older test cell): its own held-out files
(config/calibration/heldout/), see docs/rtmodel.md.
"""

import json
import subprocess
import sys

import pytest

from residual_estimator_ros.paths import config_dir

CASES = {
    "gm42_l6_demo": [config_dir() / "calibration" / "maps" / f for f in ("gm42_l6_tc_test.jsonl",
                                                                      "gm42_l6_tc_test_b.jsonl")],
    "gm42_l6_demo_oldcell": sorted((config_dir() / "calibration" / "heldout").glob("*.jsonl")),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_report_on_shipped_heldout_matches_provenance(name):
    cal = config_dir() / "calibration" / f"{name}.json"
    ho = CASES[name]
    assert ho, f"no held-out files for {name}"
    if "accuracy" not in json.loads(cal.read_text())["provenance"]:
        # fitted without the test files (NO_TEST=1): nothing stored to compare, and the test files stay unread
        pytest.skip(f"{name}: no stored test report yet (`rgf rtmodel report --heldout ... --store`)")
    out = subprocess.run([sys.executable, "-m", "residual_estimator_ros.cli", "rtmodel", "report",
                          "--calibration", str(cal), "--heldout", *map(str, ho), "--json"],
                         capture_output=True, text=True, check=True).stdout
    rep = json.loads(out)
    got = rep["in_range"]
    acc = json.loads(cal.read_text())["provenance"]["accuracy"]
    stored = acc["in_range"]
    # enough points for the figures to mean something: >= 15 counted, >= 10 of them in range (the
    # demo calibration's domain and output limits flag 9 of its 21 first test points, 33 of the 105)
    assert got["n"] == stored["n"] and rep["all"]["n"] >= 15 and got["n"] >= 10
    assert rep["n_out_of_range"] == acc["n_out_of_range"]
    for key in ("mean", "std", "rms", "max_abs", "frac_within_2pct"):
        assert abs(got[key] - stored[key]) < 1e-9, key
