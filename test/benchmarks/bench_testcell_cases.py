"""The 26 GM 4.2 L operating points (docs/method.md section 3) on the test cell, next to the physics core.

Run: .venv/bin/python test/benchmarks/bench_testcell_cases.py [case ...] [--plot out.png]
     (default: all 26 cases; a few seconds per case on one core)
     .venv/bin/python test/benchmarks/bench_testcell_cases.py --compare REV [case ...]
     [--max-cycles N]
     (default cases: the README's benchmark cases 2 6 8 14 16 23 25; "all" for all 26; the old
     revision's package is extracted once to $TMPDIR/rgf_bench_old_REV and compiles there once;
     --max-cycles N stops every point after N cycles: a quick bit-for-bit check)
Per case: test-cell RGF, NMEP achieved vs target (the GM cell is PFI: fuel follows the
trapped air at the case AFR, so NMEP is a result, not controlled), MAP, mean exhaust
(collector) pressure, engine airflow, converged, the cylinder's intake / exhaust backflow
per cycle, and physics.SingleCylinderSim at the case's MAP and P_exh = 100 kPa with the
engine file's intake imaginary pipe (0.18 L) and with one of the runner's volume (0.67 L).
The second core column shows what happens when the core keeps (re-inducts) the intake
backflow instead of losing the overflow to its fresh-air boundary, as a real runner does.
"""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

RUNNER_VOLUME_M3 = 0.67e-3   # 0.42 m x 42-48 mm intake runner of config/testcell/gm42_l6.yaml
README_CASES = ["2", "6", "8", "14", "16", "23", "25"]   # the README speed table's cases
REPO = Path(__file__).resolve().parents[2]


def _old_engine_class(rev: str, tmp: Path) -> type:
    """MultiCylinderEngine of git revision rev: the package and config of that revision
    extracted below tmp as package ``rer_old`` (its own numba cache there), with the
    package.xml that makes it find that config as a checkout's."""
    root = tmp / "old"
    if not (root / "rer_old").is_dir():   # kept between runs: the old kernel compiles once
        root.mkdir(parents=True)
        tar = subprocess.run(["git", "-C", str(REPO), "archive", rev, "residual_estimator_ros", "config",
                              "package.xml"],
                             check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(root)], input=tar, check=True)
        (root / "residual_estimator_ros").rename(root / "rer_old")
    sys.path.insert(0, str(root))
    return importlib.import_module("rer_old.testcell.engine").MultiCylinderEngine


def _truth(r) -> dict:
    """The truth values compared between kernels; "arrays": every per-cylinder result of the
    last cycle and the cylinder-pressure traces, for the bit-for-bit check."""
    L = r.last
    arrays = [np.asarray(v) for v in dataclasses.asdict(L).values()] + [r.traces["p_pa"]]
    return {"rgf": r.rgf_true, "nmep": float(np.mean(L.nmep_pa)), "air": L.airflow_kg_s,
            "map": L.map_pa, "pexh": L.pexh_pa, "cycles": float(r.cycles), "arrays": arrays}


def _timed(cls, op, max_cycles: int | None) -> tuple[float, float, dict]:
    cell = cls.from_config("gm42_l6")
    t, tc = time.perf_counter(), time.process_time()
    r = cell.run_to_convergence(op, max_cycles=max_cycles)
    return time.perf_counter() - t, time.process_time() - tc, _truth(r)


