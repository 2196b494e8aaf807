"""Where the test cell's cycles go, and how far its stop is from the fixed point (issue 11 item 4).

Run (resumable: finished cases are kept in the JSON and skipped):
  .venv/bin/python tools/testcell_cycles_study.py fixed [case ...]      # the reference fixed point
  .venv/bin/python tools/testcell_cycles_study.py run VARIANT [case ...]  # a loop variant, with its history
  .venv/bin/python tools/testcell_cycles_study.py table VARIANT [VARIANT ...]   # distances to the fixed point
  .venv/bin/python tools/testcell_cycles_study.py plot VARIANT CASE [CASE ...] --out PNG
  .venv/bin/python tools/testcell_cycles_study.py long VARIANT [case ...]  # the variant run on, never stopping
  .venv/bin/python tools/testcell_cycles_study.py stoprule [case ...]      # stop rules applied to long_default

The fixed point: the case run with the throttle law of the variant "base"
for FIXED_CYCLES cycles with every convergence tolerance at 1e-12 (it never stops early); its
last cycle-to-cycle changes are kept as the reference's own residual. Default cases: all 26 GM
cases. Results: docs/results/testcell_cycles/<variant>.json.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.physics.flow_sensitivity import core_flow_exponent
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "testcell_cycles"
FIXED_CYCLES = 45
LONG_CYCLES = 32      # "long": the variant's loop run on without its stop (the controllers never read it)
QUANTITIES = ("rgf", "nmep_pa", "airflow_kg_s", "map_pa")


VARIANTS = {
    "base": ("the loop before 2026-12-18 session 8: speed-density throttle step, the MAP ramp to its "
             "cut (engine.throttle_secant and engine.ramp_ends_on_firing False)"),
    "secant": "base with the secant exponent of the engine's flow against MAP in the throttle step",
    "fire": "base with the MAP ramp ended by the first valid cycle that does work",
    "default": "the default loop since session 8: secant throttle step and the ramp ended by firing",
    "core_n": ("throttle step with the physics core's steady flow exponent (clipped to [1, 3]), "
               "engine.throttle_flow_model"),
    "core_na": "core_n, first throttle area from the core's airflow (orifice equation), engine.throttle_core_area",
    "core_sec": "core_n as the secant's first exponent (engine.throttle_flow_model and throttle_secant)",
    "held": "diagnostic: throttle held from the first cycle at the fixed point's area (no throttle loop)",
}
# Session 9's throttle variants recover, od1, mean2, od1_unchoked (recover.json, od1.json, mean2.json,
# od1_unchoked.json) ran with the switches of commit 7a92456; none was adopted and the switches were
# removed (docs/results/testcell_kernel_speed.md, session 9).


def _hold_at_fixed_area(eng: MultiCylinderEngine, name: str) -> None:
    """Diagnostic variant "held": no throttle loop, the area of the fixed point from the start."""
    a_fix = _load("fixed")[name]["history"][-1]["a_throttle_m2"]
    fresh = eng._fresh_start

    def _fresh_start(*a):
        fresh(*a)
        eng.act.a_throttle_m2 = a_fix

    eng._fresh_start = _fresh_start
    start = eng._start_run

    def _start_run(*a):
        run = start(*a)
        run.throttle.update = lambda obs: None
        return run

    eng._start_run = _start_run


def _engine(variant: str, fixed: bool, name: str, n_cycles: int = FIXED_CYCLES) -> MultiCylinderEngine:
    if variant not in VARIANTS:
        raise SystemExit(f"variant must be one of {list(VARIANTS)}")
    eng = MultiCylinderEngine.from_config("gm42_l6")
    conv = eng.cell.convergence
    if fixed:
        conv = dataclasses.replace(conv, max_cycles=n_cycles, rgf_tol=1e-12, mass_tol_rel=1e-12,
                                   balance_tol_rel=1e-12)
    eng.cell = dataclasses.replace(eng.cell, convergence=conv)
    eng.throttle_secant = variant in ("secant", "core_sec", "default")
    eng.ramp_ends_on_firing = variant in ("fire", "default")
    if variant in ("core_n", "core_na", "core_sec"):
        eng.throttle_flow_model = core_flow_exponent
    eng.throttle_core_area = variant == "core_na"
    if variant == "held":
        _hold_at_fixed_area(eng, name)
    return eng


def run_case(name: str, variant: str, fixed: bool = False, n_cycles: int = FIXED_CYCLES) -> dict:
    """One fresh run of a GM case: its result, CPU time and per-cycle history (plenum T and the
    engine-mean RGF as RunResult.rgf_true has it added)."""
    op = load_cases("gm42_l6")[name]
    eng = _engine(variant, fixed, name, n_cycles)
    t_plen: list[float] = []
    rgf_eng: list[float] = []
    observe = eng._observe

    def _observe(run, res):   # the cycle-mean plenum temperature, next to what the history holds
        t_plen.append(float(eng.eacc[L.E_TPLEN] / eng.eacc[L.E_TIME]))
        rgf_eng.append(float(res.m_resid_kg.sum() / res.m_trap_kg.sum()))
        return observe(run, res)

    eng._observe = _observe
    converged = eng._converged

    def _converged(run, it, measure):   # the back-pressure floor flag, for stop rules applied afterwards
        measure["pexh_floor"] = float(run.back_pressure is not None and run.back_pressure.floor)
        return converged(run, it, measure)

    eng._converged = _converged
    tc = time.process_time()
    r = eng.run_to_convergence(op)
    cpu = time.process_time() - tc
    hist = [{**h, "t_plenum_k": t, "rgf_true": g} for h, t, g in zip(r.history, t_plen, rgf_eng)]
    last = r.history[-1]
    return {"case": name, "converged": r.converged, "cycles": r.cycles, "cpu_s": cpu, "rgf": r.rgf_true,
            "nmep_pa": float(np.mean(r.last.nmep_pa)), "airflow_kg_s": r.last.airflow_kg_s, "map_pa": r.last.map_pa,
            "last_d_rgf": last.get("d_rgf", float("nan")), "core_n": eng.last_core_n, "history": hist}


def _load(variant: str) -> dict:
    p = OUT / f"{variant}.json"
    return json.loads(p.read_text()) if p.is_file() else {}


def _save(variant: str, d: dict) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{variant}.json").write_text(json.dumps(d, separators=(",", ":")))


def collect(variant: str, names: list[str], fixed: bool, long: bool = False) -> None:
    """Run the cases not yet in the variant's JSON (saved after each: resumable). long: the
    variant's loop for LONG_CYCLES cycles with the stop tolerances at 1e-12 (key long_VARIANT)."""
    key = f"long_{variant}" if long else "fixed" if fixed else variant
    d = _load(key)
    for i, n in enumerate(names):
        if n in d:
            continue
        t = time.perf_counter()
        d[n] = (run_case(n, variant, True, LONG_CYCLES) if long else run_case(n, "base" if fixed else variant, fixed))
        _save(key, d)
        print(f"[study] {key} case {n} ({i + 1}/{len(names)}): {d[n]['cycles']} cycles, RGF {d[n]['rgf']:.6f}, "
              f"{d[n]['cpu_s']:.1f} s CPU, {time.perf_counter() - t:.0f} s wall", file=sys.stderr, flush=True)


