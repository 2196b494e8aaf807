#!/usr/bin/env python3
"""Session 9c: the mean in-sample residual (tables without domain or output limit, fit points with RGF <= 0.5)
of each calibration in the neighbourhood (1200-1500 rpm, intake 20-46, exhaust 50-75 deg) by MAP, for the
fit maps before session 9c and for the new fit_i map (docs/rtmodel.md, "Session 9c"). Read-only.

    python tools/rtmodel_s9c_pocket_fit.py CAL.json [...]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from rtmodel_map_bins import raw_model
from rtmodel_s9c_score import in_pocket

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel

MAP_BANDS_PA = (("> 0.9", 0.9e5, 9.9e9), ("0.7-0.88", 0.7e5, 0.88e5), ("< 0.7", 0.0, 0.7e5))


def pocket_line(cal: str, maps_dir: Path) -> str:
    """One calibration's mean pocket residual per MAP band, for the old fit maps and for fit_i."""
    old = [str(p) for p in sorted(maps_dir.glob("gm42_l6_tc_fit*.jsonl")) if "fit_i_" not in p.name]
    new = [str(maps_dir / "gm42_l6_tc_fit_i_low_speed_high_map.jsonl")]
    m = RtModel.load(cal)
    r = raw_model(m)
    out = [m.calibration_id]
    for lab, files in (("fit maps before 9c", old), ("fit_i", new)):
        d = _load_data(files, positive_work=True)[1]
        d = d.subset(d.rgf <= 0.5)
        e = 100 * evaluate_on(r, d)["err"]
        pk = in_pocket(d)
        parts = []
        for nm, lo, hi in MAP_BANDS_PA:
            s = pk & (d.p_int_pa > lo) & (d.p_int_pa < hi)
            parts.append(f"{nm} n {s.sum()} mean {e[s].mean():+.2f}")
        out.append(f"{lab}: " + ", ".join(parts))
    return " | ".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("calibrations", nargs="+", help="calibration JSON files")
    args = ap.parse_args(argv)
    maps_dir = config_dir() / "calibration" / "maps"
    for cal in args.calibrations:
        print(pocket_line(cal, maps_dir), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
