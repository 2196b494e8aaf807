"""Accuracy report of a calibration on held-out points (SAE 2008-01-0093 Figure 13 style)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .fit import FitData, evaluate_on
from .model import RtModel


def fit_point_keys(model: RtModel) -> set[str]:
    """Sweep keys of the fit grid recorded in the provenance (points that cannot count as held-out)."""
    from .grid import MapGrid

    g = model.provenance.get("grid")
    return {p.key() for p in MapGrid.from_dict(g).points()} if g else set()


def accuracy_report(model: RtModel, heldout: FitData) -> dict[str, Any]:
    """Error statistics (model - true, RGF fraction) of ``model`` on held-out data (fit-grid points dropped)."""
    fit_keys = fit_point_keys(model)
    if fit_keys and heldout.keys is not None:
        mask = np.array([k not in fit_keys for k in heldout.keys], dtype=bool)
        n_dropped = int((~mask).sum())
        heldout = heldout.subset(mask)
    else:
        n_dropped = 0
    if len(heldout) == 0:
        raise ValueError("no held-out points left to evaluate (all of them are fit-grid points?)")
    ev = evaluate_on(model, heldout)
    on_speed = np.isin(heldout.rpm, model.rpm)
    return {
        "calibration_id": model.calibration_id,
        "form": model.form,
        "n_heldout": len(heldout),
        "n_dropped_fit_points": n_dropped,
        "n_out_of_range": ev["n_out_of_range"],
        "in_range": ev["in_range"],
        "all": ev["all"],
        "at_calibrated_speeds": _stats(ev["err"][on_speed & ev["ok"]]),
        "between_speeds": _stats(ev["err"][~on_speed & ev["ok"]]),
        "std": ev["in_range"]["std"],
        "max_abs": ev["in_range"]["max_abs"],
        "frac_within_2pct": ev["in_range"]["frac_within_2pct"],
        "rgf_true_range": [float(heldout.rgf.min()), float(heldout.rgf.max())],
        "by_region": region_table(model, heldout, ev["err"], ev["ok"]),
        "_plot": (heldout.rgf, ev["err"], ev["ok"], on_speed),
    }


OVERLAP_BINS_DEG = (0.0, 60.0, 100.0, 140.0, 180.0, 400.0)  # geometric valve overlap bins, crank deg
SPEED_BINS_RPM = (0.0, 1500.0, 2000.0, 2500.0, 1e9)  # speed bins, rpm


def valve_overlap_deg(engine: str, ip: np.ndarray, ep: np.ndarray) -> np.ndarray:
    """Threshold valve overlap IVO-before-TDC + EVC-after-TDC (crank deg) at the phasers."""
    from .overlap import ValveGear

    gear = ValveGear(engine or "gm42_l6")
    return np.array([gear.at(a, b).ivo_btdc_deg + gear.at(a, b).evc_atdc_deg for a, b in zip(ip, ep)])


def region_table(model: RtModel, d: FitData, err: np.ndarray, ok: np.ndarray) -> list[dict[str, Any]]:
    """Error statistics by valve-overlap bin and by speed bin: rows {region, lo, hi, n, n_in_range,
    rms, mean, max_abs} (in-range points; RGF fraction)."""
    from .fit import error_stats

    rows = []
    for region, values, edges in (("overlap_deg", valve_overlap_deg(model.engine, d.intake_phase_deg,
                                                                     d.exhaust_phase_deg), OVERLAP_BINS_DEG),
                                  ("rpm", d.rpm, SPEED_BINS_RPM)):
        for lo, hi in zip(edges, edges[1:]):
            m = (values >= lo) & (values < hi)
            st = error_stats(err[m & ok])
            rows.append({"region": region, "lo": lo, "hi": hi, "n": int(m.sum()), "n_in_range": int((m & ok).sum()),
                         **{k: st[k] for k in ("rms", "mean", "max_abs")}})
    return rows


def format_region_table(rows: list[dict[str, Any]]) -> str:
    """The region table as text (% RGF)."""
    out = ["region         n  in range    rms   bias    max  (% RGF, in-range points)"]
    for r in rows:
        hi = "" if r["hi"] >= 400 and r["region"] == "overlap_deg" or r["hi"] >= 1e8 else f"{r['hi']:g}"
        label = f"{r['region'].split('_')[0]} {r['lo']:g}-{hi}"
        f = (lambda v: "   -  " if v is None or v != v else f"{100 * v:6.2f}")  # noqa: E731
        out.append(f"{label:13s} {r['n']:3d}  {r['n_in_range']:8d} {f(r['rms'])} {f(r['mean'])} {f(r['max_abs'])}")
    return "\n".join(out)


def _stats(err: np.ndarray) -> dict[str, float]:
    from .fit import error_stats

    return error_stats(err)


def plot_report(rep: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Error (model - true) vs true RGF, both in % RGF, with the +/-2 % band (Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    true, err, ok, on_speed = rep["_plot"]
    fig, (ax, axr) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    _plot_regions(axr, rep.get("by_region", []))
    m1 = ok & on_speed
    m2 = ok & ~on_speed
    ax.scatter(100 * true[m1], 100 * err[m1], s=12, label="at calibrated speeds", color="C0")
    ax.scatter(100 * true[m2], 100 * err[m2], s=12, marker="^", label="between speeds", color="C1")
    # Scale to the in-range errors (the model's claim); clamped points are drawn clipped at the edge.
    lim = max(3.0, 1.15 * 100 * float(np.max(np.abs(err[ok])))) if np.any(ok) else 3.0
    if np.any(~ok):
        ax.scatter(100 * true[~ok], np.clip(100 * err[~ok], -lim, lim), s=14, marker="x", color="0.6",
                   label=f"clamped to the mapped domain ({int(np.sum(~ok))}, clipped to the axes)")
    ax.set_ylim(-lim, lim)
    for y in (-2, 2):
        ax.axhline(y, color="r", ls="--", lw=0.8)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("true RGF [%]")
    ax.set_ylabel("model - true [% RGF]")
    ax.set_title(title or f"{rep['calibration_id']}: in range std {100 * rep['std']:.2f} % RGF, "
                          f"{100 * rep['frac_within_2pct']:.0f} % within +/-2 %", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _plot_regions(ax, rows: list[dict[str, Any]]) -> None:
    """Bar chart of RMS and max |error| (in-range points) by overlap and speed bin."""
    labels = [f"{'ov' if r['region'] == 'overlap_deg' else 'rpm'} {r['lo']:g}" for r in rows]
    rms = [100 * (r["rms"] if r["rms"] == r["rms"] and r["rms"] is not None else 0.0) for r in rows]
    mx = [100 * (r["max_abs"] if r["max_abs"] == r["max_abs"] and r["max_abs"] is not None else 0.0) for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.2, rms, 0.4, label="rms")
    ax.bar(x + 0.2, mx, 0.4, label="max |err|")
    ax.set_xticks(x, labels, rotation=60, fontsize=7)
    ax.set_ylabel("% RGF")
    ax.set_title("by region: overlap bin (lower edge, deg) / speed bin (rpm)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")


def public(rep: dict[str, Any]) -> dict[str, Any]:
    """The report without the private plotting arrays; NaN becomes None (strict JSON)."""
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, float) and v != v:
            return None
        return v

    return clean({k: v for k, v in rep.items() if not k.startswith("_")})
