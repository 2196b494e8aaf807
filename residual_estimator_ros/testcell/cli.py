"""``rgf simulate``: run the simulated test cell at an operating point.

Prints one JSON object (with --json) with the truth and the cycle averages; with
--record FILE.npz also writes a TestCellRecord of --cycles cycles for replay.
Progress lines go to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of `rgf simulate`."""
    parser.add_argument("--engine", default="gm42_l6", help="engine name (config/engines, config/testcell)")
    parser.add_argument("--case", required=True, help="operating point name in config/cases/<engine>.yaml")
    parser.add_argument("--cases-file", default=None, help="other case file (YAML)")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--dx", type=float, default=None, help="pipe cell size, m (default from test-cell file)")
    parser.add_argument("--max-cycles", type=int, default=None, help="cap on cycles to convergence")
    parser.add_argument("--nmep-control", choices=("fuel", "afr"), default=None,
                        help="fuel: fuel per cycle to reach the case NMEP; afr: fuel follows air at the AFR")
    parser.add_argument("--record", default=None, metavar="FILE.npz", help="write a TestCellRecord")
    parser.add_argument("--cycles", type=int, default=20, help="cycles in the record (with --record)")
    parser.add_argument("--resolution", type=float, default=0.5, help="pressure trace resolution, deg")
    parser.add_argument("--perfect", action="store_true", help="switch every sensor error off")
    parser.add_argument("--ccv", action="store_true", help="cycle-to-cycle burn variation in the record")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--truth", choices=("independent", "shared"), default=None,
                        help="cylinder sub-models of the test cell (default: the test-cell file's)")


def _f(x: float) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def run(args: argparse.Namespace) -> int:
    """Entry point; returns the exit code (0 ok, 1 not converged, 2 bad input)."""
    from .cases import load_cases
    from .engine import MultiCylinderEngine
    from .sensors import SensorConfig

    try:
        cases = load_cases(args.engine, args.cases_file)
        if args.case not in cases:
            print(f"rgf simulate: unknown case {args.case!r}; have {list(cases)}", file=sys.stderr)
            return 2
        op = cases[args.case]
        cell = MultiCylinderEngine.from_config(args.engine, dx_m=args.dx,
                                               rec_step_deg=min(0.1, args.resolution), truth=args.truth)
    except (ValueError, FileNotFoundError) as e:
        print(f"rgf simulate: {e}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    r = cell.run_to_convergence(op, max_cycles=args.max_cycles, progress=not args.quiet,
                                nmep_control=args.nmep_control)
    L = r.last
    out = {
        "engine": args.engine, "case": op.name, "mode": op.mode, "rpm": op.rpm,
        "rgf_true": _f(r.rgf_true),
        "rgf_true_per_cylinder": [_f(x) for x in L.rgf],
        "rgf_no_fuel_per_cylinder": [_f(x) for x in L.rgf_no_fuel],
        "m_trap_kg_per_cylinder": [_f(x) for x in L.m_trap_kg],
        "m_air_kg_per_cylinder": [_f(x) for x in L.m_air_kg],
        "airflow_kg_s": _f(L.airflow_kg_s), "fuel_flow_kg_s": _f(L.fuel_flow_kg_s),
        "afr_actual": _f(L.airflow_kg_s / L.fuel_flow_kg_s) if L.fuel_flow_kg_s > 0 else None,
        "map_mean_pa": _f(L.map_pa), "map_target_pa": _f(op.map_pa) if op.map_pa else None,
        "pexh_mean_pa": _f(L.pexh_pa),
        "nmep_bar": _f(float(np.mean(L.nmep_pa)) / 1e5),
        "nmep_target_bar": _f(op.nmep_pa / 1e5) if op.nmep_pa else None,
        "converged": bool(r.converged), "cycles": int(r.cycles),
        "convergence": {k: _f(v) for k, v in r.convergence.items()},
        "controls": {k: _f(v) for k, v in r.controls.items()},
        "wall_time_s": round(time.perf_counter() - t0, 3), "truth": cell.truth,
        "diagnostics": r.message,
    }
    # the thermocouple reading comes from the sensor layer: at least one recorded cycle
    if True:
        sens = SensorConfig.perfect(args.resolution) if args.perfect or not args.record else SensorConfig(
            resolution_deg=args.resolution)
        n = args.cycles if args.record else 1
        rec = cell.record(op, n_cycles=n, sensors=sens, run=r, ccv=args.ccv, progress=not args.quiet)
        out["t_exh_tc_k"] = _f(float(np.mean(rec.arrays["t_exh_tc_true_k"])))
        out["co2_cyl"] = [_f(x) for x in rec.arrays["co2_cyl"][-1]]
        out["co2_exh"] = _f(float(rec.arrays["co2_exh"][-1]))
        if args.record:
            path = rec.save(args.record)
            out["record"] = str(path)
            out["record_cycles"] = n
    if r.message and not args.quiet:
        print(f"[testcell] diagnostics: {r.message}", file=sys.stderr)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0 if r.converged else 1
