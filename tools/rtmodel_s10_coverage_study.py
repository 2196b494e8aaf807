#!/usr/bin/env python3
"""Session 10 (issue 11 item 1, coverage of the high-RGF / large-overlap corner): candidate calibrations
that fit the correction table (and optionally the smooth stage) to points above the shipped 0.5 cutoff,
scored on the three validation sets by the rule of docs/results/rtmodel_s10/RULE.md. No test file is read.

    python tools/rtmodel_s10_coverage_study.py --cands 0.5:0.5 0.5:0.7 ... [--json OUT.json] [--save-dir DIR]

A candidate ``CS:CC`` is the shipped design (`split_quad` / `flow` / ridge 1e-8 / 150-rpm kernel, correction
9 x 13 x 15 on A0+A1+A2 smoothing 0.1) with the smooth stage fitted to points with true RGF <= CS and the
correction table to points with true RGF <= CC; the domain limit is built from the points up to CC and the
output limit (none, 0.5 or CC) and the domain rule are chosen on seed 1501 (as the fit's final step does).
``0.5:0.5`` is the shipped calibration's recipe (its id is printed to check).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.correction import CorrectionSpec, fit_correction
from residual_estimator_ros.rtmodel.domain import FLOOR_RGF_CANDIDATES, FLAG_PENALTY_RGF, choose_rule
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.report import valve_overlap_deg
from residual_estimator_ros.rtmodel.smooth import SPECS, LocalSpeed, fit_smooth, tabulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rtmodel_highmap_study import save_model, write_json
from rtmodel_highmap_study import setup as _highmap_setup

MAPS = config_dir() / "calibration" / "maps"
VALIDATION = {"1501": MAPS / "gm42_l6_tc_validation_b.jsonl", "1202": MAPS / "gm42_l6_tc_validation.jsonl",
              "1805": MAPS / "gm42_l6_tc_validation_c.jsonl"}
BANDWIDTH_RPM = 150.0
CORRECTION = CorrectionSpec(9, 13, 15, smooth=0.1, coefficients=(0, 1, 2))
OVERLAP_BINS_DEG = ((-1e9, 60.0), (60.0, 100.0), (100.0, 140.0), (140.0, 180.0), (180.0, 1e9))


def setup():
    """Grid, valve gear, tabulation axes, all fit points (positive work) and the three validation sets."""
    return _highmap_setup(VALIDATION, cut=None)


def candidate(gear, axes, data, val_choice, cut_smooth: float, cut_corr: float,
              floor_rgfs: tuple[float | None, ...] = FLOOR_RGF_CANDIDATES):
    """The calibration of one candidate (see the module docstring) and its domain comparison
    (``floor_rgfs``: the MAP-floor relaxations ranked on ``val_choice``)."""
    d_s = data.subset(data.rgf <= cut_smooth)
    d_c = data.subset(data.rgf <= cut_corr)
    spec = dataclasses.replace(SPECS["split_quad"], ridge=1e-8)
    sf = fit_smooth(d_s, "flow", spec, gear, local=LocalSpeed(tuple(axes[0]), BANDWIDTH_RPM))
    m0 = tabulate(sf, gear, d_c, *axes)
    m1 = fit_correction(m0, d_c, CORRECTION)
    rmaxes = tuple(dict.fromkeys((None, 0.5, float(cut_corr))))
    return choose_rule(m1, gear, d_c, val_choice, rgf_maxes=rmaxes, floor_rgfs=floor_rgfs)


def figures(model, v, engine) -> dict:
    """Loss, coverage, in-range rms / bias / worst of one set, and the same by valve-overlap bin (% RGF)."""
    ev = evaluate_on(model, v)
    ok, e = ev["ok"], 100 * ev["err"]
    ov = valve_overlap_deg(engine, v.intake_phase_deg, v.exhaust_phase_deg)
    out = _stats(ok, e)
    out["err"], out["ok"], out["rgf"] = e.tolist(), ok.tolist(), (100 * v.rgf).tolist()
    out["by_overlap"] = {f"{lo:g}-{hi:g}": _stats(ok[(ov >= lo) & (ov < hi)], e[(ov >= lo) & (ov < hi)])
                         for lo, hi in OVERLAP_BINS_DEG}
    hi_rgf = v.rgf > 0.45
    out["true_rgf_above_45"] = _stats(ok[hi_rgf], e[hi_rgf])
    return out


def _stats(ok: np.ndarray, e: np.ndarray) -> dict:
    pen = np.where(ok, e, 100 * FLAG_PENALTY_RGF)
    ei = e[ok]
    return {"n": int(ok.size), "n_in_range": int(ok.sum()),
            "loss": float(np.sqrt(np.mean(pen ** 2))) if ok.size else float("nan"),
            "rms": float(np.sqrt(np.mean(ei ** 2))) if ei.size else float("nan"),
            "bias": float(np.mean(ei)) if ei.size else float("nan"),
            "worst": float(ei[np.argmax(np.abs(ei))]) if ei.size else float("nan")}


def pooled(per_set: dict) -> dict:
    """The rule's pooled figures over the three sets."""
    ok = np.concatenate([np.asarray(r["ok"]) for r in per_set.values()])
    e = np.concatenate([np.asarray(r["err"]) for r in per_set.values()])
    return _stats(ok, e)


