"""The shipped real-time calibration on the corner lines, and a what-if of a lower output limit on
the validation maps (issue 11; docs/findings/testcell_corner.md). Read-only: it maps nothing, it
reads no test map.

    .venv/bin/python tools/rtmodel_corner_flag_check.py [--calibration config/calibration/gm42_l6_demo.json] \
        [--limits 0.5,0.45,0.4,0.35]

1. Each record of docs/results/testcell_corner/{mapline,rpmline,rpmfine,phaseline,pexhline}_cold.jsonl
   gets the model's RGF at its achieved MAP / P_exh (``model_rgf``, ``model_ok``) in
   ``model_on_lines.jsonl``.
2. On the three validation maps (counted points, as ``rgf rtmodel report`` counts them): in-range
   count, in-range rms / worst error and the loss with a flagged point at 1.5 % RGF, for the
   shipped model and with every point whose model RGF exceeds each limit flagged as well.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from residual_estimator_ros.rtmodel.fit import FitData
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.sweep import counted_records, read_records

ROOT = Path(__file__).resolve().parents[1]
LINES = ("mapline_cold", "rpmline_cold", "rpmfine_cold", "phaseline_cold", "pexhline_cold")
VALIDATION = ("gm42_l6_tc_validation_b", "gm42_l6_tc_validation", "gm42_l6_tc_validation_c")
PENALTY = 0.015  # a flagged point's cost, fraction


def model_on_lines(model: RtModel, d: Path) -> None:
    """The model's RGF at every line record (achieved pressures) into model_on_lines.jsonl."""
    out = []
    for name in LINES:
        path = d / f"{name}.jsonl"
        if not path.is_file():
            continue
        for s in path.read_text().splitlines():
            r = json.loads(s)
            p = r["point"]
            rgf, ok = model.evaluate(p["rpm"], p["intake_phase_deg"], p["exhaust_phase_deg"], r["map_pa"],
                                     r["pexh_pa"])
            out.append({"line": name, "key": r["key"], "point": p, "map_pa": r["map_pa"], "pexh_pa": r["pexh_pa"],
                        "true_rgf": r["rgf"], "converged": r["converged"], "model_rgf": float(rgf),
                        "model_ok": bool(ok)})
    (d / "model_on_lines.jsonl").write_text("".join(json.dumps(o) + "\n" for o in out))
    for o in out:
        if o["line"] == "mapline_cold":
            print(f"MAP {o['map_pa'] / 1e5:.3f}: true {o['true_rgf']:.3f} model {o['model_rgf']:.3f} "
                  f"in range {o['model_ok']}")


def what_if(model: RtModel, limits: list[float]) -> None:
    """In-range count / rms / worst and loss on the validation maps, shipped and with extra limits."""
    for stem in VALIDATION:
        _h, recs = read_records(ROOT / "config" / "calibration" / "maps" / f"{stem}.jsonl")
        pts = FitData.from_records(counted_records(recs))
        res = [model.evaluate(pts.rpm[n], pts.intake_phase_deg[n], pts.exhaust_phase_deg[n], pts.p_int_pa[n],
                              pts.p_exh_pa[n]) for n in range(len(pts))]
        rgf = np.array([r[0] for r in res])
        ok = np.array([bool(r[1]) for r in res])
        err = rgf - pts.rgf
        for lim in [None, *limits]:
            inr = ok if lim is None else ok & (rgf <= lim)
            loss = np.sqrt(np.mean(np.where(inr, err, PENALTY) ** 2))
            e = err[inr]
            big = int(np.sum(np.abs(e) > 0.015))
            print(f"{stem} limit {'shipped' if lim is None else lim}: in range {inr.sum()}/{len(pts)} "
                  f"({100 * inr.mean():.0f} %), in-range rms {100 * np.sqrt(np.mean(e ** 2)):.2f} %, "
                  f"worst {100 * e[np.argmax(np.abs(e))]:+.2f} %, |err| > 1.5 %: {big}, loss {100 * loss:.3f} %")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calibration", default=str(ROOT / "config" / "calibration" / "gm42_l6_demo.json"))
    ap.add_argument("--limits", default="0.5,0.45,0.4,0.35")
    ap.add_argument("--dir", default=str(ROOT / "docs" / "results" / "testcell_corner"))
    args = ap.parse_args(argv)
    model = RtModel.load(args.calibration)
    print(f"calibration {model.calibration_id}")
    model_on_lines(model, Path(args.dir))
    what_if(model, [float(x) for x in args.limits.split(",")])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
