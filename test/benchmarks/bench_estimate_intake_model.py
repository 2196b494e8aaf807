"""Benchmark: seconds per estimate with the intake runner (default) and the mixed intake pipe.

The estimator (EstimatorConfig defaults, 1-sigma included) on the test-cell records of the
regression guard (test/data/regression/: GM cases 8 and 16, both truths), the two intake
models interleaved in one process (same load), after one warm-up estimate each (numba
compile). Prints per record the time, simulations and error, and the mean and ratio.
Run: .venv/bin/python test/benchmarks/bench_estimate_intake_model.py
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record
from residual_estimator_ros.physics import single_cylinder as S
from residual_estimator_ros.physics.engine_config import load_engine

DATA = Path(__file__).resolve().parents[1] / "data" / "regression"
MODELS = {"runner": (6, True), "mixed pipe": (0, False)}   # (int_runner_cells, inertia) defaults


def main() -> int:
    eng = load_engine("gm42_l6")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", file=sys.stderr)
    times: dict[str, list[float]] = {k: [] for k in MODELS}
    default = (S.INT_RUNNER_CELLS, S.INT_RUNNER_INERTIA)
    try:
        for path in sorted(DATA.glob("gm42_l6_case*.npz")):
            w, truth = window_from_record(load_record(str(path)), cylinder=0)
            for rep in range(2):          # the first round compiles / warms up
                for name, (cells, inertia) in MODELS.items():
                    S.INT_RUNNER_CELLS, S.INT_RUNNER_INERTIA = cells, inertia
                    t = time.perf_counter()
                    est = ResidualEstimator(eng, EstimatorConfig()).estimate(w)
                    dt = time.perf_counter() - t
                    if rep:
                        times[name].append(dt)
                        print(f"{path.stem} {name:>10}: {dt:6.2f} s, {est.simulations} simulations, "
                              f"error {100 * (est.rgf - truth.rgf):+.2f} % RGF", flush=True)
    finally:
        S.INT_RUNNER_CELLS, S.INT_RUNNER_INERTIA = default
    mean = {k: float(np.mean(v)) for k, v in times.items()}
    print(f"mean s/estimate: runner {mean['runner']:.2f}, mixed pipe {mean['mixed pipe']:.2f}, "
          f"ratio {mean['runner'] / mean['mixed pipe']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