def table(variants: list[str]) -> None:
    """Per case: cycles, and |value - fixed point| per quantity for every variant; then the worst."""
    fx = _load("fixed")
    ds = {v: _load(v) for v in variants}
    names = [n for n in fx if all(n in d for d in ds.values())]
    hdr = "| case | fixed-point last d_rgf | " + " | ".join(
        f"{v} cycles | {v} dRGF | {v} dNMEP rel | {v} dair rel | {v} dMAP Pa" for v in variants) + " |"
    print(hdr)
    print("|---" * (2 + 5 * len(variants)) + "|")
    worst = {v: np.zeros(4) for v in variants}
    total = {v: np.zeros(4) for v in variants}
    cyc = {v: [] for v in variants}
    cpu = {v: [] for v in variants}
    for n in names:
        f = fx[n]
        row = [n, f"{f['last_d_rgf']:.1e}"]
        for v in variants:
            r = ds[v][n]
            dist = np.array([abs(r["rgf"] - f["rgf"]), abs(r["nmep_pa"] / f["nmep_pa"] - 1.0),
                             abs(r["airflow_kg_s"] / f["airflow_kg_s"] - 1.0), abs(r["map_pa"] - f["map_pa"])])
            worst[v] = np.maximum(worst[v], dist)
            total[v] += dist
            cyc[v].append(r["cycles"])
            cpu[v].append(r["cpu_s"])
            row += [f"{r['cycles']}{'' if r['converged'] else ' (not conv.)'}", f"{dist[0]:.1e}",
                    f"{dist[1]:.1e}", f"{dist[2]:.1e}", f"{dist[3]:.0f}"]
        print("| " + " | ".join(row) + " |")
    readme = [i for i, n in enumerate(names) if n in ("2", "6", "8", "14", "16", "23", "25")]
    base = _load("base")
    for v in variants:
        c = np.array(cyc[v], float)
        print(f"{v}: {len(names)} cases, cycles per point {c.mean():.2f} (README 7: {c[readme].mean():.2f}), "
              f"CPU s per point {np.mean(cpu[v]):.2f}; worst distance to the fixed point: RGF {worst[v][0]:.1e}, "
              f"NMEP {worst[v][1]:.1e} rel, airflow {worst[v][2]:.1e} rel, MAP {worst[v][3]:.0f} Pa")
        m = total[v] / len(names)
        print(f"  mean distance to the fixed point: RGF {m[0]:.3e}, NMEP {m[1]:.3e} rel, airflow {m[2]:.3e} rel, "
              f"MAP {m[3]:.2f} Pa; worst (full precision): {' / '.join(f'{x:.4g}' for x in worst[v])}")
        if v != "base" and all(n in base for n in names):
            print("  " + _against_base(ds[v], base, fx, names))


