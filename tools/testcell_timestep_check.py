"""Time-step check of the test cell's pipe scheme: the CFL number against RGF, NMEP and steps (issue 11 item 4).

Run:
  .venv/bin/python tools/testcell_timestep_check.py fixed CFL[,CFL...] CASE [CASE ...]
      # each case run on for 32 cycles (stop off, default loop) at each CFL: the time-step error
  .venv/bin/python tools/testcell_timestep_check.py stop CFL
      # the 26 GM cases with the default loop and stop at CFL, against docs/results/testcell_cycles/default.json

The GM test-cell file's CFL is 0.8 (config/testcell/gm42_l6.yaml, grid.cfl); this tool only sets
the engine's `cfl` attribute of its own runs. Results: docs/results/testcell_cycles/cfl_*.json.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "testcell_cycles"
N_FIXED = 32


def _run(case: str, cfl: float, stop: bool) -> dict:
    eng = MultiCylinderEngine.from_config("gm42_l6")
    if not stop:
        conv = dataclasses.replace(eng.cell.convergence, max_cycles=N_FIXED, rgf_tol=1e-12, mass_tol_rel=1e-12,
                                   balance_tol_rel=1e-12)
        eng.cell = dataclasses.replace(eng.cell, convergence=conv)
    eng.cfl = cfl
    t = time.process_time()
    r = eng.run_to_convergence(load_cases("gm42_l6")[case])
    return {"cycles": r.cycles, "converged": r.converged, "rgf": r.rgf_true, "nmep_pa": float(np.mean(r.last.nmep_pa)),
            "airflow_kg_s": r.last.airflow_kg_s, "map_pa": r.last.map_pa, "steps": int(r.last.steps),
            "cpu_s": time.process_time() - t, "last_d_rgf": r.history[-1].get("d_rgf", float("nan"))}


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    if len(argv) < 2 or argv[0] not in ("fixed", "stop"):
        raise SystemExit(__doc__)
    if argv[0] == "fixed":
        cfls, cases = [float(x) for x in argv[1].split(",")], argv[2:]
        path = OUT / "cfl_fixed.json"
        d = json.loads(path.read_text()) if path.is_file() else {}
        for c in cases:
            for cfl in cfls:
                key = f"{c}@{cfl}"
                if key not in d:
                    d[key] = _run(c, cfl, stop=False)
                    path.write_text(json.dumps(d))
                print(key, json.dumps(d[key]), flush=True)
        return 0
    cfl = float(argv[1])
    ref = json.loads((OUT / "default.json").read_text())
    path = OUT / f"cfl_stop_{cfl}.json"
    d = json.loads(path.read_text()) if path.is_file() else {}
    for c in load_cases("gm42_l6"):
        if c not in d:
            d[c] = _run(c, cfl, stop=True)
            path.write_text(json.dumps(d))
        r, f = d[c], ref[c]
        print(f"case {c}: cycles {f['cycles']} -> {r['cycles']}, RGF {r['rgf'] - f['rgf']:+.1e}, "
              f"NMEP {r['nmep_pa'] / f['nmep_pa'] - 1:+.1e}, airflow {r['airflow_kg_s'] / f['airflow_kg_s'] - 1:+.1e}",
              flush=True)
    dr = np.array([d[c]["rgf"] - ref[c]["rgf"] for c in d])
    dn = np.array([d[c]["nmep_pa"] / ref[c]["nmep_pa"] - 1 for c in d])
    cyc, cyc0 = np.mean([d[c]["cycles"] for c in d]), np.mean([ref[c]["cycles"] for c in d])
    print(f"{len(d)} cases at CFL {cfl}: cycles {cyc:.2f} (CFL 0.8: {cyc0:.2f}); RGF change mean {dr.mean():+.1e}, "
          f"worst {dr[np.argmax(abs(dr))]:+.1e}; NMEP change mean {dn.mean():+.1e}, "
          f"worst {dn[np.argmax(abs(dn))]:+.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
