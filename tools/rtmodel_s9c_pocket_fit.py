#!/usr/bin/env python3
"""Session 9c: the mean in-sample residual (tables without domain or output limit, fit points with RGF <= 0.5)
of each calibration in the neighbourhood (1200-1500 rpm, intake 20-46, exhaust 50-75 deg) by MAP, for the
fit maps before session 9c and for the new fit_i map (docs/rtmodel.md, "Session 9c"). Read-only.

    python tools/rtmodel_s9c_pocket_fit.py CAL.json [...]
"""
import sys
from pathlib import Path

import numpy as np  # noqa: F401
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from rtmodel_s9c_score import in_pocket
from rtmodel_map_bins import raw_model
from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel
M = config_dir() / "calibration" / "maps"
old = [str(p) for p in sorted(M.glob("gm42_l6_tc_fit*.jsonl")) if "fit_i_" not in p.name]
new = [str(M / "gm42_l6_tc_fit_i_low_speed_high_map.jsonl")]
for cal in sys.argv[1:]:
    m = RtModel.load(cal)
    r = raw_model(m)
    out = [m.calibration_id]
    for lab, files in (("fit maps before 9c", old), ("fit_i", new)):
        d = _load_data(files, positive_work=True)[1]
        d = d.subset(d.rgf <= 0.5)
        e = 100 * evaluate_on(r, d)["err"]
        pk = in_pocket(d)
        parts = []
        mid = (d.p_int_pa > 0.7e5) & (d.p_int_pa < 0.88e5)
        for nm, sel in (("> 0.9", d.p_int_pa > 0.9e5), ("0.7-0.88", mid), ("< 0.7", d.p_int_pa < 0.7e5)):
            s = pk & sel
            parts.append(f"{nm} n {s.sum()} mean {e[s].mean():+.2f}")
        out.append(f"{lab}: " + ", ".join(parts))
    print(" | ".join(out))
