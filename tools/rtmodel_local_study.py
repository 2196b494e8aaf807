#!/usr/bin/env python3
"""Where the smooth real-time form's error comes from, and designs against it (issue 11 items 1, 3).

    python tools/rtmodel_local_study.py [--out docs/results/rtmodel_local] [--skip-designs]

1. Diagnosis: the shipped design (term set ``split_rich``, ``flow_log``, ridge 1e-8, fitted RGF
   <= 0.5) fitted to the shipped fit maps; its residuals (the function itself, not tabulated) on
   the fit and validation points against speed, valve overlap, MAP, P_exh and true RGF (plot
   ``diagnosis.png``), and how much of them a function of speed alone explains (100-rpm bin
   means of the fit residuals, applied to the validation points).
2. Designs, every choice on the validation set (all its points, no domain limit, as
   ``rgf rtmodel fit --smooth`` scores): global fit against local-in-speed fits (one fit per
   tabulated speed, Gaussian kernel weights in speed, bandwidth chosen here), over term sets,
   forms, ridges and the fitted-RGF cutoff. Written to ``designs.json``.
The test split is not read.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.rtmodel.fit import FitData, error_stats, evaluate_on
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.overlap import ValveGear
from residual_estimator_ros.rtmodel.report import valve_overlap_deg
from residual_estimator_ros.rtmodel.smooth import SPECS, LocalSpeed, axis, fit_smooth, tabulate
from residual_estimator_ros.rtmodel.sweep import read_records

MAPS = config_dir() / "calibration" / "maps"
GRID = config_dir() / "calibration" / "grids" / "gm42_l6_domain.yaml"
BANDWIDTHS_RPM = (None, 1000.0, 600.0, 400.0, 250.0, 150.0)  # None: the global fit
RIDGES = (1e-8, 1e-5, 1e-3)
CUTOFFS = (None, 0.5)


def load(paths: list[Path]) -> FitData:
    """Converged points with positive work (as ``rgf rtmodel fit --smooth`` loads them)."""
    recs = []
    for p in paths:
        _h, r = read_records(p)
        recs += [x for x in r if not (x.get("ok") and x.get("meta", {}).get("nmep_pa", 1.0) <= 0)]
    return FitData.from_records(recs)


def speed_bins(rpm: np.ndarray, res: np.ndarray, width: float = 100.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    edges = np.arange(1000.0, 3000.0 + width, width)
    idx = np.clip(np.digitize(rpm, edges) - 1, 0, edges.size - 2)
    mean = np.array([res[idx == i].mean() if np.any(idx == i) else 0.0 for i in range(edges.size - 1)])
    sem = np.array([res[idx == i].std(ddof=1) / np.sqrt(np.sum(idx == i)) if np.sum(idx == i) > 1 else np.nan
                    for i in range(edges.size - 1)])
    return edges, mean, sem


def diagnosis(fit: FitData, val: FitData, gear: ValveGear, out: Path) -> dict:
    spec = SPECS["split_rich"]
    fit5 = fit.subset(fit.rgf <= 0.5)
    sf = fit_smooth(fit5, "flow_log", spec, gear)
    rf, rv = sf.predict(gear, fit5) - fit5.rgf, sf.predict(gear, val) - val.rgf
    edges, mean, sem = speed_bins(fit5.rpm, rf)
    # explained by speed alone: subtract the fit residuals' 100-rpm bin means
    ib = lambda r: np.clip(np.digitize(r, edges) - 1, 0, edges.size - 2)  # noqa: E731
    rv_corr = rv - mean[ib(val.rpm)]
    rf_corr = rf - mean[ib(fit5.rpm)]
    res = {"fit_n": len(fit5), "validation_n": len(val),
           "fit_function": error_stats(rf), "validation_function": error_stats(rv),
           "speed_bin_mean_removed": {"fit": error_stats(rf_corr), "validation": error_stats(rv_corr)},
           "speed_bins_rpm": edges.tolist(), "fit_bin_mean": mean.tolist(), "fit_bin_sem": sem.tolist()}
    # is what is left structure (neighbours share it) or scatter at this density? residual correlation
    # of each fit point with its nearest fit neighbour, in the box coordinates scaled by their range
    for name, cols in (("speed_phasers", ("rpm", "intake_phase_deg", "exhaust_phase_deg")),
                       ("all_inputs", ("rpm", "intake_phase_deg", "exhaust_phase_deg", "p_int_pa", "p_exh_pa"))):
        x = np.column_stack([getattr(fit5, c) for c in cols])
        x = (x - x.min(axis=0)) / np.ptp(x, axis=0)
        dd = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
        np.fill_diagonal(dd, np.inf)
        nn = dd.argmin(axis=1)
        res[f"nearest_neighbour_residual_corr_{name}"] = float(np.corrcoef(rf, rf[nn])[0, 1])
    ov_f = valve_overlap_deg(gear.engine, fit5.intake_phase_deg, fit5.exhaust_phase_deg)
    ov_v = valve_overlap_deg(gear.engine, val.intake_phase_deg, val.exhaust_phase_deg)
    for name, xf, xv, edges_x in (("overlap_deg", ov_f, ov_v, (0, 60, 100, 140, 180, 400)),
                                  ("p_int_kpa", fit5.p_int_pa / 1e3, val.p_int_pa / 1e3, (30, 45, 60, 75, 90, 100)),
                                  ("rgf_true_pct", 100 * fit5.rgf, 100 * val.rgf, (0, 10, 20, 30, 40, 100))):
        rows = []
        for lo, hi in zip(edges_x[:-1], edges_x[1:]):
            mf, mv = (xf >= lo) & (xf < hi), (xv >= lo) & (xv < hi)
            rows.append({"lo": lo, "hi": hi, "fit": error_stats(rf[mf]), "validation": error_stats(rv[mv])})
        res[f"by_{name}"] = rows
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(2, 3, figsize=(13, 7.5))
    panels = ((fit5.rpm, val.rpm, "speed, rpm"), (ov_f, ov_v, "valve overlap, crank deg"),
              (fit5.p_int_pa / 1e3, val.p_int_pa / 1e3, "MAP, kPa"), (fit5.p_exh_pa / 1e3, val.p_exh_pa / 1e3,
                                                                     "P_exh, kPa"),
              (100 * fit5.rgf, 100 * val.rgf, "true RGF, %"))
    for ax, (xf, xv, lab) in zip(axs.ravel(), panels):
        ax.plot(xf, 100 * rf, ".", ms=3, alpha=0.5, label=f"fit ({len(fit5)})")
        ax.plot(xv, 100 * rv, "s", ms=4, mfc="none", color="C3", label=f"validation ({len(val)})")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel(lab)
        ax.set_ylabel("model - truth, % RGF")
        ax.set_ylim(-8, 8)
    c = 0.5 * (edges[1:] + edges[:-1])
    axs[0, 0].errorbar(c, 100 * mean, yerr=100 * sem, color="k", lw=1.5, label="fit, 100-rpm bin mean")
    axs[0, 0].legend(fontsize=7)
    ax = axs[1, 2]
    ax.hist(100 * rf, bins=40, alpha=0.6, label="fit")
    ax.hist(100 * rf_corr, bins=40, alpha=0.6, label="fit, speed-bin mean removed")
    ax.set_xlabel("model - truth, % RGF")
    ax.legend(fontsize=7)
    fig.suptitle("smooth split_rich / flow_log, global fit: residuals of the function "
                 f"(fit rms {100 * res['fit_function']['rms']:.2f}, validation rms "
                 f"{100 * res['validation_function']['rms']:.2f} % RGF)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "diagnosis.png", dpi=110)
    return res


def designs(fit: FitData, val: FitData, gear: ValveGear, grid: MapGrid, specs: list[str], forms: list[str]) -> dict:
    axes = (axis(grid.rpm[0], grid.rpm[-1], 250.0), axis(grid.intake_phase_deg[0], grid.intake_phase_deg[-1], 5.0),
            axis(grid.exhaust_phase_deg[0], grid.exhaust_phase_deg[-1], 5.0))
    rows = {}
    for sp, fm, rg, cut, bw in itertools.product(specs, forms, RIDGES, CUTOFFS, BANDWIDTHS_RPM):
        data = fit if cut is None else fit.subset(fit.rgf <= cut)
        local = None if bw is None else LocalSpeed(tuple(axes[0]), bw)
        spec = SPECS[sp].__class__(SPECS[sp].terms, rg, sp)
        try:
            m = tabulate(fit_smooth(data, fm, spec, gear, local=local), gear, data, *axes)
        except ValueError as exc:
            rows[f"{sp}/{fm}/ridge {rg:g}/max_rgf {cut}/bw {bw}"] = {"error": str(exc)}
            continue
        ev = evaluate_on(m, val)
        key = f"{sp}/{fm}/ridge {rg:g}/max_rgf {cut}/bw {bw}"
        rows[key] = {"in_sample": m.provenance["fit"]["stats_in_sample"], "validation": ev["all"]}
        print(f"{key:55s} in-sample {100 * rows[key]['in_sample']['rms']:.3f} val rms "
              f"{100 * ev['all']['rms']:.3f} max {100 * ev['all']['max_abs']:.2f}", file=sys.stderr, flush=True)
    return rows


SHORTLIST = (  # (term set, form, ridge, cutoff, bandwidth): the shipped design and the best of each kind
    ("split_rich", "flow_log", 1e-8, 0.5, None), ("split_rich", "flow_log", 1e-8, 0.5, 600.0),
    ("split_rich", "flow_log", 1e-8, None, 150.0), ("split_rich", "flow_log", 1e-8, None, 400.0),
    ("split_rich", "flow", 1e-5, None, 150.0), ("split_rich", "flow", 1e-8, None, 250.0),
    ("split_rich", "flow", 1e-8, 0.5, 150.0), ("split_rich", "flow", 1e-8, 0.5, None))


def with_domain(fit: FitData, val: FitData, gear: ValveGear, grid: MapGrid, demo: list[dict]) -> dict:
    """The shortlist with the domain rule chosen on validation: loss, in-range figures, coverage, demo."""
    from residual_estimator_ros.rtmodel.domain import choose_rule

    axes = (axis(grid.rpm[0], grid.rpm[-1], 250.0), axis(grid.intake_phase_deg[0], grid.intake_phase_deg[-1], 5.0),
            axis(grid.exhaust_phase_deg[0], grid.exhaust_phase_deg[-1], 5.0))
    rows = {}
    for sp, fm, rg, cut, bw in SHORTLIST:
        data = fit if cut is None else fit.subset(fit.rgf <= cut)
        local = None if bw is None else LocalSpeed(tuple(axes[0]), bw)
        spec = SPECS[sp].__class__(SPECS[sp].terms, rg, sp)
        m = tabulate(fit_smooth(data, fm, spec, gear, local=local), gear, data, *axes)
        m, cmp_ = choose_rule(m, gear, data, val)
        ev = evaluate_on(m, val)
        r = cmp_["results"][cmp_["chosen"]]
        dem = [m.evaluate(p["rpm"], p["intake_phase_deg"], p["exhaust_phase_deg"], p["p_int_pa"], p["p_exh_pa"])
               for p in demo]
        key = f"{sp}/{fm}/ridge {rg:g}/max_rgf {cut}/bw {bw}"
        rows[key] = {"rule": cmp_["chosen"], "loss": r["loss"], "validation_in_range": ev["in_range"],
                     "validation_n_in_range": int(np.sum(ev["ok"])), "validation_n": len(val),
                     "demo_error": [v - p["rgf_true"] for (v, _ok), p in zip(dem, demo)],
                     "demo_in_range": [bool(ok) for _v, ok in dem]}
        print(f"{key:55s} rule {cmp_['chosen']:18s} loss {100 * r['loss']:.3f} in range "
              f"{rows[key]['validation_n_in_range']}/{len(val)} rms {100 * ev['in_range']['rms']:.3f} max "
              f"{100 * ev['in_range']['max_abs']:.2f} demo "
              + " ".join(f"{100 * e:+.2f}" for e in rows[key]["demo_error"]),
              file=sys.stderr, flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="docs/results/rtmodel_local")
    ap.add_argument("--skip-designs", action="store_true")
    ap.add_argument("--specs", nargs="*", default=["split_rich", "split_quad", "split", "overlap_rich"])
    ap.add_argument("--forms", nargs="*", default=["flow_log", "flow"])
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    grid = MapGrid.load(GRID)
    gear = ValveGear(grid.engine)
    fit = load(sorted(MAPS.glob("gm42_l6_tc_fit*.jsonl")))
    val = load([MAPS / "gm42_l6_tc_validation.jsonl"])
    res = {"diagnosis": diagnosis(fit, val, gear, out)}
    d = res["diagnosis"]
    print(f"nearest-neighbour residual correlation: speed+phasers "
          f"{d['nearest_neighbour_residual_corr_speed_phasers']:.2f}, all inputs "
          f"{d['nearest_neighbour_residual_corr_all_inputs']:.2f}")
    print(f"diagnosis: fit rms {100 * d['fit_function']['rms']:.3f}, validation rms "
          f"{100 * d['validation_function']['rms']:.3f}; speed-bin means removed: fit "
          f"{100 * d['speed_bin_mean_removed']['fit']['rms']:.3f}, validation "
          f"{100 * d['speed_bin_mean_removed']['validation']['rms']:.3f} % RGF")
    if not a.skip_designs:
        res["designs"] = designs(fit, val, gear, grid, a.specs, a.forms)
    demo = [json.loads(x) for x in (MAPS / "gm42_l6_tc_demo_truth.jsonl").read_text().splitlines() if x.strip()]
    res["with_domain"] = with_domain(fit, val, gear, grid, demo)
    (out / "study.json").write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