def _distance(r: dict, f: dict) -> np.ndarray:
    return np.array([abs(r["rgf"] - f["rgf"]), abs(r["nmep_pa"] / f["nmep_pa"] - 1.0),
                     abs(r["airflow_kg_s"] / f["airflow_kg_s"] - 1.0), abs(r["map_pa"] - f["map_pa"])])


def _against_base(d: dict, base: dict, fx: dict, names: list[str]) -> str:
    """Largest change against today's answer, and the cases further from the fixed point than
    today's (RGF beyond the reference's own last change; the others strictly)."""
    change = np.max([_distance(d[n], base[n]) for n in names], axis=0)
    further = {q: [] for q in ("RGF", "NMEP", "airflow", "MAP")}
    for n in names:
        dv, db = _distance(d[n], fx[n]), _distance(base[n], fx[n])
        slack = np.array([fx[n]["last_d_rgf"], 0.0, 0.0, 0.0])
        for q, worse in zip(further, dv > db + slack):
            if worse:
                further[q].append(n)
    return (f"max change against base: RGF {change[0]:.1e}, NMEP {change[1]:.1e} rel, airflow {change[2]:.1e} rel, "
            f"MAP {change[3]:.0f} Pa; further from the fixed point than base: "
            + "; ".join(f"{q} at {len(c)} cases {c}" for q, c in further.items()))


RGF_TOL, MASS_TOL, BAL_TOL, MAP_TOL, PEXH_TOL, MIN_CYCLES = 2e-4, 1e-3, 5e-4, 500.0, 500.0, 6


