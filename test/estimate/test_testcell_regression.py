"""Regression guard of the headline result: the estimator on test-cell records (issue 13).

The estimator runs on perfect-sensor records of the simulated test cell at a few SPEC cases,
with both truths (the test cell's own cylinder sub-models and the estimator's shared ones),
and the error estimate - truth must not grow by more than 0.3 % RGF over the value recorded
here (measured with this code; update the table with the measurement when a change improves
it, never to hide a regression). The records are cached under out/cache/regression/, keyed by
the test-cell model's fingerprint, so only a changed test cell re-simulates them.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.testcell_bridge import load_record, record_case, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.testcell.fingerprint import model_fingerprint

CACHE = Path(__file__).resolve().parents[2] / "out" / "cache" / "regression"
MARGIN = 0.003     # allowed growth of |error|, fraction (0.3 % RGF)

# (case, truth) -> estimate - truth (fraction) measured with this code (see docs/results/)
RECORDED: dict[tuple[str, str], float] = {
    ("8", "shared"): float("nan"),
    ("8", "independent"): float("nan"),
    ("16", "shared"): float("nan"),
    ("16", "independent"): float("nan"),
}


def _record(case: str, truth: str):
    path = CACHE / f"gm42_l6_case{case}_{truth}_{model_fingerprint()}.npz"
    if path.is_file():
        return load_record(str(path))
    rec = record_case("gm42_l6", case, n_cycles=3, perfect=True, truth=truth)
    os.makedirs(CACHE, exist_ok=True)
    rec.save(str(path))
    return rec


@pytest.mark.slow
@pytest.mark.parametrize("case,truth", sorted(RECORDED))
def test_error_does_not_grow(case: str, truth: str):
    rec = _record(case, truth)
    w, t = window_from_record(rec, cylinder=0)
    est = ResidualEstimator(load_engine("gm42_l6"), EstimatorConfig(compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    err = est.rgf - t.rgf
    ref = RECORDED[(case, truth)]
    assert ref == ref, f"no recorded value for case {case} ({truth}); measured error {err:+.5f}"
    assert abs(err) <= abs(ref) + MARGIN, (
        f"case {case} ({truth} truth): error {100 * err:+.2f} % RGF, recorded {100 * ref:+.2f} %, "
        f"allowed growth {100 * MARGIN:.1f} %")
