"""Benchmark: estimator cold-start and warm-start time at case 8 (targets: cold 1 s, warm 40 ms).

Run: .venv/bin/python test/benchmarks/bench_estimator.py [--source sim|testcell] [--repeat N]
The window comes from the simulated test cell (perfect sensors) when it is
available, else from the core simulation used as truth generator. "Warm" is
the next window with slightly changed inputs (airflow +0.2 %, exhaust
temperature +1 K, pressure noise 50 Pa), warm-started from the previous one.
Timings exclude numba compilation (one estimate is run first).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))


def _window(source: str):
    from residual_estimator_ros.physics.engine_config import load_engine

    eng = load_engine("gm42_l6")
    if source == "testcell":
        from residual_estimator_ros.estimate.testcell_bridge import record_case, window_from_record
        rec = record_case("gm42_l6", "8", n_cycles=3)
        w, truth = window_from_record(rec, 0)
        return eng, w, truth.rgf
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))  # test/, as test/conftest.py does
    from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim
    from helpers.truthgen import make_window  # the tests' truth generator
    w, res = make_window(eng, SingleCylinderSim(eng, 0.5), "eivc8")
    return eng, w, res.rgf


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default="auto", choices=["auto", "sim", "testcell"])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator

    source = args.source
    if source == "auto":
        try:
            import residual_estimator_ros.testcell.engine  # noqa: F401
            source = "testcell"
        except ImportError:
            source = "sim"
    eng, w, rgf_true = _window(source)
    from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim
    sim = SingleCylinderSim(eng, 0.5)
    inp = sim.default_inputs(rpm=w.rpm, p_int_pa=w.map_pa, intake_phase_deg=w.intake_phase_deg,
                             exhaust_phase_deg=w.exhaust_phase_deg)
    r0 = sim.run(inp)
    t0 = time.perf_counter()
    for _ in range(10):
        sim.run(inp, warm=r0.state, tol=0.0, max_cycles=5)
    print(f"core simulation on this machine now: {1e3 * (time.perf_counter() - t0) / 50:.2f} ms per cycle")
    rng = np.random.default_rng(1)
    for sigma in (False, True):
        est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=sigma))
        est.estimate(w)   # compile / warm caches
        cold_t, warm_t, cold_n, warm_n, cold_c, warm_c = [], [], [], [], [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            e0 = est.estimate(w)
            cold_t.append(time.perf_counter() - t0)
            cold_n.append(e0.simulations)
            cold_c.append(e0.sim_cycles)
            w2 = dataclasses.replace(w, airflow_cyl_kg_s=w.airflow_cyl_kg_s * 1.002, t_exh_tc_k=w.t_exh_tc_k + 1.0,
                                     pressure_pa=w.mean_trace() + rng.normal(0.0, 50.0, w.mean_trace().size))
            t0 = time.perf_counter()
            e1 = est.estimate(w2, warm=e0)
            warm_t.append(time.perf_counter() - t0)
            warm_n.append(e1.simulations)
            warm_c.append(e1.sim_cycles)
        print(f"[{source}, sigma {'on' if sigma else 'off'}] case 8: RGF {100 * e0.rgf:.2f} % "
              f"(truth {100 * rgf_true:.2f} %), {e0.status}")
        print(f"  cold start: median {1e3 * statistics.median(cold_t):.0f} ms "
              f"({statistics.median(cold_n):.0f} simulations, {statistics.median(cold_c):.0f} cycles)  target 1000 ms")
        print(f"  warm start: median {1e3 * statistics.median(warm_t):.1f} ms "
              f"({statistics.median(warm_n):.0f} simulations, {statistics.median(warm_c):.0f} cycles, "
              f"converged {e1.converged})  target 40 ms")
        print(f"  last warm status: {e1.status}; RGF {100 * e1.rgf:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