def _targets_ok(x: dict) -> bool:
    """The stop's target part, as MultiCylinderEngine._converged has it for the GM cases."""
    ok_pexh = abs(x["e_pexh_pa"]) <= PEXH_TOL or (x["pexh_floor"] > 0.0 and x["e_pexh_pa"] > 0.0)
    return abs(x["e_map_pa"]) <= MAP_TOL and abs(x["e_nmep_rel"]) <= 0.01 and ok_pexh


def _changes_ok(x: dict, k_bal: float = 1.0) -> bool:
    """The stop's cycle-to-cycle part (the balance tolerance scaled by k_bal)."""
    return ("d_rgf" in x and x["d_rgf"] <= RGF_TOL and x["d_mtrap_rel"] <= MASS_TOL
            and x["d_airflow_rel"] <= 5 * MASS_TOL and x["d_balance_rel"] <= k_bal * BAL_TOL)


def _remaining(h: list, i: int, q: str, rho_max: float = 0.9) -> float:
    """Estimated distance of cycle i's value of q to the fixed point, from a geometric tail:
    |last change| rho / (1 - rho), rho from the last two changes taken over two cycles (the
    throttle's alternating steps make single-cycle ratios swing), clipped to rho_max."""
    if i < 3:
        return math.inf
    x = [h[j]["rgf_true" if q == "rgf" else q] for j in (i - 3, i - 2, i - 1, i)]
    d1, d3 = abs(x[3] - x[2]), abs(x[1] - x[0])
    rho = min(rho_max, math.sqrt(abs(x[3] - x[1]) / max(abs(x[2] - x[0]), 1e-300))) if d3 > 0.0 else 0.0
    scale = 1.0 if q in ("rgf", "map_pa") else abs(x[3])
    return max(d1, 0.5 * abs(x[3] - x[1])) * rho / (1.0 - rho) / scale


def _tail_ok(h: list, i: int, k: float = 1.0, rho_max: float = 0.9) -> bool:
    """The estimated distance to the fixed point within the stop's own tolerances (x k): RGF
    rgf_tol, NMEP and airflow mass_tol_rel, MAP 0.02 map_tol."""
    return all(_remaining(h, i, q, rho_max) <= k * tol for q, tol in
               (("rgf", RGF_TOL), ("nmep_pa", MASS_TOL), ("airflow_kg_s", MASS_TOL), ("map_pa", 0.02 * MAP_TOL)))


def _tail_rule(k: float, rho_max: float = 0.9):
    return lambda h, i: _targets_ok(h[i]) and _tail_ok(h, i, k, rho_max)


STOP_RULES = {
    "today": lambda h, i: _targets_ok(h[i]) and _changes_ok(h[i]),
    "no balance test": lambda h, i: _targets_ok(h[i]) and _changes_ok(h[i], math.inf),
    "balance 2x": lambda h, i: _targets_ok(h[i]) and _changes_ok(h[i], 2.0),
    "balance 0.5x": lambda h, i: _targets_ok(h[i]) and _changes_ok(h[i], 0.5),
    "today and tail 2x": lambda h, i: _targets_ok(h[i]) and _changes_ok(h[i]) and _tail_ok(h, i, 2.0),
    **{f"tail {k}x": _tail_rule(k) for k in (0.5, 1, 2, 3, 4, 6, 8)},
    **{f"tail {k}x, rho_max {r}": _tail_rule(k, r) for k in (3, 4) for r in (0.8, 0.95)},
}


