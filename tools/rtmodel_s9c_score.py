#!/usr/bin/env python3
"""Session 9c (issue 11, the low-speed high-MAP neighbourhood): score real-time calibrations on the three
validation sets and apply the fixed decision rule (docs/rtmodel.md, "Session 9c"). Read-only; no test
file and no demo point is read.

    python tools/rtmodel_s9c_score.py SHIPPED.json CANDIDATE.json [...] [--json OUT.json]

Sets: seed 1501 (`gm42_l6_tc_validation_b.jsonl`, the primary), seed 1202 (`gm42_l6_tc_validation.jsonl`)
and seed 1805 (`gm42_l6_tc_validation_c.jsonl`, random in grids/gm42_l6_low_speed_high_map.yaml). Per set:
the loss (RMS over all counted points, a flagged point counted as 1.5 % RGF, as the fit and
`rgf rtmodel report` compute it), in range / counted, in-range rms, bias and worst, by MAP bin and in the
neighbourhood (1200-1500 rpm, intake 20-46, exhaust 50-75 deg). The rule: a candidate wins over the first
calibration if its loss is lower on 1501, not worse by more than 0.02 (% RGF) on 1202, lower on
validation_c, and its in-range count summed over the three sets is not lower; among winners the lowest
1501 loss.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.domain import flagged_loss
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel

MAPS = config_dir() / "calibration" / "maps"
SETS = {"1501": MAPS / "gm42_l6_tc_validation_b.jsonl", "1202": MAPS / "gm42_l6_tc_validation.jsonl",
        "c": MAPS / "gm42_l6_tc_validation_c.jsonl"}
MAP_BINS_BAR = (0.30, 0.50, 0.70, 0.85, 0.92, 1.00)
TOL_1202_PCT = 0.02


def _stats(e: np.ndarray) -> dict:
    """n, rms, bias and signed worst of an error array (fractions in, % RGF out)."""
    if e.size == 0:
        return {"n": 0}
    return {"n": int(e.size), "rms": float(100 * np.sqrt(np.mean(e**2))), "bias": float(100 * np.mean(e)),
            "worst": float(100 * e[np.argmax(np.abs(e))])}


def in_pocket(d) -> np.ndarray:
    """The neighbourhood of session 9b: 1200-1500 rpm, intake 20-46 deg, exhaust 50-75 deg."""
    return ((d.rpm > 1200) & (d.rpm < 1500) & (d.intake_phase_deg > 20) & (d.intake_phase_deg < 46)
            & (d.exhaust_phase_deg > 50) & (d.exhaust_phase_deg < 75))


def score_set(m: RtModel, d) -> dict:
    """Loss, coverage and in-range figures of one calibration on one data set, overall and per MAP bin."""
    ev = evaluate_on(m, d)
    ok, e = ev["ok"], ev["err"]
    pmap = d.p_int_pa / 1e5
    bins = []
    for lo, hi in zip(MAP_BINS_BAR[:-1], MAP_BINS_BAR[1:]):
        sel = (pmap >= lo) & (pmap < hi)
        bins.append({"lo": lo, "hi": hi, "n": int(sel.sum()), "n_in_range": int((sel & ok).sum()),
                     "loss": float(100 * flagged_loss(e[sel], ok[sel])) if sel.any() else None,
                     "in_range": _stats(e[sel & ok])})
    pk = in_pocket(d)
    return {"n": len(d), "n_in_range": int(ok.sum()), "loss": float(100 * flagged_loss(e, ok)),
            "in_range": _stats(e[ok]), "by_map_bar": bins,
            "pocket": {"n": int(pk.sum()), "n_in_range": int((pk & ok).sum()), "in_range": _stats(e[pk & ok])}}


def score(cal: str, sets: dict) -> dict:
    """Every set's figures for the calibration at ``cal``."""
    m = RtModel.load(cal)
    return {"file": cal, "calibration": m.calibration_id, "sets": {k: score_set(m, d) for k, d in sets.items()}}


