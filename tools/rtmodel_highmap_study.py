#!/usr/bin/env python3
"""Session 9b (issue 11, high MAP): candidate calibrations with the shipped choices held fixed, scored on
the two validation sets (docs/rtmodel.md, "Session 9b: high MAP"). No test set is read.

    python tools/rtmodel_highmap_study.py ROW [ROW ...] [--save-dir DIR] [--json OUT.json]
    python tools/rtmodel_highmap_study.py --full-fit OUT.json   # the candidate calibration, whole search
    python tools/rtmodel_highmap_study.py --full-fit OUT.json --report-test   # the same, test files reported
    python tools/rtmodel_highmap_study.py --pulse-screen        # the smoothed-cusp basis, function only
    python tools/rtmodel_highmap_study.py --pocket              # the demo's neighbourhood by MAP, per design

Every row refits the shipped design (`split_quad` / `flow` / ridge 1e-8 / fitted RGF <= 0.5 / 150-rpm
kernel in speed / correction table / domain rule, output limit and MAP-floor relaxation chosen on the
seed-1501 set, as `tools/rtmodel_calibrate_demo.sh` does at its final step) with one change, and prints
the loss (flagged points counted as 1.5 % RGF), coverage, in-range rms and worst on seed 1501 and 1202,
and the in-range rms / mean for MAP >= 0.85 bar. Rows: `shipped` (the shipped choices), `a012` (the
correction's offsets on A0, A1 and A2), `a012s3` (the same, smoothing 3), `rpm17` (the correction grid
at 125 rpm instead of 250), `a012rpm17`, `s03` / `s01` (the shipped grid with neighbour smoothing 0.3 / 0.1),
`a012s03`, `a012s01` (the session-9b candidate's correction, 9 x 13 x 15 on A0+A1+A2, smoothing 0.1).

`--full-fit OUT.json` runs `rgf rtmodel fit` exactly as `tools/rtmodel_calibrate_demo.sh` does (every choice
on seed 1501; no test file is given or read) with the correction candidates extended by EXTRA_CORRECTIONS:
offsets on A0+A1+A2 as well as A0+A1 on the three fine grids, and neighbour smoothing 0.1 and 0.3 besides
1, 3 and 10. That is the session-9b candidate (`gm42_l6-flow-0c92b9c6fdd4`); the shipped search
(`correction.CANDIDATES`) is not changed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.correction import CorrectionSpec, fit_correction
from residual_estimator_ros.rtmodel.domain import FLOOR_RGF_CANDIDATES, choose_rule, flagged_loss
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.overlap import ValveGear
from residual_estimator_ros.rtmodel.smooth import SPECS, LocalSpeed, axis, fit_smooth, tabulate

MAPS = config_dir() / "calibration" / "maps"
VALIDATION = {"1501": MAPS / "gm42_l6_tc_validation_b.jsonl", "1202": MAPS / "gm42_l6_tc_validation.jsonl"}
CUT = 0.5
REPORTED_TEST = ("gm42_l6_tc_test.jsonl", "gm42_l6_tc_test_b.jsonl")  # the calibration script's --test files
BANDWIDTH_RPM = 150.0
SHIPPED_CORRECTION = CorrectionSpec(9, 13, 15, smooth=1.0, coefficients=(0, 1))
ROWS = {
    "shipped": SHIPPED_CORRECTION,
    "a012": dataclasses.replace(SHIPPED_CORRECTION, coefficients=(0, 1, 2)),
    "a012s3": dataclasses.replace(SHIPPED_CORRECTION, coefficients=(0, 1, 2), smooth=3.0),
    "rpm17": dataclasses.replace(SHIPPED_CORRECTION, n_rpm=17),
    "a012rpm17": dataclasses.replace(SHIPPED_CORRECTION, n_rpm=17, coefficients=(0, 1, 2)),
    "s03": dataclasses.replace(SHIPPED_CORRECTION, smooth=0.3),
    "s01": dataclasses.replace(SHIPPED_CORRECTION, smooth=0.1),
    "a012s03": dataclasses.replace(SHIPPED_CORRECTION, coefficients=(0, 1, 2), smooth=0.3),
    "a012s01": dataclasses.replace(SHIPPED_CORRECTION, coefficients=(0, 1, 2), smooth=0.1),
}


_FINE_GRIDS = ((5, 7, 7), (7, 10, 11), (9, 13, 15))
EXTRA_CORRECTIONS = tuple(CorrectionSpec(*n, smooth=sm, coefficients=c) for c in ((0, 1), (0, 1, 2))
                          for n in _FINE_GRIDS for sm in (0.1, 0.3, 1.0, 3.0, 10.0))


def full_fit(out: str, report_test: bool = False, fixed_smooth: bool = False, extended: bool = True,
             correction_cut: float | None = None, floor_rgf_point: str = "none") -> int:
    """The shipped search of tools/rtmodel_calibrate_demo.sh with the extended correction candidates
    (``report_test``: pass the script's two test files as ``--test``, only reported in the provenance, for
    a file to ship after the choice; the tables and the id are the same). ``fixed_smooth``: the smooth stage
    at the shipped choices (`split_quad`, fitted RGF <= 0.5, 150-rpm kernel; the three ridges still ranked)
    instead of the 252 candidates, session 9c's time budget. ``extended`` False: the shipped correction
    candidates (`correction.CANDIDATES`) unchanged. ``correction_cut``: `--correction-max-rgf` (the correction
    table and the domain limit fitted to the points up to it; session 10). ``floor_rgf_point``:
    `--floor-rgf-point` (none, auto or a fraction; session 11)."""
    from residual_estimator_ros import cli as top_cli
    from residual_estimator_ros.rtmodel import correction as correction_mod

    if extended:
        base = [c for c in correction_mod.CANDIDATES if c is None or c.coefficients == (0,)]
        correction_mod.CANDIDATES = tuple(base) + EXTRA_CORRECTIONS
    fit = [_rel(p) for p in sorted(MAPS.glob("gm42_l6_tc_fit*.jsonl"))]
    smooth = (["--smooth", "split_quad", "--max-rgf", str(CUT), "--speed-bandwidth", str(BANDWIDTH_RPM)]
              if fixed_smooth else ["--smooth", "auto", "--speed-bandwidth", "auto"])
    return top_cli.main(["rtmodel", "fit", "--data", *fit, "--grid",
                         _rel(config_dir() / "calibration" / "grids" / "gm42_l6_domain.yaml"), *smooth,
                         "--form", "flow", "--validation", _rel(VALIDATION["1501"]),
                         "--correction", "auto", "--out", out]
                        + ([] if correction_cut is None else ["--correction-max-rgf", str(correction_cut)])
                        + ["--floor-rgf-point", floor_rgf_point]
                        + (["--test", *(_rel(MAPS / f) for f in REPORTED_TEST)] if report_test else []))


def _rel(path: Path) -> str:
    """A path relative to the working directory when under it (the provenance records the paths as given)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def pulse_screen(gear, axes, data, vals, dp0s_pa=(0.0, 3e3, 6e3, 10e3, 15e3)) -> None:
    """Screen of a pressure basis whose overlap-flow term does not vanish at P_int = P_exh: Psi evaluated
    at an effective pressure difference sqrt(dP^2 + dp0^2), i.e. the mean over an exhaust pulsation of
    amplitude ~dp0 (a smoothed sqrt cusp). The smooth function itself (shipped term set and kernel, no
    tabulation, correction or domain) on fit and validation points with true RGF <= the cutoff."""
    import math

    from residual_estimator_ros.rtmodel import forms

    orig = forms.basis_scalar

    def smoothed(dp0):
        def bs(basis_id, pi, pe):
            if basis_id != 1 or dp0 == 0:
                return orig(basis_id, pi, pe)
            r = 1.0 - math.sqrt((pe - pi) ** 2 + dp0**2) / pe
            return 1.0, pe / pi, pe / pi * forms._psi_norm(r, forms.GAMMA_BACKFLOW)
        return bs

    spec = dataclasses.replace(SPECS["split_quad"], ridge=1e-8)
    try:
        for dp0 in dp0s_pa:
            forms.basis_scalar = smoothed(dp0)
            sf = fit_smooth(data, "flow", spec, gear, local=LocalSpeed(tuple(axes[0]), BANDWIDTH_RPM))
            line = f"dp0 {dp0 / 1e3:4.0f} kPa"
            for name, d in (("fit", data), *((k, v.subset(v.rgf <= CUT)) for k, v in vals.items())):
                e = 100 * (sf.predict(gear, d) - d.rgf)
                hi = d.p_int_pa / d.p_exh_pa > 0.88
                line += (f" | {name} n {len(d)} rms {np.sqrt(np.mean(e ** 2)):.3f} Pi/Pe > 0.88: n {hi.sum()} rms "
                         f"{np.sqrt(np.mean(e[hi] ** 2)):.3f} mean {e[hi].mean():+.2f}")
            print(line, flush=True)
    finally:
        forms.basis_scalar = orig