def stoprules(names: list[str]) -> None:
    """Each stop rule applied to the long_default histories (the loop does not read its stop, so
    the history up to any cycle is that of a run stopped there): cycles per point and the mean /
    worst distance of the stopped cycle to the fixed point. The rule "today" must reproduce
    default.json's stops and values exactly (checked)."""
    lg, fx, dflt = _load("long_default"), _load("fixed"), _load("default")
    names = [n for n in names if n in lg]
    readme = [j for j, n in enumerate(names) if n in ("2", "6", "8", "14", "16", "23", "25")]
    for rule, ok in STOP_RULES.items():
        cyc, dist = [], []
        for n in names:
            h = lg[n]["history"]
            i = next((i for i in range(len(h)) if i + 1 >= MIN_CYCLES and ok(h, i)), len(h) - 1)
            x, f = h[i], fx[n]
            r = {"rgf": x["rgf_true"], **{q: x[q] for q in QUANTITIES[1:]}}
            if rule == "today" and n in dflt:
                same = dflt[n]["cycles"] == i + 1 and all(r[q] == dflt[n][q] for q in QUANTITIES)
                if not same:
                    print(f"  check failed at case {n}: long history stopped by today's rule differs from default.json")
            cyc.append(i + 1)
            dist.append(_distance(r, f))
        c, dd = np.array(cyc, float), np.array(dist)
        m, w = dd.mean(axis=0), dd.max(axis=0)
        print(f"| {rule} | {c.mean():.2f} ({c[readme].mean():.2f}) | {m[0]:.3e} / {m[1]:.3e} / {m[2]:.3e} / "
              f"{m[3]:.2f} | {w[0]:.3e} / {w[1]:.3e} / {w[2]:.3e} / {w[3]:.1f} |")


def plot(variant: str, names: list[str], out: str) -> None:
    """Per cycle: MAP error, throttle area, plenum temperature and RGF change, one column per case."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, fx = _load(variant), _load("fixed")
    fig, axs = plt.subplots(4, len(names), figsize=(4 * len(names), 10), squeeze=False, sharex="col")
    for j, n in enumerate(names):
        h = d[n]["history"]
        c = [x["cycle"] for x in h]
        hf = fx.get(n, {}).get("history", [])
        axs[0, j].plot(c, [x["e_map_pa"] / 1e3 for x in h], "o-")
        axs[0, j].axhspan(-0.5, 0.5, color="0.9")
        axs[0, j].set_title(f"case {n} ({variant}, {d[n]['cycles']} cycles)")
        axs[0, j].set_ylabel("MAP - target (kPa)")
        axs[1, j].plot(c, [x["a_throttle_m2"] * 1e6 for x in h], "o-", label=variant)
        if hf:
            axs[1, j].axhline(hf[-1]["a_throttle_m2"] * 1e6, color="k", ls=":", label="fixed point")
            axs[2, j].axhline(hf[-1]["t_plenum_k"], color="k", ls=":")
        axs[1, j].set_ylabel("throttle area (mm^2)")
        axs[1, j].legend(fontsize=7)
        axs[2, j].plot(c, [x["t_plenum_k"] for x in h], "o-")
        axs[2, j].set_ylabel("plenum T (K)")
        dr = [x.get("d_rgf", np.nan) for x in h]
        db = [x.get("d_balance_rel", np.nan) for x in h]
        axs[3, j].semilogy(c, dr, "o-", label="d_rgf (tol 2e-4)")
        axs[3, j].semilogy(c, db, "s-", label="mass balance (tol 5e-4)")
        if n in fx:
            axs[3, j].semilogy(c, [abs(x["rgf"] - fx[n]["rgf"]) for x in h], "^-", label="|RGF - fixed point|")
        axs[3, j].axhline(2e-4, color="k", ls=":")
        axs[3, j].set_xlabel("cycle")
        axs[3, j].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"plot: {out}")


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    cases = list(load_cases("gm42_l6"))
    cmd, rest = argv[0], argv[1:]
    if cmd == "fixed":
        collect("base", rest or cases, fixed=True)
    elif cmd == "run":
        collect(rest[0], rest[1:] or cases, fixed=False)
    elif cmd == "long":
        collect(rest[0], rest[1:] or cases, fixed=False, long=True)
    elif cmd == "stoprule":
        stoprules(rest or cases)
    elif cmd == "table":
        table(rest)
    elif cmd == "plot":
        i = rest.index("--out")
        plot(rest[0], rest[1:i], rest[i + 1])
    else:
        raise SystemExit(__doc__)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
