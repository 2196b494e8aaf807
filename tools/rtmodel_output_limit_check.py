"""Held-out figures of real-time calibrations with and without an output limit (issue 11).

The shipped fits use only points with true RGF up to a cutoff (0.5), so a model RGF above the
cutoff is an extrapolation of the regression. This tool scores calibrations on map files as
``rgf rtmodel report`` does (achieved pressures, points that ran with positive NMEP, in-range
points only for rms / worst; loss = rms over all points with a flagged one counted as 1.5 % RGF),
once as shipped and once with the model's RGF above ``--rgf-limit`` also flagged, plus robust
figures (median and 90th percentile of |error|, share within 1.5 %) over each set and all pooled.

    .venv/bin/python tools/rtmodel_output_limit_check.py --calibration old.json \
        --calibration config/calibration/gm42_l6_demo.json --maps config/calibration/maps/gm42_l6_tc_test_b.jsonl
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from residual_estimator_ros.rtmodel.fit import FitData, evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.sweep import counted_records, read_records

FLAGGED_RGF_PCT = 1.5  # a flagged point's cost in the loss, % RGF (as the fit's ranking)


def counted_points(path: Path) -> FitData:
    """The points of a map file that count, read as ``rgf rtmodel report`` reads them: converged
    records (the last of a key wins) whose source made positive NMEP."""
    _header, recs = read_records(path)
    return FitData.from_records(counted_records(recs))


def score(model: RtModel, pts: FitData, rgf_limit: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Error (model - true, % RGF) and in-range flags, the output limit applied when given."""
    err = evaluate_on(model, pts)
    ok = err["ok"] if rgf_limit is None else err["ok"] & (err["pred"] <= rgf_limit)
    return 100.0 * err["err"], ok


def figures(err: np.ndarray, ok: np.ndarray) -> dict[str, float]:
    """In-range rms / worst / median / p90 / share within 1.5 %, coverage and the loss."""
    e = np.abs(err[ok])
    return {"n": int(err.size), "in_range": int(ok.sum()), "rms": float(np.sqrt(np.mean(e**2))),
            "worst": float(e.max()), "median": float(np.median(e)), "p90": float(np.percentile(e, 90)),
            "within_1p5": float(np.mean(e <= 1.5)),
            "loss": float(np.sqrt(np.mean(np.where(ok, err**2, FLAGGED_RGF_PCT**2))))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", action="append", required=True, help="calibration JSON (repeatable)")
    ap.add_argument("--maps", nargs="+", required=True, help="held-out map files (JSON lines)")
    ap.add_argument("--rgf-limit", type=float, default=0.5, help="output limit, fraction (the fits' cutoff)")
    ap.add_argument("--json", help="write all figures here")
    args = ap.parse_args()
    out = []
    sets = {Path(m).stem: counted_points(Path(m)) for m in args.maps}
    for cal in args.calibration:
        model = RtModel.load(cal)
        for limit in (None, args.rgf_limit):
            pooled = [score(model, pts, limit) for pts in sets.values()]
            rows = {name: figures(*s) for name, s in zip(sets, pooled)}
            rows["pooled"] = figures(np.concatenate([s[0] for s in pooled]), np.concatenate([s[1] for s in pooled]))
            for name, f in rows.items():
                print(f"{model.calibration_id:28s} limit {str(limit):5s} {name:30s} in {f['in_range']:3d}/{f['n']:3d} "
                      f"rms {f['rms']:.2f} worst {f['worst']:5.2f} median {f['median']:.2f} p90 {f['p90']:.2f} "
                      f"within1.5 {100 * f['within_1p5']:.0f}% loss {f['loss']:.3f}")
                out.append({"calibration_id": model.calibration_id, "rgf_limit": limit, "set": name, **f})
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
