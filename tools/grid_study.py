"""Grid check of the full multi-cylinder test cell: the same operating point on the default
grid and on grids refined by 2 and 4 (pipe cell size and largest crank step together; the
time step follows the CFL number), with a Richardson estimate of the grid-converged value.

    python tools/grid_study.py --cases 8 13 --out docs/results/testcell_grid_gm42_l6.jsonl \
        [--plot docs/results/testcell_grid_gm42_l6.png]

One JSON line per (case, refinement) is appended as it finishes; a rerun skips what the file
holds (resumable). Progress goes to stderr. Pure physics: no ROS.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import TestCellConfig
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

QUANTITIES = ("rgf_true", "nmep_bar", "airflow_g_s", "t_ivc_k", "vol_eff")


def run_point(engine: str, case: str, refine: int, max_cycles: int, what: str = "both") -> dict:
    """One converged operating point with the pipe cell size and/or the crank-step cap (``what``:
    both, dx, dphi) divided by ``refine``."""
    eng = load_engine(engine)
    cell = TestCellConfig.load(config_dir() / "testcell" / f"{eng.name}.yaml")
    k_dx = refine if what in ("both", "dx") else 1
    k_dphi = refine if what in ("both", "dphi") else 1
    grid = dataclasses.replace(cell.grid, dx_m=cell.grid.dx_m / k_dx, dphi_max_deg=cell.grid.dphi_max_deg / k_dphi)
    tc = MultiCylinderEngine(eng, dataclasses.replace(cell, grid=grid))
    op = load_cases(engine)[case]
    cpu0 = time.process_time()
    r = tc.run_to_convergence(op, max_cycles=max_cycles)
    cpu = time.process_time() - cpu0
    last = r.last
    # trapped fresh air over the displaced volume at the manifold's density
    rho_int = last.map_pa / (287.05 * last.t_int_k)
    vol_eff = float(np.mean(last.m_air_kg)) / (rho_int * eng.geometry.displacement_m3)
    return {"engine": engine, "case": case, "refine": refine, "what": what, "dx_m": grid.dx_m,
            "dphi_max_deg": grid.dphi_max_deg, "converged": bool(r.converged), "cycles": int(r.cycles),
            "steps_per_cycle": int(last.steps), "cpu_s": round(cpu, 2),
            "rgf_true": r.rgf_true, "nmep_bar": float(np.mean(last.nmep_pa)) / 1e5,
            "airflow_g_s": last.airflow_kg_s * 1e3, "t_ivc_k": float(np.mean(last.t_ivc_k)),
            "vol_eff": vol_eff,
            "map_pa": last.map_pa, "pexh_pa": last.pexh_pa}


def richardson(coarse: float, mid: float, fine: float, ratio: float = 2.0) -> tuple[float, float]:
    """Observed order p and the extrapolated value from three grids refined by ``ratio``
    (p is NaN and the finest value is returned when the differences do not shrink monotonically)."""
    d1, d2 = mid - coarse, fine - mid
    if d1 == 0.0 or d2 == 0.0 or d2 / d1 <= 0.0 or abs(d2) >= abs(d1):
        return float("nan"), fine
    p = math.log(abs(d1 / d2)) / math.log(ratio)
    return p, fine + d2 / (ratio ** p - 1.0)


def summarise(rows: list[dict]) -> list[dict]:
    """Per case and quantity: value per grid, default-grid error against the extrapolated one."""
    out = []
    for case in sorted({r["case"] for r in rows}, key=str):
        by = {r["refine"]: r for r in rows if r["case"] == case and r.get("what", "both") == "both"}
        if not {1, 2, 4} <= set(by):
            continue
        for q in QUANTITIES:
            c, m, f = by[1][q], by[2][q], by[4][q]
            p, ext = richardson(c, m, f)
            out.append({"case": case, "quantity": q, "default": c, "refined_2": m, "refined_4": f,
                        "order": p, "extrapolated": ext, "default_minus_extrapolated": c - ext,
                        "default_minus_refined_4": c - f})
    return out


def plot(rows: list[dict], path: Path) -> None:
    """RGF and NMEP against the cell size, per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for case in sorted({r["case"] for r in rows}, key=str):
        rs = sorted((r for r in rows if r["case"] == case and r.get("what", "both") == "both"),
                    key=lambda r: r["dx_m"])
        dx = [r["dx_m"] * 1e3 for r in rs]
        axes[0].plot(dx, [100 * r["rgf_true"] for r in rs], "o-", label=f"case {case}")
        axes[1].plot(dx, [r["nmep_bar"] for r in rs], "o-", label=f"case {case}")
    for ax, label in zip(axes, ("true RGF, %", "NMEP, bar")):
        ax.set_xlabel("pipe cell size dx, mm (crank-step cap scaled with it)")
        ax.set_ylabel(label)
        ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("Test cell, full engine: grid check")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", default="gm42_l6")
    ap.add_argument("--cases", nargs="+", default=["8", "13"])
    ap.add_argument("--refine", nargs="+", type=int, default=[1, 2, 4])
    ap.add_argument("--max-cycles", type=int, default=60)
    ap.add_argument("--what", choices=("both", "dx", "dphi"), default="both",
                    help="refine the pipe cell size and the crank-step cap together, or one of them")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--plot", type=Path)
    a = ap.parse_args(argv)
    done = set()
    if a.out.is_file():
        rows = [json.loads(line) for line in a.out.read_text().splitlines() if line.strip()]
        done = {(r["case"], r["refine"], r.get("what", "both")) for r in rows}
    def key(c: str, k: int) -> tuple:
        return (c, k, a.what if k > 1 else "both")   # the default grid is the same point for every mode

    todo = [(c, k) for c in a.cases for k in a.refine if key(c, k) not in done]
    for i, (case, k) in enumerate(todo, 1):
        print(f"grid study {i}/{len(todo)}: case {case}, refinement x{k} ({a.what}) ...", file=sys.stderr, flush=True)
        row = run_point(a.engine, case, k, a.max_cycles, a.what if k > 1 else "both")
        with a.out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"  rgf {row['rgf_true']:.4f}, NMEP {row['nmep_bar']:.3f} bar, {row['cycles']} cycles, "
              f"{row['cpu_s']} s CPU", file=sys.stderr, flush=True)
    rows = [json.loads(line) for line in a.out.read_text().splitlines() if line.strip()]
    for s in summarise(rows):
        print(json.dumps(s))
    if a.plot:
        plot(rows, a.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
