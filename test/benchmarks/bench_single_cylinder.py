"""Benchmark: time per simulated converged-state cycle of SingleCylinderSim.

Prints, for GM 4.2 L cases 8, 6 and 12 at 0.5 deg (and 0.25 deg), with the intake runner
(default) and the mixed intake pipe before it (int_runner_cells = 0), the kernel
time per cycle (the numba crank-angle loop alone, min over repeats; with the
substep count and the cost per right-hand-side evaluation) and the
wall time per cycle of a warm-started sim.run() (incl. set-up, thermocouple,
result assembly). With --smoothness it prints instead, per docs/method.md §3 case and
boundary pressure, the noise of RGF and airflow around a quadratic fit over 11
points 50 Pa apart (warm from a shared state, as the estimator's finite
differences, and cold) next to the response to one 50 Pa step.
Run: .venv/bin/python test/benchmarks/bench_single_cylinder.py [--smoothness]
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim

CASES = {"8": (308, 443, 0.90, 1400), "6": (350, 406, 0.89, 1400), "12": (315, 456, 0.91, 4000)}


# intake-side models compared (SimInputs fields): the default runner and the mixed pipe before it
MODELS = {"runner": {}, "mixed pipe": {"int_runner_cells": 0}}


def bench(step: float, case: str, repeats: int = 30, model: dict | None = None) -> tuple[float, float, float, int, int]:
    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=step)
    ivo, evc, mapb, rpm = CASES[case]
    ip, ep = eng.phases_from_events(ivo, evc)
    inp = sim.default_inputs(rpm=rpm, p_int_pa=mapb * 1e5, intake_phase_deg=ip, exhaust_phase_deg=ep,
                             **(model or {}))
    r = sim.run(inp)  # compile + converge
    # kernel alone, from the converged state
    rin = sim._resolve(inp)
    g = sim.gas(rin.fuel, rin.afr)
    prof, inc, info = sim._setup(rin)
    par = sim._params(rin, g, info, r.state)
    X = np.zeros(K.NX)
    tr = np.zeros((K.NTRACE, sim.n + 1))
    bufs = (np.zeros(9), np.zeros(5), np.zeros(5), r.state.nsub.copy())
    best = np.inf
    cpu = np.inf
    for _ in range(repeats):
        X[:K.NSTATE] = r.state.x
        t = time.perf_counter()
        c = time.process_time()
        K.run_cycle(X, prof, inc, g.C, par, tr, *bufs)
        best = min(best, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    # whole warm-started run (perturbed inputs so it must iterate)
    inp2 = sim.default_inputs(rpm=rpm, p_int_pa=mapb * 1e5 * 1.003, intake_phase_deg=ip, exhaust_phase_deg=ep,
                              **(model or {}))
    wall = np.inf
    cyc = 0
    for _ in range(max(3, repeats // 5)):
        t = time.perf_counter()
        w = sim.run(inp2, warm=r.state)
        dt = time.perf_counter() - t
        if dt < wall:
            wall, cyc = dt, w.cycles
    return best * 1e3, cpu * 1e3, wall * 1e3 / cyc, cyc, int(r.state.nsub.sum())


SMOOTH_CASES = {"8": (308, 443, 0.90, 1400, "eivc"), "6": (350, 406, 0.89, 1400, "eivc"),
                 "19": (380, 450, 0.61, 1400, "eivc"), "24": (395, 375, 0.33, 1200, "eivc"),
                 "12": (315, 456, 0.91, 4000, "eivc"), "1": (308, 386, 0.47, 750, "eivc"),
                 "15": (290, 406, 0.55, 1200, "conventional")}


def smoothness(case: str, field: str, warm: bool, step_pa: float = 50.0) -> tuple[float, ...]:
    """(RGF noise, RGF step response, airflow noise, airflow step response), % of the mean."""
    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=0.5)
    ivo, evc, mapb, rpm, cam = SMOOTH_CASES[case]
    ip, ep = eng.phases_from_events(ivo, evc)
    base = dict(rpm=rpm, p_int_pa=mapb * 1e5, p_exh_pa=1.01e5, intake_phase_deg=ip, exhaust_phase_deg=ep,
                intake_cam=cam, afr=14.6, ht_mult_exh_pipe=1.6)
    r0 = sim.run(sim.default_inputs(**base))
    d = step_pa * np.arange(-5, 6)
    ys = ([], [])
    for x in d:
        kw = dict(base)
        kw[field] += x
        r = sim.run(sim.default_inputs(**kw), warm=r0.state if warm else None)
        ys[0].append(r.rgf)
        ys[1].append(r.airflow_kg_s)
    out = []
    for y in map(np.array, ys):
        c = np.polyfit(d, y, 2)
        out += [100 * np.abs(y - np.polyval(c, d)).max() / y.mean(), 100 * abs(c[1]) * step_pa / y.mean()]
    return tuple(out)


def main_smoothness() -> int:
    print("smoothness in the boundary pressures (gm42_l6, 0.5 deg, 11 points 50 Pa apart)", file=sys.stderr)
    for case in SMOOTH_CASES:
        for field in ("p_int_pa", "p_exh_pa"):
            for warm in (True, False):
                n_r, s_r, n_a, s_a = smoothness(case, field, warm)
                print(f"case {case:>2} {field} {'warm' if warm else 'cold'}: RGF noise {n_r:.5f} % "
                      f"(50 Pa response {s_r:.4f} %), airflow noise {n_a:.5f} % ({s_a:.4f} %)", flush=True)
    return 0


def main() -> int:
    if "--smoothness" in sys.argv[1:]:
        return main_smoothness()
    print("SingleCylinderSim benchmark (gm42_l6), min over repeats; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", file=sys.stderr)
    runs = [(step, case, name, model) for step in (0.5, 0.25) for case in CASES for name, model in MODELS.items()]
    for step, case, name, model in runs:
        k_ms, c_ms, w_ms, cyc, nsub = bench(step, case, model=model)
        # Heun: two rhs evaluations per substep
        print(f"step {step:4.2f} deg  case {case:>2} {name:>10}: kernel {k_ms:6.2f} ms/cycle wall, {c_ms:6.2f} ms CPU "
              f"({nsub} substeps, {c_ms * 1e6 / (2 * nsub):.0f} ns per rhs); "
              f"warm run {w_ms:6.2f} ms/cycle ({cyc} cycles to converge)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