def in_pocket(d) -> np.ndarray:
    """Points in the demo's neighbourhood where the fit residuals trend with MAP: 1200-1500 rpm, intake
    advance 20-46 deg, exhaust retard 50-75 deg (the demo: 1400 rpm, 32-52 / 61 deg, MAP 0.90 bar)."""
    return ((d.rpm > 1200) & (d.rpm < 1500) & (d.intake_phase_deg > 20) & (d.intake_phase_deg < 46)
            & (d.exhaust_phase_deg > 50) & (d.exhaust_phase_deg < 75))


def pocket(gear, axes, data) -> None:
    """Mean residual of the smooth function (no tabulation or correction) in the pocket by MAP, for the
    shipped and the next term set at every speed kernel (the demo points are printed, not fitted)."""
    from residual_estimator_ros.rtmodel.forms import basis_scalar

    pk = in_pocket(data)
    bins = {"MAP > 0.9": pk & (data.p_int_pa > 0.9e5), "0.7-0.88": pk & (data.p_int_pa > 0.7e5) & (
        data.p_int_pa < 0.88e5), "< 0.7": pk & (data.p_int_pa < 0.7e5)}
    print("pocket fit points: " + ", ".join(f"{k} {v.sum()}" for k, v in bins.items()))
    demo = [json.loads(x) for x in (MAPS / "gm42_l6_tc_demo_truth.jsonl").read_text().splitlines() if x.strip()]
    for sp in ("split_quad", "split_rich"):
        for bw in (None, 600.0, 250.0, 150.0):
            sf = fit_smooth(data, "flow", dataclasses.replace(SPECS[sp], ridge=1e-8), gear,
                            local=None if bw is None else LocalSpeed(tuple(axes[0]), bw))
            e = 100 * (sf.predict(gear, data) - data.rgf)
            dv = [100 * (float(np.dot(sf.coefficients(gear, p["rpm"], p["intake_phase_deg"], p["exhaust_phase_deg"])[0],
                                      basis_scalar(1, p["p_int_pa"], p["p_exh_pa"]))) - p["rgf_true"]) for p in demo]
            print(f"{sp} kernel {bw}: pocket " + " | ".join(f"{k} {e[v].mean():+.2f}" for k, v in bins.items())
                  + " | demo (reported only) " + " ".join(f"{x:+.2f}" for x in dv), flush=True)


