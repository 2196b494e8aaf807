#!/usr/bin/env python3
"""Session 11 (issue 11 item 1, the pointwise MAP floor): score calibrations on the three validation sets by
the rule of docs/results/rtmodel_s11/RULE.md (clauses 1-4; clause 5, the demo check, is
tools/rtmodel_demo_check.py). No test file is read.

    python tools/rtmodel_s11_score.py --candidate OUT.json [--reference config/calibration/gm42_l6_demo.json]
        [--taus 0.2 0.25 0.3] [--json OUT.json]

Prints, per calibration, loss / in range / in-range rms / worst (% RGF) on seeds 1501, 1202, 1805 and
pooled, and whether the candidate wins over the reference. ``--taus``: beside them (reported, not chosen
on), the candidate's and the reference's tables and domain limit with each fixed pointwise floor tau.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.model import RtModel
from rtmodel_s10_coverage_study import VALIDATION, score, wins


def with_tau(model: RtModel, tau: float | None) -> RtModel:
    """The same tables, limit and output limit with the pointwise floor tau (None: none); a new id."""
    m = dataclasses.replace(model, calibration_id="", floor_rgf_point=tau, provenance={})
    m.calibration_id = f"{model.engine}-{model.form}-{m.content_hash()}"
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidate", required=True, help="candidate calibration JSON")
    ap.add_argument("--reference", default=str(config_dir() / "calibration" / "gm42_l6_demo.json"))
    ap.add_argument("--taus", nargs="*", type=float, default=[], help="fixed pointwise floors reported beside")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    vals = {k: _load_data([str(p)], positive_work=True)[1] for k, p in VALIDATION.items()}
    ref, cand = RtModel.load(a.reference), RtModel.load(a.candidate)

    def chosen(m):
        return m.provenance.get("domain_comparison", {}).get("chosen", "?")

    res = {"reference": score("reference", ref, vals, ref.engine, chosen(ref)),
           "candidate": score("candidate", cand, vals, cand.engine, chosen(cand))}
    res["candidate"]["wins"], res["candidate"]["fails"] = wins(res["candidate"], res["reference"])
    c = res["candidate"]
    print(f"   candidate -> {'WINS clauses 1-4' if c['wins'] else 'fails ' + ', '.join(c['fails'])}")
    for name, base in (("candidate", cand), ("reference", ref)):
        for tau in a.taus:
            m = with_tau(base, tau)
            label = f"{name[:3]}+t{tau:g}"
            rule = "/".join(x for x in chosen(base).split("/") if not x.startswith("floor_rgf_point"))
            r = score(label, m, vals, m.engine, f"{rule}, floor_rgf_point set to {tau:g}")
            r["wins"], r["fails"] = wins(r, res["reference"])
            print(f"   {label} -> {'wins 1-4' if r['wins'] else 'fails ' + ', '.join(r['fails'])}")
            res[label] = r
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
