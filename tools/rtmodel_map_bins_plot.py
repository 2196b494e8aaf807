#!/usr/bin/env python3
"""Plot of a calibration's error against MAP (docs/rtmodel.md, "Session 9b: high MAP"): validation seed 1501,
seed 1202 (in-range points) and the fit residuals (points with true RGF up to the cutoff), with bin means,
and the fit residuals of the demo's neighbourhood (1200-1500 rpm, intake 20-46, exhaust 50-75 deg).

    python tools/rtmodel_map_bins_plot.py CAL.json OUT.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from rtmodel_map_bins import MAP_BINS_BAR, SETS, raw_model

from residual_estimator_ros.rtmodel.cli import _load_data
from residual_estimator_ros.rtmodel.fit import evaluate_on
from residual_estimator_ros.rtmodel.model import RtModel


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cal, out = sys.argv[1], sys.argv[2]
    m = RtModel.load(cal)
    raw = raw_model(m)
    fig, axs = plt.subplots(1, 4, figsize=(17, 4.2), sharey=True)
    edges = np.array(MAP_BINS_BAR)
    for ax, name in zip(axs, ("val_1501", "val_1202", "fit", "pocket")):
        d = _load_data([str(p) for p in SETS["fit" if name == "pocket" else name]], positive_work=True)[1]
        if name in ("fit", "pocket"):
            d = d.subset(d.rgf <= (m.provenance.get("max_rgf") or 1.0))
            ev = evaluate_on(raw, d)
            ok = np.ones(len(d), bool)
        else:
            ev = evaluate_on(m, d)
            ok = ev["ok"]
        if name == "pocket":
            ok = (d.rpm > 1200) & (d.rpm < 1500) & (d.intake_phase_deg > 20) & (d.intake_phase_deg < 46) & (
                d.exhaust_phase_deg > 50) & (d.exhaust_phase_deg < 75)
        x, e = d.p_int_pa[ok] / 1e5, 100 * ev["err"][ok]
        ax.scatter(x, e, s=9, alpha=0.6)
        mids, means = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            s = (x >= lo) & (x < hi)
            if s.sum():
                mids.append(0.5 * (lo + hi))
                means.append(e[s].mean())
        ax.plot(mids, means, "k-o", lw=1.5, label="bin mean")
        ax.axhline(0, color="grey", lw=0.8)
        for y in (-1.5, 1.5):
            ax.axhline(y, color="r", lw=0.6, ls="--")
        title = {"val_1501": "validation 1501 (in range)", "val_1202": "validation 1202 (in range)",
                 "fit": "fit residuals (RGF <= cutoff)", "pocket": "fit, 1200-1500 rpm, in 20-46, ex 50-75"}[name]
        ax.set_title(f"{title}, n {ok.sum()}", fontsize=9)
        ax.set_xlabel("MAP, bar")
    axs[0].set_ylabel("model - truth, % RGF")
    axs[0].set_ylim(-7, 7)
    axs[0].legend(fontsize=8)
    fig.suptitle(m.calibration_id, fontsize=10)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
