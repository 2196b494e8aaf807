#!/usr/bin/env python3
"""Design comparison of issue 11 items 1-3 (session 7): fit data, cutoff, speed kernel and correction
candidates scored on the two validation sets (docs/rtmodel.md, "Dense design, second validation set").

    python tools/rtmodel_dense_study.py ROWS [--fit-extra MAP.jsonl ...] [--exact-ratio-weights]

ROWS: `base` (the shipped design's candidates on the earlier fit maps), `data` (the same with the
seed-1310 map and the large-overlap design), `ratio` (flow_ratio with exact RGF-unit weights, higher
cutoffs). Every line printed is one candidate: its domain rule is chosen on the first validation set
(seed 1501), the second (seed 1202) is reported with the same rule. A flagged point counts as 1.5 % RGF
in the loss (rtmodel.domain.flagged_loss). No test set is read.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel import correction as correction_mod, forms, smooth as smooth_mod
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.correction import CorrectionSpec as C, fit_correction
from residual_estimator_ros.rtmodel.domain import candidate_limits, choose_rule, flagged_loss
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.overlap import ValveGear
from residual_estimator_ros.rtmodel.report import valve_overlap_deg
from residual_estimator_ros.rtmodel.smooth import SPECS, LocalSpeed, axis, fit_smooth, tabulate

MAPS = config_dir() / "calibration" / "maps"
EARLIER_FIT = [MAPS / f"gm42_l6_tc_fit{s}.jsonl" for s in ("", "_b", "_c", "_d", "_demo_region", "_e")]
NEW_FIT = [MAPS / "gm42_l6_tc_fit_f.jsonl", MAPS / "gm42_l6_tc_fit_g_high_overlap.jsonl"]
VALIDATION = {"val_1501": MAPS / "gm42_l6_tc_validation_b.jsonl", "val_1202": MAPS / "gm42_l6_tc_validation.jsonl"}
CORRECTIONS = (None, C(5, 7, 7, 1.0), C(5, 7, 7, 1.0, coefficients=(0, 1)), C(7, 10, 11, 1.0, coefficients=(0, 1)),
               C(9, 13, 15, 1.0, coefficients=(0, 1)))


def exact_ratio_weights(form, rgf):
    """Fit weights whose square root is dRGF/ds (RGF units exactly), not its square root."""
    w = forms.fit_weights(form, rgf)
    return w * w if form.link == "ratio" else w


def run(fit_paths, form, cuts, bandwidths, corrections, label):
    grid = MapGrid.load(config_dir() / "calibration" / "grids" / "gm42_l6_domain.yaml")
    gear = ValveGear(grid.engine)
    axes = (axis(grid.rpm[0], grid.rpm[-1], 250.0), axis(grid.intake_phase_deg[0], grid.intake_phase_deg[-1], 5.0),
            axis(grid.exhaust_phase_deg[0], grid.exhaust_phase_deg[-1], 5.0))
    data_all = _load_data([str(p) for p in fit_paths], positive_work=True)[1]
    vals = {k: _load_data([str(p)], positive_work=True)[1] for k, p in VALIDATION.items()}
    first = next(iter(vals))
    for cut, bw in itertools.product(cuts, bandwidths):
        data = data_all if cut is None else data_all.subset(data_all.rgf <= cut)
        m0 = tabulate(fit_smooth(data, form, dataclasses.replace(SPECS["split_rich"], ridge=1e-8), gear,
                                 local=None if bw is None else LocalSpeed(tuple(axes[0]), bw)), gear, data, *axes)
        limits = candidate_limits(m0, gear, data)
        for cs in corrections:
            m = m0 if cs is None else fit_correction(m0, data, cs)
            mm, dc = choose_rule(m, gear, data, vals[first], limits=limits)
            parts = []
            for name, v in vals.items():
                ev = evaluate_on(mm, v)
                ok, e = ev["ok"], ev["err"]
                small = ok & (valve_overlap_deg(grid.engine, v.intake_phase_deg, v.exhaust_phase_deg) < 90.0)
                parts.append(f"{name}: loss {100 * flagged_loss(e, ok):.3f} in range {ok.sum()}/{len(v)} rms "
                             f"{100 * np.sqrt(np.mean(e[ok] ** 2)):.2f} bias {100 * np.mean(e[ok]):+.2f} max "
                             f"{100 * np.max(np.abs(e[ok])):.2f} overlap<90 bias {100 * np.mean(e[small]):+.2f}")
            print(f"{label} {form}/cut {cut}/bandwidth {bw}/correction {'none' if cs is None else cs.label()} "
                  f"| fit {len(data)} | rule {dc['chosen']} | " + " | ".join(parts), flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rows", choices=["base", "data", "ratio"])
    a = ap.parse_args()
    if a.rows == "base":
        run(EARLIER_FIT, "flow", [0.5], [600.0], CORRECTIONS, "base")
    elif a.rows == "data":
        run(EARLIER_FIT + NEW_FIT, "flow", [0.5, 0.6], [600.0, 250.0], CORRECTIONS[1:], "data")
    else:
        smooth_mod.fit_weights = correction_mod.fit_weights = exact_ratio_weights
        run(EARLIER_FIT + NEW_FIT, "flow_ratio", [0.7, None], [250.0], CORRECTIONS[1:2] + CORRECTIONS[4:], "ratio")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
