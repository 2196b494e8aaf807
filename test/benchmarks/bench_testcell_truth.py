"""Truth table of the test cell: every number run_to_convergence returns, saved for a bit-wise
before/after comparison of refactors that must not change the numerics.

Run: .venv/bin/python test/benchmarks/bench_testcell_truth.py save OUT_DIR [point ...]
     .venv/bin/python test/benchmarks/bench_testcell_truth.py compare BEFORE_DIR AFTER_DIR
`save` writes one OUT_DIR/<point>.npz per operating point (resumable: points already saved
are skipped) and prints its progress; `compare` prints, per quantity, the largest absolute
difference over all points both directories hold and how many points differ at all.
Points: all 26 GM 4.2 L cases (full engine), three GDI I4 cases (full engine, load set by
the throttle / boost cascade), three diesel cases (boost, back pressure, fuel on the load)
and single-cylinder points that exercise the other controller paths (unreachable P_exh
target, warm fuel control of NMEP, a throttle shut above its MAP target).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from residual_estimator_ros.testcell.cases import OperatingPoint, load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine, RunResult

GDI_CASES = ("1000_2.0", "2500_4.5", "sweep_ip45")
DIESEL_CASES = ("D1", "D4", "D8")


def _gm(name: str) -> Callable[[], list[RunResult]]:
    return lambda: [MultiCylinderEngine.from_config("gm42_l6").run_to_convergence(load_cases("gm42_l6")[name])]


def _engine_case(engine: str, name: str) -> Callable[[], list[RunResult]]:
    return lambda: [MultiCylinderEngine.from_config(engine).run_to_convergence(load_cases(engine)[name])]


def _pexh_floor() -> list[RunResult]:
    cell = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
    op = dataclasses.replace(load_cases("gm42_l6")["6"], nmep_pa=None, map_pa=0.6e5, pexh_pa=1.0e5)
    r = cell.run_to_convergence(op, max_cycles=60)
    op2 = dataclasses.replace(op, pexh_pa=r.last.pexh_pa + 5e3)
    return [r, cell.run_to_convergence(op2, max_cycles=60)]


def _fuel_warm() -> list[RunResult]:
    cell = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
    op = load_cases("gm42_l6")["6"]
    r0 = cell.run_to_convergence(op)
    target = 0.95 * float(np.mean(r0.last.nmep_pa))
    return [r0, cell.run_to_convergence(op.with_(nmep_pa=target), warm=True, nmep_control="fuel",
                                        max_cycles=30)]


def _throttle_shut() -> list[RunResult]:
    from residual_estimator_ros.rtmodel.grid import MapPoint
    from residual_estimator_ros.rtmodel.sources import TestCellSource

    src = TestCellSource()
    op = src.operating_point(MapPoint(1000.0, 20.0, 75.0, 30000.0, 110000.0))
    return [MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True).run_to_convergence(op)]


def _load_by_throttle_sc() -> list[RunResult]:
    op = OperatingPoint(name="lt", rpm=1400.0, nmep_pa=4.0e5, ivo_deg=330.0, evc_deg=390.0, afr=14.5)
    return [MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True).run_to_convergence(op)]


def points() -> dict[str, Callable[[], list[RunResult]]]:
    pts: dict[str, Callable[[], list[RunResult]]] = {f"gm_{n}": _gm(n) for n in load_cases("gm42_l6")}
    pts.update({f"gdi_{n}": _engine_case("gdi16_i4", n) for n in GDI_CASES})
    pts.update({f"diesel_{n}": _engine_case("diesel05_sc", n) for n in DIESEL_CASES})
    pts.update(sc_pexh_floor=_pexh_floor, sc_fuel_warm=_fuel_warm, sc_throttle_shut=_throttle_shut,
               sc_load_by_throttle=_load_by_throttle_sc)
    return pts


def flatten(r: RunResult, prefix: str) -> dict[str, Any]:
    """Every number of a RunResult (wall time left out) as name -> float array."""
    out: dict[str, Any] = {f"{prefix}converged": np.array(float(r.converged)),
                           f"{prefix}cycles": np.array(float(r.cycles)),
                           f"{prefix}message": np.array(r.message)}
    for k, v in r.convergence.items():
        out[f"{prefix}convergence.{k}"] = np.array(v, dtype=float)
    keys = sorted({k for h in r.history for k in h})
    for k in keys:
        out[f"{prefix}history.{k}"] = np.array([h.get(k, np.nan) for h in r.history], dtype=float)
    for f in dataclasses.fields(r.last):
        out[f"{prefix}last.{f.name}"] = np.asarray(getattr(r.last, f.name), dtype=float)
    for group in ("traces", "engine_traces", "controls"):
        for k, v in getattr(r, group).items():
            out[f"{prefix}{group}.{k}"] = np.asarray(v, dtype=float)
    out[f"{prefix}theta_deg"] = r.theta_deg
    return out


def save(out: Path, names: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    pts = points()
    names = names or list(pts)
    for i, n in enumerate(names):
        f = out / f"{n}.npz"
        if f.exists():
            print(f"[truth] {i + 1}/{len(names)} {n}: already saved", file=sys.stderr, flush=True)
            continue
        t = time.perf_counter()
        runs = pts[n]()
        data: dict[str, Any] = {}
        for j, r in enumerate(runs):
            data.update(flatten(r, f"run{j}."))
        np.savez(out / f"{n}.tmp.npz", **data)
        (out / f"{n}.tmp.npz").rename(f)
        print(f"[truth] {i + 1}/{len(names)} {n}: {time.perf_counter() - t:.0f} s, converged "
              f"{[r.converged for r in runs]}, cycles {[r.cycles for r in runs]}", file=sys.stderr, flush=True)


def compare(a: Path, b: Path) -> int:
    common = sorted(f.name for f in a.glob("*.npz") if (b / f.name).exists() and ".tmp." not in f.name)
    worst: dict[str, float] = {}
    ndiff: dict[str, int] = {}
    problems = []
    for name in common:
        da, db = np.load(a / name), np.load(b / name)
        if set(da.files) != set(db.files):
            problems.append(f"{name}: quantities differ: {sorted(set(da.files) ^ set(db.files))}")
        for k in sorted(set(da.files) & set(db.files)):
            q = k.split(".", 1)[1]
            x, y = da[k], db[k]
            if x.dtype.kind == "U":
                same = bool(np.array_equal(x, y))
                d = 0.0 if same else float("inf")
            elif x.shape != y.shape:
                same, d = False, float("inf")
            else:
                same = bool(np.array_equal(x, y, equal_nan=True))
                d = 0.0 if same else float(np.nanmax(np.abs(x - y)))
            worst[q] = max(worst.get(q, 0.0), d)
            ndiff[q] = ndiff.get(q, 0) + (not same)
    print(f"points compared: {len(common)} ({', '.join(n[:-4] for n in common)})")
    print("| quantity | max abs difference | points that differ |")
    print("|---|---|---|")
    for q in sorted(worst):
        print(f"| {q} | {worst[q]:.3g} | {ndiff[q]} |")
    for p in problems:
        print(p)
    bad = sum(ndiff.values())
    print(f"bit-identical: {'yes' if bad == 0 and not problems else 'NO'} "
          f"({bad} quantity-point pairs differ)")
    return 0 if bad == 0 and not problems else 1


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "save":
        save(Path(argv[1]), argv[2:])
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        return compare(Path(argv[1]), Path(argv[2]))
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
