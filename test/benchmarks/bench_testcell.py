"""Seconds per operating point to cyclic convergence (simulated test cell, default grid).

Run: .venv/bin/python test/benchmarks/bench_testcell.py [case ... | all]  (default: GM cases 6 8 14 23)
Prints per case: cycles, wall and CPU seconds, ms per cycle (CPU), time steps per cycle, converged.
Numba compilation is excluded (a warm-up cycle runs first). One process = one core. The machine is
shared: compare cycles (load-independent) and CPU ms/cycle between A/B runs made back to back.
"""

from __future__ import annotations

import sys
import time

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine


def main(argv: list[str]) -> int:
    engine = "gm42_l6"
    cases = load_cases(engine)
    names = list(cases) if argv == ["all"] else (argv or ["6", "8", "14", "23"])
    cell = MultiCylinderEngine.from_config(engine)
    t = time.perf_counter()
    cell.run_to_convergence(cases[names[0]], max_cycles=1)   # compile / load the numba cache
    print(f"warm-up (compile or cache load): {time.perf_counter() - t:.1f} s; "
          f"{cell.net.n_cells} cells, dx {cell.dx_m * 1e3:.1f} mm", flush=True)
    total = total_cpu = 0.0
    ncyc = 0
    for name in names:
        cell = MultiCylinderEngine.from_config(engine)
        t, tc = time.perf_counter(), time.process_time()
        r = cell.run_to_convergence(cases[name])
        dt, dtc = time.perf_counter() - t, time.process_time() - tc
        total += dt
        total_cpu += dtc
        ncyc += r.cycles
        print(f"case {name:>3}: {r.cycles:3d} cycles  {dt:6.1f} s (cpu {dtc:5.1f} s)  "
              f"{dtc / r.cycles * 1e3:5.0f} ms/cycle  "
              f"{r.last.steps:5d} steps/cycle  converged={r.converged}  RGF={r.rgf_true:.4f}  "
              f"NMEP={sum(r.last.nmep_pa) / len(r.last.nmep_pa) / 1e5:.2f} bar  MAP={r.last.map_pa / 1e3:.2f} kPa  "
              f"Pexh={r.last.pexh_pa / 1e3:.2f} kPa  air={r.last.airflow_kg_s * 1e3:.2f} g/s", flush=True)
    n = len(names)
    print(f"mean per operating point to convergence: {ncyc / n:.1f} cycles, {total / n:.1f} s wall, "
          f"{total_cpu / n:.1f} s cpu (target 20 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
