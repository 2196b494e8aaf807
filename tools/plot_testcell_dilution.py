"""Figure of docs/findings/testcell_combustion_dilution.md: GM 26 NMEP / paper against true RGF
(before and with each dilution variant) and the validation sample's NMEP against the map's RGF.

    .venv/bin/python tools/plot_testcell_dilution.py OUT.png BEFORE.json LABEL=AFTER.json ... \
        --sample LABEL=SAMPLE.jsonl ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import yaml

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("before")
    ap.add_argument("after", nargs="*")
    ap.add_argument("--sample", nargs="*", default=[])
    a = ap.parse_args()
    paper = yaml.safe_load((ROOT / "config/cases/gm42_l6.yaml").read_text())["cases"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    for label, path, mk in [("today's burn", a.before, "o")] + [(*s.split("=", 1), m) for s, m in zip(a.after, "s^v")]:
        rs = json.loads(Path(path).read_text())
        ax1.plot([r["rgf_true"] for r in rs], [r["nmep_bar"] / paper[r["case"]]["nmep_bar"] for r in rs], mk,
                 label=label, alpha=0.8)
    ax1.axhspan(0.9, 1.1, color="0.9")
    ax1.axvline(0.391, color="k", lw=0.8, ls=":")
    ax1.set_xlabel("true RGF (test cell, independent truth)")
    ax1.set_ylabel("NMEP / paper's NMEP")
    ax1.set_title("GM 26 paper cases")
    ax1.legend(fontsize=8)
    for s, mk in zip(a.sample, "sv"):
        label, path = s.split("=", 1)
        rows = [json.loads(line) for line in Path(path).read_text().splitlines()]
        for counted, fill in ((True, True), (False, False)):
            sel = [r for r in rows if r["counted_after"] == counted]
            ax2.plot([r["rgf_before"] for r in sel], [r["nmep_after_pa"] / 1e5 for r in sel], mk,
                     mfc=None if fill else "none", label=f"{label}: {'counts' if counted else 'no longer counts'}")
    if a.sample:
        rows = [json.loads(line) for line in Path(a.sample[0].split("=", 1)[1]).read_text().splitlines()]
        ax2.plot([r["rgf_before"] for r in rows], [r["nmep_before_pa"] / 1e5 for r in rows], ".", color="0.5",
                 label="map (today's burn)")
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("true RGF in the map (today's burn)")
    ax2.set_ylabel("NMEP (bar)")
    ax2.set_title("validation-map sample re-run")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
