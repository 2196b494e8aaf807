"""The shipped demo calibration reproduces its stored held-out accuracy from the shipped held-out points.

Guards the calibration file and the evaluation code together: a change to either that moves the
model's answers shows up here (the held-out points were mapped once, see docs/rtmodel.md).
"""

import json
import subprocess
import sys

from residual_estimator_ros.paths import config_dir


def test_report_on_shipped_heldout_matches_provenance():
    cal = config_dir() / "calibration" / "gm42_l6_demo.json"
    ho = sorted((config_dir() / "calibration" / "heldout").glob("*.jsonl"))
    assert len(ho) == 2
    out = subprocess.run([sys.executable, "-m", "residual_estimator_ros.cli", "rtmodel", "report",
                          "--calibration", str(cal), "--heldout", *map(str, ho), "--json"],
                         capture_output=True, text=True, check=True).stdout
    got = json.loads(out)["in_range"]
    stored = json.loads(cal.read_text())["provenance"]["accuracy"]["in_range"]
    assert got["n"] == stored["n"] and got["n"] >= 50
    for key in ("mean", "std", "max_abs", "frac_within_2pct"):
        assert abs(got[key] - stored[key]) < 1e-9, key
