"""The demo's summary: real-time minus truth next to estimate minus truth, per phaser point and overall."""

import math

from residual_estimator_ros.nodes.demo import truth_table


def row(step, intake, rt, est, truth, converged=True):
    return {"step": step, "intake": intake, "rt": rt, "rgf": est, "rgf_burned": est, "truth": truth,
            "converged": converged}


def test_truth_table_per_step_and_overall():
    rows = [row(0, 52.0, 0.21, 0.301, 0.30), row(0, 52.0, 0.22, 0.299, 0.30),
            row(1, 42.0, 0.20, 0.225, 0.22), row(1, 42.0, 0.5, 0.9, 0.22, converged=False),  # not counted
            row(2, 32.0, math.nan, 0.18, 0.175)]                                             # no real-time value
    lines = truth_table(rows)
    assert "real-time - truth" in lines[1] and "estimate - truth" in lines[1]
    body = {ln.split()[0]: ln.split() for ln in lines[2:]}
    assert set(body) == {"0", "1", "all"}
    step0 = body["0"]
    assert step0[2] == "2" and float(step0[3]) == 30.0
    assert float(step0[4]) == -8.5 and float(step0[5]) == 9.0    # real-time - truth: mean, max abs (% RGF)
    assert float(step0[6]) == 0.0 and float(step0[7]) == 0.1     # estimate - truth
    overall = body["all"]
    assert overall[2] == "3" and float(overall[4]) == -6.33 and float(overall[5]) == 9.0
    assert truth_table([row(0, 52.0, 0.2, 0.3, math.nan)]) == []