def wins(c: dict, s: dict) -> tuple[bool, list[str]]:
    """docs/results/rtmodel_s10/RULE.md: does candidate ``c`` beat the shipped ``s`` (figures of ``score``)?"""
    why = []
    pc, ps = c["pooled"], s["pooled"]
    ok1 = pc["n_in_range"] >= ps["n_in_range"] + 6 and all(
        c[k]["n_in_range"] >= s[k]["n_in_range"] - 1 for k in VALIDATION)
    ok2 = pc["rms"] <= ps["rms"] + 0.03 and all(c[k]["rms"] <= s[k]["rms"] + 0.08 for k in VALIDATION)
    ok3 = abs(pc["worst"]) <= abs(ps["worst"]) + 0.20
    ok4 = pc["loss"] < ps["loss"]
    for flag, name in ((ok1, "1 coverage"), (ok2, "2 rms"), (ok3, "3 worst"), (ok4, "4 loss")):
        if not flag:
            why.append(name)
    return not why, why


def score(label: str, model, vals, engine, rule: str) -> dict:
    """Every figure of one calibration; printed in one line per set."""
    out = {"label": label, "calibration_id": model.calibration_id, "rule": rule}
    for k, v in vals.items():
        out[k] = figures(model, v, engine)
    out["pooled"] = pooled({k: out[k] for k in vals})
    parts = [f"{k}: loss {r['loss']:.3f} in {r['n_in_range']}/{r['n']} rms {r['rms']:.3f} worst {r['worst']:+.2f}"
             for k, r in ((k, out[k]) for k in (*vals, "pooled"))]
    print(f"{label:10s} {model.calibration_id} | {rule} | " + " | ".join(parts), flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cands", nargs="+", default=["0.5:0.5"], help="CS:CC cutoffs of the smooth / correction fit")
    ap.add_argument("--shipped", default=str(config_dir() / "calibration" / "gm42_l6_demo.json"))
    ap.add_argument("--floor-rgfs", nargs="+", default=None,
                    help="MAP-floor relaxations ranked on seed 1501 (none, or fractions; default none 0.3)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--save-dir", default=None)
    a = ap.parse_args()
    from residual_estimator_ros.rtmodel.model import RtModel

    _grid, gear, axes, data, vals = setup()
    shipped = RtModel.load(a.shipped)
    res = {"shipped": score("shipped", shipped, vals, shipped.engine,
                            shipped.provenance.get("domain_comparison", {}).get("chosen", "?"))}
    for c in a.cands:
        cs, cc = (float(x) for x in c.split(":"))
        fr = FLOOR_RGF_CANDIDATES if a.floor_rgfs is None else tuple(
            None if x == "none" else float(x) for x in a.floor_rgfs)
        mm, dc = candidate(gear, axes, data, vals["1501"], cs, cc, fr)
        r = score(c, mm, vals, mm.engine, dc["chosen"])
        r["wins"], r["fails"] = wins(r, res["shipped"])
        print(f"   -> {'WINS' if r['wins'] else 'fails ' + ', '.join(r['fails'])}", flush=True)
        res[c if a.floor_rgfs is None else f"{c}/floor {' '.join(a.floor_rgfs)}"] = r
        save_model(mm, a.save_dir, f"cand_{cs:g}_{cc:g}")
    write_json(a.json, res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