def setup(validation: dict[str, Path] = VALIDATION, cut: float | None = CUT):
    """Grid, valve gear, tabulation axes, fit data (positive work, RGF <= ``cut``; None: every
    point) and the ``validation`` sets."""
    grid = MapGrid.load(config_dir() / "calibration" / "grids" / "gm42_l6_domain.yaml")
    gear = ValveGear(grid.engine)
    axes = (axis(grid.rpm[0], grid.rpm[-1], 250.0), axis(grid.intake_phase_deg[0], grid.intake_phase_deg[-1], 5.0),
            axis(grid.exhaust_phase_deg[0], grid.exhaust_phase_deg[-1], 5.0))
    data = _load_data([str(p) for p in sorted(MAPS.glob("gm42_l6_tc_fit*.jsonl"))], positive_work=True)[1]
    if cut is not None:
        data = data.subset(data.rgf <= cut)
    vals = {k: _load_data([str(p)], positive_work=True)[1] for k, p in validation.items()}
    return grid, gear, axes, data, vals


def base_model(gear, axes, data, weights=None):
    """The shipped smooth design tabulated (``weights``: extra row weights of the fit points)."""
    spec = dataclasses.replace(SPECS["split_quad"], ridge=1e-8)
    return tabulate(fit_smooth(data, "flow", spec, gear, local=LocalSpeed(tuple(axes[0]), BANDWIDTH_RPM)),
                    gear, data, *axes)