def compare(rev: str, names: list[str], max_cycles: int | None = None) -> int:
    """Old (rev) and current test cell on the same cases in one run: s/point of both and the
    largest relative difference of the truth RGF, NMEP and airflow (0 = bit-identical).
    max_cycles: stop each point after that many cycles (a quick bit-for-bit check)."""
    cases = load_cases("gm42_l6")
    names = list(cases) if names == ["all"] else (names or README_CASES)
    tmp = Path(tempfile.gettempdir()) / f"rgf_bench_old_{rev}"
    old_cls = _old_engine_class(rev, tmp)
    for cls in (old_cls, MultiCylinderEngine):   # compile or load the numba caches
        t = time.perf_counter()
        cls.from_config("gm42_l6").run_to_convergence(cases[names[0]], max_cycles=1)
        print(f"[bench] warm-up {cls.__module__}: {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    print("| case | old s/point (cpu) | new s/point (cpu) | speed-up | cycles old/new | RGF old | RGF new | "
          "rel diff RGF | rel diff NMEP | rel diff air | NMEP new bar | air new g/s | bit-identical |")
    print("|---" * 13 + "|")
    tot = np.zeros(4)
    cyc = np.zeros(2)      # cycles run, old / new (CPU s per cycle = kernel cost)
    tot_readme = np.zeros(4)   # the README speed table's cases among those run
    n_readme = 0
    worst = {"rgf": 0.0, "nmep": 0.0, "air": 0.0, "map": 0.0, "pexh": 0.0}
    same_cycles = True
    all_bits = True
    for n in names:
        wo, co, a = _timed(old_cls, cases[n], max_cycles)
        wn, cn, b = _timed(MultiCylinderEngine, cases[n], max_cycles)
        bits = len(a["arrays"]) == len(b["arrays"]) and all(
            x.shape == y.shape and np.array_equal(x, y, equal_nan=True) for x, y in zip(a["arrays"], b["arrays"]))
        all_bits &= bits
        tot += (wo, co, wn, cn)
        cyc += (a["cycles"], b["cycles"])
        if n in README_CASES:
            tot_readme += (wo, co, wn, cn)
            n_readme += 1
        rel = {k: abs(b[k] - a[k]) / max(abs(a[k]), 1e-300) for k in worst}
        for k in worst:
            worst[k] = max(worst[k], rel[k])
        same_cycles &= a["cycles"] == b["cycles"]
        print(f"| {n} | {wo:.2f} ({co:.2f}) | {wn:.2f} ({cn:.2f}) | {wo / wn:.2f} | "
              f"{a['cycles']:.0f}/{b['cycles']:.0f} | "
              f"{a['rgf']:.6f} | {b['rgf']:.6f} | {rel['rgf']:.1e} | {rel['nmep']:.1e} | {rel['air']:.1e} | "
              f"{b['nmep'] / 1e5:.4f} | {b['air'] * 1e3:.4f} | {bits} |", flush=True)
    k = len(names)
    print(f"mean s/point over {k} cases: old {tot[0] / k:.2f} (cpu {tot[1] / k:.2f}), "
          f"new {tot[2] / k:.2f} (cpu {tot[3] / k:.2f}), speed-up {tot[0] / tot[2]:.2f}x wall, "
          f"{tot[1] / tot[3]:.2f}x cpu")
    print(f"cycles per point: old {cyc[0] / k:.1f}, new {cyc[1] / k:.1f}; CPU s per cycle: old {tot[1] / cyc[0]:.4f}, "
          f"new {tot[3] / cyc[1]:.4f} ({tot[1] / cyc[0] / (tot[3] / cyc[1]):.2f}x); wall/CPU {tot[2] / tot[3]:.2f} "
          f"(load: wall above CPU means the process waited for a core)")
    if n_readme and n_readme < k:
        t = tot_readme / n_readme
        print(f"mean s/point over the {n_readme} README cases: old {t[0]:.2f} (cpu {t[1]:.2f}), "
              f"new {t[2]:.2f} (cpu {t[3]:.2f}), speed-up {t[0] / t[2]:.2f}x wall, {t[1] / t[3]:.2f}x cpu")
    print("max relative difference new vs old: " + ", ".join(f"{q} {v:.2e}" for q, v in worst.items())
          + f"; same cycle counts: {same_cycles}; every last-cycle array and pressure trace bit-identical: "
          f"{all_bits}")
    return 0


def main(argv: list[str]) -> int:
    plot = None
    if "--plot" in argv:
        i = argv.index("--plot")
        plot = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    max_cycles = None
    if "--max-cycles" in argv:
        i = argv.index("--max-cycles")
        max_cycles = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    if "--compare" in argv:
        i = argv.index("--compare")
        return compare(argv[i + 1], argv[:i] + argv[i + 2:], max_cycles)
    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=0.5)
    cases = load_cases("gm42_l6")
    names = argv or list(cases)
    print("| case | RGF | NMEP / target bar | MAP kPa | Pexh kPa | air g/s | conv | int backflow mg | "
          "exh backflow mg | core RGF 0.18 L / 0.67 L | core NMEP 0.18 L / 0.67 L bar |")
    print("|---" * 11 + "|")
    rows = []
    for n in names:
        op = cases[n]
        t = time.perf_counter()
        print(f"[bench] case {n} ...", file=sys.stderr, flush=True)
        r = MultiCylinderEngine.from_config("gm42_l6").run_to_convergence(op)
        L = r.last
        ip, ep = op.phases(eng)
        core = []
        for vi in (None, RUNNER_VOLUME_M3):
            inp = dataclasses.replace(sim.default_inputs(), rpm=op.rpm, p_int_pa=op.map_pa, p_exh_pa=1.0e5,
                                      intake_phase_deg=ip, exhaust_phase_deg=ep, intake_cam=op.intake_cam,
                                      exhaust_cam=op.exhaust_cam, afr=14.5, blowby_fraction=0.02,
                                      int_pipe_volume_m3=vi)
            core.append(sim.run(inp, max_cycles=80))
        nm = float(np.mean(L.nmep_pa))
        rows.append((n, r.rgf_true, core[0].rgf, core[1].rgf))
        print(f"| {n} | {r.rgf_true:.3f} | {nm / 1e5:.2f} / {op.nmep_pa / 1e5:.2f} | {L.map_pa / 1e3:.1f} | "
              f"{L.pexh_pa / 1e3:.1f} | {L.airflow_kg_s * 1e3:.2f} | {r.converged} | "
              f"{L.int_backflow_kg.mean() * 1e6:.0f} | {L.exh_backflow_kg.mean() * 1e6:.0f} | "
              f"{core[0].rgf:.3f} / {core[1].rgf:.3f} | {core[0].imep_net_pa / 1e5:.2f} / "
              f"{core[1].imep_net_pa / 1e5:.2f} |", flush=True)
        print(f"[bench] case {n}: {time.perf_counter() - t:.0f} s", file=sys.stderr, flush=True)
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        x = np.arange(len(rows))
        fig, ax = plt.subplots(figsize=(10, 4))
        for j, (lab, off) in enumerate((("test cell (6 cyl, 1-D)", -0.27), ("core, 0.18 L intake pipe", 0.0),
                                        ("core, 0.67 L intake pipe", 0.27))):
            ax.bar(x + off, [row[j + 1] for row in rows], width=0.27, label=lab)
        ax.set_xticks(x, [row[0] for row in rows])
        ax.set_xlabel("case (docs/method.md section 3)")
        ax.set_ylabel("RGF (-)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(plot, dpi=120)
        print(f"plot: {plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
