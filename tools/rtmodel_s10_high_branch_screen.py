#!/usr/bin/env python3
"""Session 10 screen (issue 11 item 1): would a separate high-RGF branch hold where the shipped form is not
fitted? A smooth fit (``split_quad``, ridge 1e-8, 150-rpm kernel, no correction, no domain limit) to the fit
points with true RGF in [LO, HI], in the `flow` (linear) and `flow_log` (convex) links, scored on the
validation points that the shipped calibration hands over to it: those where its raw tables read above
SWITCH (as a run-time switch would see them). Read-only; no test file is read; nothing is shipped from it.

    python tools/rtmodel_s10_high_branch_screen.py [--lo 0.3] [--hi 0.85] [--switch 0.45]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.model import RtModel
from residual_estimator_ros.rtmodel.report import valve_overlap_deg
from residual_estimator_ros.rtmodel.smooth import SPECS, LocalSpeed, fit_smooth, tabulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rtmodel_s10_coverage_study import BANDWIDTH_RPM, setup


def _line(name: str, e: np.ndarray) -> str:
    if not e.size:
        return f"{name}: n 0"
    return (f"{name}: n {e.size} rms {np.sqrt(np.mean(e ** 2)):.2f} bias {e.mean():+.2f} worst "
            f"{e[np.argmax(np.abs(e))]:+.2f} within 1.5 % {np.mean(np.abs(e) <= 1.5):.0%}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lo", type=float, default=0.3)
    ap.add_argument("--hi", type=float, default=0.85)
    ap.add_argument("--switch", type=float, default=0.45)
    ap.add_argument("--bandwidth", type=float, default=BANDWIDTH_RPM)
    a = ap.parse_args()
    _grid, gear, axes, data, vals = setup()
    shipped = RtModel.load(config_dir() / "calibration" / "gm42_l6_demo.json")
    raw = shipped.tables_only()
    d_hi = data.subset((data.rgf >= a.lo) & (data.rgf <= a.hi))
    print(f"fit points with true RGF in [{a.lo:g}, {a.hi:g}]: {len(d_hi)} of {len(data)}; switch: shipped raw "
          f"tables above {a.switch:g}; kernel {a.bandwidth:g} rpm", flush=True)
    spec = dataclasses.replace(SPECS["split_quad"], ridge=1e-8)
    for form in ("flow", "flow_log"):
        sf = fit_smooth(d_hi, form, spec, gear, local=LocalSpeed(tuple(axes[0]), a.bandwidth))
        hi = tabulate(sf, gear, d_hi, *axes).tables_only()
        print(f"== form {form}: in-sample {_line('fit', 100 * (hi.evaluate_many(*_x(d_hi))[0] - d_hi.rgf))}")
        for k, v in vals.items():
            base = raw.evaluate_many(*_x(v))[0]
            sel = base > a.switch
            flagged = ~shipped.evaluate_many(*_x(v))[1]
            e_hi = 100 * (hi.evaluate_many(*_x(v))[0] - v.rgf)
            e_base = 100 * (base - v.rgf)
            ov = valve_overlap_deg(shipped.engine, v.intake_phase_deg, v.exhaust_phase_deg)
            print(f"  {k}: switched {sel.sum()} of {len(v)} ({(sel & flagged).sum()} flagged by the shipped model)"
                  f" | {_line('high branch', e_hi[sel])} | {_line('shipped raw there', e_base[sel])}")
            big = sel & (ov >= 140)
            print(f"      overlap >= 140 deg: {_line('high branch', e_hi[big])} | true RGF > 0.5: "
                  f"{_line('high branch', e_hi[sel & (v.rgf > 0.5)])}")
    return 0


def _x(d):
    return d.rpm, d.intake_phase_deg, d.exhaust_phase_deg, d.p_int_pa, d.p_exh_pa


if __name__ == "__main__":
    raise SystemExit(main())
