"""Regression guard of the headline result: the estimator on test-cell records (issue 13).

The estimator runs on perfect-sensor records of the simulated GM test cell at a few paper cases (docs/method.md §3),
with both truths (the test cell's own cylinder sub-models and the estimator's shared ones),
and the error estimate - truth must not grow by more than 0.3 % RGF over the value recorded
here (measured with this code; update the table with the measurement when a change improves
it, never to hide a regression). The records are stored in test/data/regression/ (written by
`rgf intrinsic --record-dir`, 3 cycles each), so the test costs four estimates and no test-cell
run; they stay valid records of a test cell when the test cell changes (re-record them with
`python test/estimate/test_testcell_regression.py` when the truth itself should move).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.estimate.testcell_bridge import load_record, record_case, window_from_record
from residual_estimator_ros.physics.engine_config import load_engine

DATA = Path(__file__).resolve().parents[1] / "data" / "regression"
MARGIN = 0.003     # allowed growth of |error|, fraction (0.3 % RGF)

# (case, truth) -> estimate - truth (fraction) measured with this code (see docs/results/)
# (2026-12-18, branch s9-diesel: the estimator told where each truth measures the intake air, the
# shared truth at the air box, as `rgf intrinsic` does; the shared values were -0.00365 / +0.00077
# with the manifold's store; the runner column's flow out of the port capped at the critical flux
# and Woschni's C1 by the period leave all four to the digit)
# (2026-12-18, the runner wall at its plenum end 320 K and the upstream store at the manifold
# temperature; before, the intake runner with column inertia of 2026-12-17: -0.00346, -0.00240,
# +0.00230, +0.00285; with the mixed intake pipe before that: +0.00355, +0.00437, +0.00695, +0.00727)
# (2026-12-18, branch s9-nmep: the GM engine file's runner the engine's 0.491 L, 38.6 mm, 0.42 m
# instead of 0.67 L at the 47 mm port diameter: -0.00523 / -0.00242 / +0.00009 / +0.00156 before)
# (2026-12-18, branch s10-diesel: fallback_choice = pre-ivc-pressure by default; re-measured, all
# four to the digit: none of the four uses a fallback)
# (2026-12-18, session 10: records re-made on the test cell with the port fuel film (the truth
# moves), the estimator's own port-fuel film and the fallbacks after a suspect fit: before, on the
# old records, -0.00529 / -0.00184 / -0.00021 / +0.00137)
RECORDED: dict[tuple[str, str], float] = {
    ("8", "shared"): -0.00657,
    ("8", "independent"): -0.00252,
    ("16", "shared"): -0.00170,
    ("16", "independent"): -0.00010,
}


def _path(case: str, truth: str) -> Path:
    return DATA / f"gm42_l6_case{case}_{truth}.npz"


def _config(truth: str) -> EstimatorConfig:
    """The estimator as the intrinsic study runs it on that truth (told where it measures T_int)."""
    return EstimatorConfig(compute_sigma=False, intake_temperature_site=truth_intake_temperature_site(truth, None))


@pytest.mark.parametrize("case,truth", sorted(RECORDED))
def test_error_does_not_grow(case: str, truth: str):
    rec = load_record(str(_path(case, truth)))
    w, t = window_from_record(rec, cylinder=0)
    est = ResidualEstimator(load_engine("gm42_l6"), _config(truth)).estimate(w)
    assert est.converged, est.status
    err = est.rgf - t.rgf
    ref = RECORDED[(case, truth)]
    assert ref == ref, f"no recorded value for case {case} ({truth}); measured error {err:+.5f}"
    assert abs(err) <= abs(ref) + MARGIN, (
        f"case {case} ({truth} truth): error {100 * err:+.2f} % RGF, recorded {100 * ref:+.2f} %, "
        f"allowed growth {100 * MARGIN:.1f} %")


if __name__ == "__main__":     # re-record (slow: one test-cell run per record) and print the errors
    DATA.mkdir(parents=True, exist_ok=True)
    for case, truth in sorted(RECORDED):
        r = record_case("gm42_l6", case, n_cycles=3, perfect=True, truth=truth)
        r.save(str(_path(case, truth)))
        w, t = window_from_record(r, cylinder=0)
        e = ResidualEstimator(load_engine("gm42_l6"), _config(truth)).estimate(w)
        print(f"{case} {truth}: error {e.rgf - t.rgf:+.5f} ({e.status})", file=sys.stderr)