def score(label: str, model, gear, data, vals) -> dict:
    """Choose the domain rule on seed 1501 as the fit's final step does; print and return the figures."""
    mm, dc = choose_rule(model, gear, data, vals["1501"], rgf_maxes=(None, CUT), floor_rgfs=FLOOR_RGF_CANDIDATES)
    out = {"row": label, "rule": dc["chosen"], "calibration_id": mm.calibration_id}
    parts = []
    for name, v in vals.items():
        ev = evaluate_on(mm, v)
        ok, e = ev["ok"], ev["err"]
        hi = ok & (v.p_int_pa >= 0.85e5)
        r = {"loss": flagged_loss(e, ok), "n_in_range": int(ok.sum()), "n": len(v),
             "rms": float(np.sqrt(np.mean(e[ok] ** 2))), "worst": float(e[ok][np.argmax(np.abs(e[ok]))]),
             "hi_map_rms": float(np.sqrt(np.mean(e[hi] ** 2))), "hi_map_mean": float(np.mean(e[hi])),
             "hi_map_n": int(hi.sum())}
        pk = ok & (v.rpm > 1200) & (v.rpm < 1500) & (v.intake_phase_deg > 20) & (v.intake_phase_deg < 46) & (
            v.exhaust_phase_deg > 50) & (v.exhaust_phase_deg < 75)
        r["pocket_n"] = int(pk.sum())
        out[name] = r
        parts.append(f"{name}: loss {100 * r['loss']:.3f} in {r['n_in_range']}/{r['n']} rms {100 * r['rms']:.3f} "
                     f"worst {100 * r['worst']:+.2f} MAP>=0.85 n {r['hi_map_n']} rms {100 * r['hi_map_rms']:.2f} "
                     f"mean {100 * r['hi_map_mean']:+.2f}")
    print(f"{label:12s} | rule {dc['chosen']} | " + " | ".join(parts), flush=True)
    return out, mm


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rows", nargs="*", help=f"rows to score: {', '.join(sorted(ROWS))}")
    ap.add_argument("--pocket", action="store_true", help="the demo's neighbourhood by MAP, per design")
    ap.add_argument("--pulse-screen", action="store_true", help="screen the smoothed-cusp pressure basis")
    ap.add_argument("--full-fit", default=None, metavar="OUT.json", help="the candidate calibration (whole search)")
    ap.add_argument("--report-test", action="store_true",
                    help="--full-fit: record the script's test files in the provenance (only after the choice)")
    ap.add_argument("--fixed-smooth", action="store_true",
                    help="--full-fit: the smooth stage at the shipped choices (split_quad, cutoff 0.5, 150 rpm)")
    ap.add_argument("--shipped-corrections", action="store_true",
                    help="--full-fit: the shipped correction candidates instead of the extended list")
    ap.add_argument("--correction-max-rgf", type=float, default=None,
                    help="--full-fit: the correction table and the domain limit fitted to points up to this RGF")
    ap.add_argument("--floor-rgf-point", default="none",
                    help="--full-fit: the pointwise P_int floor (none, auto: ranked on seed 1501, or a fraction)")
    ap.add_argument("--save-dir", default=None, help="write each row's calibration as DIR/ROW.json")
    ap.add_argument("--json", default=None, help="write the rows' figures to this file")
    a = ap.parse_args()
    if set(a.rows) - set(ROWS):
        ap.error(f"unknown rows {sorted(set(a.rows) - set(ROWS))}; choose from {sorted(ROWS)}")
    if a.full_fit:
        return full_fit(a.full_fit, a.report_test, a.fixed_smooth, not a.shipped_corrections, a.correction_max_rgf,
                        a.floor_rgf_point)
    _grid, gear, axes, data, vals = setup()
    if a.pocket:
        pocket(gear, axes, data)
        return 0
    if a.pulse_screen:
        pulse_screen(gear, axes, data, vals)
        return 0
    m0 = base_model(gear, axes, data)
    res = []
    for row in a.rows:
        r, mm = score(row, fit_correction(m0, data, ROWS[row]), gear, data, vals)
        res.append(r)
        save_model(mm, a.save_dir, row)
    write_json(a.json, res)
    return 0


def save_model(model, save_dir: str | None, name: str) -> None:
    """Write a calibration as SAVE_DIR/NAME.json (nothing without a directory)."""
    if save_dir:
        Path(save_dir).mkdir(parents=True, exist_ok=True)
        model.save(Path(save_dir) / f"{name}.json")


def write_json(path: str | None, obj) -> None:
    """A study's figures as indented JSON (nothing without a path)."""
    if path:
        Path(path).write_text(json.dumps(obj, indent=1) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