def wins(base: dict, cand: dict) -> tuple[bool, list[str]]:
    """The fixed decision rule of session 9c; the reasons it fails (empty: it wins)."""
    b, c = base["sets"], cand["sets"]
    why = []
    if not c["1501"]["loss"] < b["1501"]["loss"]:
        why.append("1501 loss not lower")
    if c["1202"]["loss"] > b["1202"]["loss"] + TOL_1202_PCT:
        why.append("1202 loss worse by more than 0.02")
    if not c["c"]["loss"] < b["c"]["loss"]:
        why.append("validation_c loss not lower")
    if sum(c[k]["n_in_range"] for k in c) < sum(b[k]["n_in_range"] for k in b):
        why.append("in-range count over the three sets lower")
    return not why, why


def list_points(m: RtModel, d) -> list[str]:
    """Validation-c points in the neighbourhood or at 1200-1500 rpm above 0.9 bar, by MAP: inputs, truth, error."""
    ev = evaluate_on(m, d)
    pk = in_pocket(d)
    sel = pk | ((d.p_int_pa > 0.9e5) & (d.rpm > 1200) & (d.rpm < 1500))
    lines = []
    for i in np.argsort(d.p_int_pa):
        if sel[i]:
            lines.append(f"  {d.rpm[i]:6.0f} rpm {d.intake_phase_deg[i]:5.1f}/{d.exhaust_phase_deg[i]:5.1f} deg "
                         f"MAP {d.p_int_pa[i] / 1e5:.3f} P_exh {d.p_exh_pa[i] / 1e5:.3f} true {100 * d.rgf[i]:5.2f} "
                         f"err {100 * ev['err'][i]:+.2f} {'in range' if ev['ok'][i] else 'flagged'}"
                         f"{' (neighbourhood)' if pk[i] else ''}")
    return lines


def _line(name: str, s: dict) -> str:
    r = s["in_range"]
    txt = "" if r["n"] == 0 else f" rms {r['rms']:.3f} bias {r['bias']:+.2f} worst {r['worst']:+.2f}"
    return f"  {name:5s} loss {s['loss']:.3f} in range {s['n_in_range']}/{s['n']}{txt}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("calibrations", nargs="+", help="the shipped calibration first, then the candidates")
    ap.add_argument("--json", default=None)
    ap.add_argument("--list", action="store_true", help="list validation-c points near the neighbourhood")
    a = ap.parse_args()
    sets = {k: _load_data([str(p)], positive_work=True)[1] for k, p in SETS.items()}
    if a.list:
        for c in a.calibrations:
            m = RtModel.load(c)
            print(f"== {m.calibration_id}\n" + "\n".join(list_points(m, sets["c"])))
        return 0
    res = [score(c, sets) for c in a.calibrations]
    for r in res:
        print(f"== {r['calibration']} ({r['file']}); in range over the three sets "
              f"{sum(s['n_in_range'] for s in r['sets'].values())}")
        for k, s in r["sets"].items():
            print(_line(k, s))
            for b in s["by_map_bar"]:
                ir = b["in_range"]
                txt = "" if ir["n"] == 0 else f" rms {ir['rms']:.2f} mean {ir['bias']:+.2f}"
                loss = "" if b["loss"] is None else f" loss {b['loss']:.2f}"
                print(f"     MAP [{b['lo']:.2f}, {b['hi']:.2f}): {b['n_in_range']}/{b['n']}{loss}{txt}")
            p = s["pocket"]
            pr = p["in_range"]
            txt = "" if pr["n"] == 0 else f" rms {pr['rms']:.2f} mean {pr['bias']:+.2f}"
            print(f"     neighbourhood: {p['n_in_range']}/{p['n']}{txt}")
    base = res[0]
    winners = []
    for r in res[1:]:
        ok, why = wins(base, r)
        r["wins"], r["fails"] = ok, why
        print(f"{r['calibration']}: {'wins' if ok else 'does not win: ' + '; '.join(why)}")
        if ok:
            winners.append(r)
    choice = min(winners, key=lambda r: r["sets"]["1501"]["loss"])["calibration"] if winners else None
    print(f"decision: {choice or 'keep the shipped ' + base['calibration']}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"results": res, "choice": choice}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
