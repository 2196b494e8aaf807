"""Cheap screen of breathing variants with the estimator's core (single cylinder, constant
boundary pressures, runner-sized intake pipe): NMEP per paper case at the paper's MAP.
Only a screen: the decision is taken on the test cell (tools/breathing_study.py).

    .venv/bin/python tools/breathing_core_screen.py --variants base,icdhi=0.8 --out out/core_screen.jsonl
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from breathing_study import apply_variant, case_override


def main() -> int:
    from residual_estimator_ros.physics.engine_config import ENGINES_DIR, load_engine
    from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import TESTCELL_DIR

    ap = argparse.ArgumentParser()
    ap.add_argument("--variants", required=True)
    ap.add_argument("--cases", default=",".join(str(i) for i in range(1, 27)))
    ap.add_argument("--pexh", type=float, default=1.03e5)
    ap.add_argument("--out", default="out/core_screen.jsonl")
    a = ap.parse_args()
    cases = load_cases("gm42_l6")
    for v in a.variants.split(","):
        raw = yaml.safe_load((ENGINES_DIR / "gm42_l6.yaml").read_text())
        cell = yaml.safe_load((TESTCELL_DIR / "gm42_l6.yaml").read_text())
        apply_variant(v, raw, cell)
        with tempfile.TemporaryDirectory() as td:
            p = Path(td) / "e.yaml"
            p.write_text(yaml.safe_dump(raw))
            eng = load_engine(p)
        sim = SingleCylinderSim(eng, step_deg=0.5)
        rows = []
        for c in a.cases.split(","):
            op = case_override(v, cases[c])
            ip, ep = op.phases(eng)
            inp = sim.default_inputs(rpm=op.rpm, p_int_pa=op.map_pa, p_exh_pa=a.pexh, intake_phase_deg=ip,
                                     exhaust_phase_deg=ep, intake_cam=op.intake_cam,
                                     exhaust_cam=op.exhaust_cam, afr=op.afr or 14.5,
                                     ca50_deg=op.ca50_deg, burn_10_90_deg=op.burn_10_90_deg)
            r = sim.run(inp)
            d = {"variant": v, "case": c, "nmep_bar": r.imep_net_pa / 1e5, "spec": op.nmep_pa / 1e5,
                 "rgf": r.rgf, "ve": r.volumetric_efficiency}
            rows.append(d)
            with open(a.out, "a") as f:
                f.write(json.dumps(d) + "\n")
        import math
        lr = [math.log(max(d["nmep_bar"], 0.05) / d["spec"]) for d in rows]
        print(f"{v}: " + " ".join(f"{d['case']}:{d['nmep_bar'] / d['spec']:.2f}" for d in rows)
              + f"  rms ln {math.sqrt(sum(x * x for x in lr) / len(lr)):.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
