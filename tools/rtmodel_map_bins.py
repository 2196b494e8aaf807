#!/usr/bin/env python3
"""Error of a real-time calibration by MAP bin (and speed, valve overlap, MAP x overlap) on the validation
sets and on its own fit points (docs/rtmodel.md, "Session 9b: high MAP"). Read-only; no test set is read.

    python tools/rtmodel_map_bins.py [--calibration CAL.json ...] [--json OUT.json]

Sets: validation seed 1501 (`gm42_l6_tc_validation_b.jsonl`, the primary), seed 1202
(`gm42_l6_tc_validation.jsonl`) and the fit maps (`gm42_l6_tc_fit*.jsonl`, points with true RGF up to
the calibration's fitted cutoff: the in-sample residuals). Errors are model - true, % RGF; "in range"
rows use the points the calibration does not flag, "raw" rows every counted point at the same inputs
with no domain or output limit (what the tabulated form itself reads).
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
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.report import valve_overlap_deg

MAPS = config_dir() / "calibration" / "maps"
SETS = {"val_1501": [MAPS / "gm42_l6_tc_validation_b.jsonl"], "val_1202": [MAPS / "gm42_l6_tc_validation.jsonl"],
        "fit": sorted(MAPS.glob("gm42_l6_tc_fit*.jsonl"))}
MAP_BINS_BAR = (0.30, 0.50, 0.70, 0.85, 0.92, 1.00)
RPM_BINS = (1000, 1500, 2000, 2500, 3001)
OVERLAP_BINS = (0, 60, 100, 140, 180, 400)
PR_BINS = (0.0, 0.5, 0.7, 0.85, 0.9, 0.95, 1.0)  # P_int / P_exh
DP_BINS_KPA = (0.0, 5.0, 10.0, 15.0, 25.0, 40.0, 80.0)  # P_exh - P_int


def raw_model(m: RtModel) -> RtModel:
    """The calibration's tables with no domain limit and no output limit."""
    return m.tables_only()


def stats(e: np.ndarray) -> dict:
    """n, rms, mean and worst (signed) of an error array, % RGF."""
    if e.size == 0:
        return {"n": 0}
    return {"n": int(e.size), "rms": float(100 * np.sqrt(np.mean(e**2))), "mean": float(100 * np.mean(e)),
            "worst": float(100 * e[np.argmax(np.abs(e))])}


def binned(x: np.ndarray, edges, err: np.ndarray, ok: np.ndarray) -> list[dict]:
    """Rows per bin of x: counted, in range, in-range stats, raw (unflagged) stats."""
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (x >= lo) & (x < hi)
        rows.append({"lo": lo, "hi": hi, "n": int(sel.sum()), "n_in_range": int((sel & ok).sum()),
                     "in_range": stats(err[sel & ok]), "raw": stats(err[sel])})
    return rows


def analyse(cal: str) -> dict:
    """Per set: MAP, speed, overlap and MAP x overlap bins for the calibration at ``cal``."""
    m = RtModel.load(cal)
    cut = m.provenance.get("max_rgf")
    raw = raw_model(m)
    out = {"calibration": m.calibration_id, "sets": {}}
    for name, paths in SETS.items():
        d = _load_data([str(p) for p in paths], positive_work=True)[1]
        if name == "fit" and cut is not None:
            d = d.subset(d.rgf <= cut)
        ev, evr = evaluate_on(m, d), evaluate_on(raw, d)
        ok = ev["ok"] if name != "fit" else np.ones(len(d), bool)
        err = ev["err"] if name != "fit" else evr["err"]
        pmap = d.p_int_pa / 1e5
        ov = valve_overlap_deg(m.engine, d.intake_phase_deg, d.exhaust_phase_deg)
        hi = pmap >= 0.85
        out["sets"][name] = {
            "n": len(d), "n_in_range": int(ok.sum()), "in_range": stats(err[ok]),
            "by_map_bar": binned(pmap, MAP_BINS_BAR, err, ok),
            "by_rpm": binned(d.rpm, RPM_BINS, err, ok),
            "by_overlap_deg": binned(ov, OVERLAP_BINS, err, ok),
            "map_ge_0.85_by_overlap_deg": binned(ov[hi], OVERLAP_BINS, err[hi], ok[hi]),
            "map_ge_0.85_by_rpm": binned(d.rpm[hi], RPM_BINS, err[hi], ok[hi]),
            "map_lt_0.85_by_overlap_deg": binned(ov[~hi], OVERLAP_BINS, err[~hi], ok[~hi]),
            "by_pressure_ratio": binned(d.p_int_pa / d.p_exh_pa, PR_BINS, err, ok),
            "by_dp_kpa": binned((d.p_exh_pa - d.p_int_pa) / 1e3, DP_BINS_KPA, err, ok),
            "map_ge_0.85_by_rgf": binned(100 * d.rgf[hi], (0, 10, 15, 20, 25, 35, 50, 100), err[hi], ok[hi]),
        }
    return out


def fmt(rows: list[dict], key: str) -> list[str]:
    lines = []
    for r in rows:
        s = r[key]
        txt = "" if s["n"] == 0 else f"rms {s['rms']:5.2f} mean {s['mean']:+5.2f} worst {s['worst']:+6.2f}"
        lines.append(f"    [{r['lo']:g}, {r['hi']:g}): n {r['n']:3d} in range {r['n_in_range']:3d}  {txt}")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", nargs="*", default=[str(config_dir() / "calibration" / "gm42_l6_demo.json")])
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    res = [analyse(c) for c in a.calibration]
    for r in res:
        print(f"== {r['calibration']}")
        for name, s in r["sets"].items():
            key = "raw" if name == "fit" else "in_range"
            rms = s["in_range"].get("rms", 0)
            print(f"  {name}: {s['n']} counted, {s['n_in_range']} in range, {key} rms {rms:.3f}")
            for part in ("by_map_bar", "by_pressure_ratio", "by_dp_kpa", "by_rpm", "by_overlap_deg",
                         "map_ge_0.85_by_overlap_deg", "map_ge_0.85_by_rpm", "map_lt_0.85_by_overlap_deg",
                         "map_ge_0.85_by_rgf"):
                print(f"   {part} ({key}):")
                print("\n".join(fmt(s[part], key)))
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(res if len(res) > 1 else res[0], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
