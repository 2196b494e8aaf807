"""Why a real-time calibration flags the points it flags, and where the in-range errors are (issue 11).

For every counted point of a map file (converged with positive NMEP, as ``rgf rtmodel report``
counts them) this prints which rule flags it, in the order the model applies them:

* ``box``: speed, a phaser, P_int or P_exh outside the calibrated range (``below/above range``);
* ``unsupported``: no fit point near these speed and phasers (the node's P_int limit is its upper
  bound, ``OUTSIDE_MAPPED``);
* ``map_floor``: P_int below the lowest mapped P_int of the neighbourhood;
* ``rgf_max``: the model's own RGF above the output limit;

and where it is (valve overlap, phasers, MAP, speed, true RGF), with the model's error **without**
any limit (the raw tabulated form at the same inputs, no domain limit, no output limit): a flag
"pays" when that error is larger than the 1.5 % RGF a flagged point costs in the loss. In-range
points off by more than ``--off`` are listed too. Read-only: it maps nothing.

    .venv/bin/python tools/rtmodel_coverage_diagnosis.py --calibration config/calibration/gm42_l6_demo.json \
        --maps config/calibration/maps/gm42_l6_tc_validation_b.jsonl --json /tmp/diag.json
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from residual_estimator_ros.rtmodel.fit import FitData
from residual_estimator_ros.rtmodel.model import OUTSIDE_MAPPED, RGF_LIMITED, RtModel
from residual_estimator_ros.rtmodel.report import valve_overlap_deg
from residual_estimator_ros.rtmodel.sweep import counted_records, read_records

FLAG_COST_PCT = 1.5  # a flagged point's cost in the fit's loss, % RGF


@dataclass
class PointDiagnosis:
    """One counted point: where it is, what the model says, which rule flags it (``in_range`` if none)."""

    rpm: float
    intake_deg: float
    exhaust_deg: float
    overlap_deg: float
    map_kpa: float
    p_exh_kpa: float
    true_rgf_pct: float
    model_rgf_pct: float
    error_pct: float          # model as shipped - true (the value it publishes, flagged or not)
    raw_error_pct: float      # the tabulated form with no domain and no output limit - true
    rule: str                 # first rule that flags it: box, unsupported, map_floor, rgf_max; or in_range
    all_rules: list[str]
    floor_kpa: float | None   # the P_int limit it was raised to (map_floor / unsupported)


def unlimited(model: RtModel) -> RtModel:
    """The same tables with no per-node P_int limit and no output limit (the raw tabulated form)."""
    return model.tables_only()


def rule_of(clamp) -> str:
    """The diagnosis category of one clamp entry."""
    if clamp.name == RGF_LIMITED:
        return "rgf_max"
    if clamp.name == "intake_pressure_pa" and clamp.reason == OUTSIDE_MAPPED:
        return "unsupported"
    if clamp.name == "intake_pressure_pa" and clamp.reason.startswith("below the mapped"):
        return "map_floor"
    return "box"


ORDER = ("box", "unsupported", "map_floor", "rgf_max")


def diagnose(model: RtModel, pts: FitData) -> list[PointDiagnosis]:
    """A diagnosis of every point (see the module docstring)."""
    raw = unlimited(model)
    ov = valve_overlap_deg(model.engine, pts.intake_phase_deg, pts.exhaust_phase_deg)
    out = []
    for n in range(len(pts)):
        x = (pts.rpm[n], pts.intake_phase_deg[n], pts.exhaust_phase_deg[n], pts.p_int_pa[n], pts.p_exh_pa[n])
        rgf, ok = model.evaluate(*x)
        rgf_raw, _ = raw.evaluate(*x)
        clamps, _used = model.clamps(*x)
        rules = sorted({rule_of(c) for c in clamps}, key=ORDER.index)
        floor = [c.clamped_to for c in clamps if c.name == "intake_pressure_pa" and rule_of(c) != "box"]
        out.append(PointDiagnosis(
            float(x[0]), float(x[1]), float(x[2]), float(ov[n]), x[3] / 1e3, x[4] / 1e3, 100 * pts.rgf[n],
            100 * rgf, 100 * (rgf - pts.rgf[n]), 100 * (rgf_raw - pts.rgf[n]),
            rules[0] if rules else "in_range", rules, floor[0] / 1e3 if floor else None))
    return out


def summary(rows: list[PointDiagnosis], off_pct: float) -> dict:
    """Counts by rule, the share of flags that pay, and the in-range points off by more than off_pct."""
    by_rule = {}
    for r in ORDER + ("in_range",):
        sel = [d for d in rows if d.rule == r]
        raw = np.array([abs(d.raw_error_pct) for d in sel])
        by_rule[r] = {"n": len(sel), "flag_pays": int(np.sum(raw > FLAG_COST_PCT)) if r != "in_range" else None,
                      "overlap_deg": [float(min((d.overlap_deg for d in sel), default=np.nan)),
                                      float(max((d.overlap_deg for d in sel), default=np.nan))],
                      "true_rgf_pct": [float(min((d.true_rgf_pct for d in sel), default=np.nan)),
                                       float(max((d.true_rgf_pct for d in sel), default=np.nan))]}
    off = [asdict(d) for d in rows if d.rule == "in_range" and abs(d.error_pct) > off_pct]
    return {"n": len(rows), "by_rule": by_rule, "in_range_off": off}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", required=True, help="calibration JSON")
    ap.add_argument("--maps", nargs="+", required=True, help="map files (JSON lines) to diagnose")
    ap.add_argument("--off", type=float, default=1.0, help="list in-range points off by more than this, %% RGF")
    ap.add_argument("--json", help="write every point's diagnosis and the summary here")
    args = ap.parse_args()
    model = RtModel.load(args.calibration)
    out = {"calibration_id": model.calibration_id, "sets": {}}
    for path in args.maps:
        _h, recs = read_records(Path(path))
        rows = diagnose(model, FitData.from_records(counted_records(recs)))
        s = summary(rows, args.off)
        out["sets"][Path(path).stem] = {"summary": s, "points": [asdict(d) for d in rows]}
        print(f"== {Path(path).stem}: {s['n']} counted ({model.calibration_id})")
        for r, v in s["by_rule"].items():
            pays = "" if v["flag_pays"] is None else f", raw |error| > {FLAG_COST_PCT} at {v['flag_pays']}"
            print(f"  {r:12s} {v['n']:3d}{pays}; overlap {v['overlap_deg'][0]:.0f}-{v['overlap_deg'][1]:.0f} deg, "
                  f"true RGF {v['true_rgf_pct'][0]:.1f}-{v['true_rgf_pct'][1]:.1f} %")
        print("  rule        rpm   in/ex deg  overlap  MAP kPa  true %  model %  err %  raw err %  floor kPa")
        for d in sorted(rows, key=lambda d: (ORDER + ("in_range",)).index(d.rule)):
            if d.rule == "in_range" and abs(d.error_pct) <= args.off:
                continue
            fl = "" if d.floor_kpa is None else f"{d.floor_kpa:.1f}"
            print(f"  {d.rule:10s} {d.rpm:5.0f} {d.intake_deg:5.1f}/{d.exhaust_deg:5.1f} {d.overlap_deg:7.0f} "
                  f"{d.map_kpa:8.1f} {d.true_rgf_pct:7.1f} {d.model_rgf_pct:8.1f} {d.error_pct:+6.2f} "
                  f"{d.raw_error_pct:+9.2f}  {fl}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
