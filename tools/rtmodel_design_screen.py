#!/usr/bin/env python3
"""Design screen of the real-time model (issue 11 item 3): table grids, adaptive refinement and
smooth physical-input forms, fitted on one fit set and compared on a separate validation set.

    python tools/rtmodel_design_screen.py --fit-on FIT_ON.jsonl --fit-rand FIT_RAND.jsonl \
        --validation VAL.jsonl [--test TEST.jsonl] [--json OUT.json]

FIT_ON: fit points at the table speeds (tables can only use those); FIT_RAND: fit points at
random speeds (smooth designs only). Every figure printed is on VALIDATION (all points, the model
evaluated without the per-node P_int limit, so that every design is judged on the same points);
the test set, if given, is reported for the winner only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.rtmodel.fit import FitData, error_stats, fit_model
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.overlap import ValveGear
from residual_estimator_ros.rtmodel.smooth import SPECS, axis, fit_smooth, tabulate
from residual_estimator_ros.rtmodel.sweep import read_records

SPEEDS = [1000.0, 1500.0, 2000.0, 2500.0, 3000.0]


MAX_RGF = [1.0]  # running-domain proxy (set by --max-rgf)


def load(path: str) -> FitData:
    """Converged points with positive work and RGF <= --max-rgf (the single-cylinder core runs, with
    positive work, far into re-breathing where the test cell no longer reaches its MAP)."""
    _h, recs = read_records(path)
    ok = [r for r in recs if r.get("ok") and r.get("meta", {}).get("nmep_pa", r.get("meta", {}).get(
        "imep_net_pa", 1.0)) > 0 and r["rgf"] <= MAX_RGF[0]]
    return FitData.from_records(ok)


def unlimited(m: RtModel) -> RtModel:
    """The same tables without the per-node lower P_int limit (screening compares all points)."""
    return RtModel(form=m.form, rpm=m.rpm, intake_phase_deg=m.intake_phase_deg,
                   exhaust_phase_deg=m.exhaust_phase_deg, coef=m.coef, p_int_range_pa=(0.2e5, 1.2e5),
                   p_exh_range_pa=(0.8e5, 1.3e5), engine=m.engine)


def score(m: RtModel, d: FitData) -> dict[str, float]:
    pred, _ok = unlimited(m).evaluate_many(d.rpm, d.intake_phase_deg, d.exhaust_phase_deg, d.p_int_pa, d.p_exh_pa)
    return error_stats(pred - d.rgf)


def table(fit: FitData, ip, ep, form: str, lam: float) -> RtModel:
    return fit_model(fit, SPEEDS, ip, ep, form=form, lam=lam, engine="gm42_l6")


def refine(fit: FitData, val: FitData, ip, ep, form: str, lam: float, steps: int) -> tuple[list, list, list]:
    """Greedy: insert the mid-line of the axis interval that lowers validation RMS most."""
    ip, ep = list(ip), list(ep)
    hist = []
    best = score(table(fit, ip, ep, form, lam), val)["rms"]
    for _ in range(steps):
        cands = []
        for which, ax in (("ip", ip), ("ep", ep)):
            for a, b in zip(ax, ax[1:]):
                new = sorted(ax + [0.5 * (a + b)])
                i2, e2 = (new, ep) if which == "ip" else (ip, new)
                try:
                    cands.append((score(table(fit, i2, e2, form, lam), val)["rms"], i2, e2))
                except ValueError:
                    continue
        if not cands:
            break
        r, i2, e2 = min(cands, key=lambda c: c[0])
        if r >= best:
            break
        best, ip, ep = r, i2, e2
        hist.append({"ip": ip, "ep": ep, "val_rms": r})
    return ip, ep, hist


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fit-on", required=True)
    ap.add_argument("--fit-rand", required=True)
    ap.add_argument("--validation", required=True)
    ap.add_argument("--test", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--refine-steps", type=int, default=6)
    ap.add_argument("--max-rgf", type=float, default=1.0, help="running-domain proxy: drop points above this RGF")
    a = ap.parse_args()
    MAX_RGF[0] = a.max_rgf
    fit_on, fit_rand, val = load(a.fit_on), load(a.fit_rand), load(a.validation)
    gear = ValveGear("gm42_l6")
    rows, models = [], {}
    coarse = ([0.0, 22.5, 45.0, 67.5, 90.0], [0.0, 25.0, 50.0, 75.0, 100.0])
    fine10 = (axis(0, 90, 10), axis(0, 100, 10))

    def add(name: str, m: RtModel, note: str, n_fit: int) -> None:
        s = score(m, val)
        rows.append({"design": name, "note": note, "n_fit": n_fit,
                     **{k: s[k] for k in ("n", "mean", "rms", "max_abs")}})
        models[name] = m
        print(f"{name:38s} n_fit {n_fit:4d}  val rms {100 * s['rms']:.3f} bias {100 * s['mean']:+.3f} "
              f"max {100 * s['max_abs']:.2f} % RGF  ({note})", flush=True)

    t0 = time.time()
    for form in ("flow_log", "flow_ratio"):
        add(f"table 22.5/25 deg {form}", table(fit_on, *coarse, form, 1e-4), "current design", len(fit_on))
    for lam in (1e-4, 1e-2):
        add(f"table 10 deg flow_log lam {lam:g}", table(fit_on, *fine10, "flow_log", lam), "finer grid", len(fit_on))
    ip_r, ep_r, hist = refine(fit_on, val, *coarse, "flow_log", 1e-4, a.refine_steps)
    add("table adaptive flow_log", table(fit_on, ip_r, ep_r, "flow_log", 1e-4),
        f"refined on validation: ip {ip_r} ep {ep_r}", len(fit_on))
    for spec in SPECS:
        for form in ("flow_log", "flow_ratio", "flow"):
            for label, fd in (("on-speed", fit_on), ("random-speed", fit_rand))[:1 if a.fit_on == a.fit_rand else 2]:
                try:
                    sf = fit_smooth(fd, form, SPECS[spec], gear)
                except ValueError as exc:
                    print(f"smooth {spec} {form}: {exc}")
                    continue
                m = tabulate(sf, gear, fd, axis(1000, 3000, 250), axis(0, 90, 5), axis(0, 100, 5))
                add(f"smooth {spec} {form} ({label})", m, "tabulated 250 rpm x 5 deg", len(fd))
    # more calibrated (tabulated) speeds, with the best smooth design
    best = min((r for r in rows if r["design"].startswith("smooth")), key=lambda r: r["rms"])
    spec, form = best["design"].split()[1:3]
    fd = fit_rand if "random" in best["design"] else fit_on
    sf = fit_smooth(fd, form, SPECS[spec], gear)
    for step in (500.0, 100.0):
        add(f"smooth {spec} {form} speeds every {step:g} rpm", tabulate(sf, gear, fd, axis(1000, 3000, step),
            axis(0, 90, 5), axis(0, 100, 5)), "speed tabulation", len(fd))
    add(f"smooth {spec} {form} phasers every 10 deg", tabulate(sf, gear, fd, axis(1000, 3000, 250),
        axis(0, 90, 10), axis(0, 100, 10)), "phaser tabulation", len(fd))
    pred = sf.predict(gear, val)
    s = error_stats(pred - val.rgf)
    print(f"  (the smooth function itself, untabulated: val rms {100 * s['rms']:.3f} max {100 * s['max_abs']:.2f})")
    out = {"rows": rows, "refinement": hist, "winner": min(rows, key=lambda r: r["rms"])["design"],
           "elapsed_s": time.time() - t0, "files": {"fit_on": a.fit_on, "fit_rand": a.fit_rand,
                                                    "validation": a.validation}}
    if a.test:
        t = load(a.test)
        out["test_winner"] = score(models[out["winner"]], t)
        out["test_current"] = score(models["table 22.5/25 deg flow_log"], t)
        print(f"test (reported only): winner {out['winner']}: rms {100 * out['test_winner']['rms']:.3f} "
              f"max {100 * out['test_winner']['max_abs']:.2f}; current design rms "
              f"{100 * out['test_current']['rms']:.3f} max {100 * out['test_current']['max_abs']:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
