#!/usr/bin/env python3
"""The real-time model against the test cell's truth at the demo's three phaser points (issue 11 item 8).

    python tools/rtmodel_demo_check.py [--calibration CAL.json ...] [--truth FILE.jsonl]

The demo (config/nodes/demo.yaml) runs GM case 8 (1400 rpm, MAP 0.90 bar, exhaust at case 8's
61 deg retard) with the intake phaser at 52, 42 and 32 deg advance. Each point is built exactly as
the test-cell node builds a schedule step (nodes.testcell_worker.operating_point), run to cyclic
convergence, and its truth (RGF, achieved MAP and P_exh) kept in --truth (default
config/calibration/maps/gm42_l6_tc_demo_truth.jsonl; reused when present, so the check is cheap
after the first run). Prints model, truth and model - truth per calibration.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir

DEMO_INTAKE_DEG = (52.0, 42.0, 32.0)  # config/nodes/demo.yaml schedule.intake_phase_deg


def truth_points(path: Path, engine: str = "gm42_l6") -> list[dict]:
    """Truth at the demo points, from the file or simulated (and appended to it)."""
    from residual_estimator_ros.nodes.testcell_worker import StepSpec, build_point
    from residual_estimator_ros.physics.engine_config import load_engine
    from residual_estimator_ros.testcell.engine import MultiCylinderEngine

    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[r["intake_phase_deg"]] = r
    cell = None
    for ip in DEMO_INTAKE_DEG:
        if ip in done:
            continue
        op = build_point(engine, StepSpec(case="8", intake_phase_deg=ip, exhaust_phase_deg=None, map_pa=None,
                                              duration_s=10.0))
        cell = cell or MultiCylinderEngine.from_config(engine)
        run = cell.run_to_convergence(op)
        ip_, ep_ = op.phases(load_engine(engine))
        rec = {"case": "8", "rpm": float(op.rpm), "intake_phase_deg": ip, "exhaust_phase_deg": float(ep_),
               "p_int_pa": float(run.last.map_pa), "p_exh_pa": float(run.last.pexh_pa),
               "rgf_true": float(run.rgf_true), "converged": bool(run.converged),
               "nmep_pa": float(run.last.nmep_pa.mean())}
        with path.open("a") as fh:
            fh.write(json.dumps(rec) + "\n")
        print(f"[demo] simulated intake {ip:g} deg: truth RGF {100 * rec['rgf_true']:.2f} %", file=sys.stderr)
        done[ip] = rec
    return [done[ip] for ip in DEMO_INTAKE_DEG]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calibration", nargs="*", default=[str(config_dir() / "calibration" / "gm42_l6_demo.json")])
    ap.add_argument("--truth", default=str(config_dir() / "calibration" / "maps" / "gm42_l6_tc_demo_truth.jsonl"))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    from residual_estimator_ros.rtmodel.model import RtModel

    pts = truth_points(Path(a.truth))
    out = []
    for cal in a.calibration:
        m = RtModel.load(cal)
        for p in pts:
            rgf, ok = m.evaluate(p["rpm"], p["intake_phase_deg"], p["exhaust_phase_deg"], p["p_int_pa"], p["p_exh_pa"])
            out.append({"calibration": m.calibration_id, "intake_phase_deg": p["intake_phase_deg"],
                        "model": rgf, "truth": p["rgf_true"], "error": rgf - p["rgf_true"], "in_range": ok})
            if not a.json:
                print(f"{m.calibration_id:34s} intake {p['intake_phase_deg']:4.0f}: model {100 * rgf:6.2f} truth "
                      f"{100 * p['rgf_true']:6.2f} model-truth {100 * (rgf - p['rgf_true']):+6.2f} % RGF"
                      + ("" if ok else " (clamped)"))
    if a.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
