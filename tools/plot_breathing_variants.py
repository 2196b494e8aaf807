"""NMEP of the test cell / paper NMEP per case for named variants of a breathing-study results file
(tools/breathing_study.py, one JSON line per variant and case).

    .venv/bin/python tools/plot_breathing_variants.py docs/results/breathing_variants_manifold_indep.jsonl \
        docs/results/breathing_manifold_variants_gm42_l6.png base,egroups=1,egroups=3,elog=c,edown=0.15

A case that failed (an "error" line) is left out of its variant's markers.
"""
from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def ratios(path: str, variant: str) -> dict[int, float]:
    """Case number -> NMEP / paper NMEP of one variant (converged or not, failed cases left out)."""
    out = {}
    for line in open(path):
        d = json.loads(line)
        if d["variant"] == variant and "nmep_bar" in d:
            out[int(d["case"])] = d["nmep_bar"] / d["nmep_spec_bar"]
    return out


def main(src: str, out: str, variants: str,
         title: str = "GM 4.2 L test cell: exhaust manifold variants (independent truth)") -> int:
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.axhspan(0.9, 1.1, color="0.9", label="+/-10 %")
    for j, v in enumerate(variants.split(",")):
        r = ratios(src, v)
        if not r:
            raise SystemExit(f"no results for variant {v!r} in {src}")
        cases = sorted(r)
        ax.plot([c + 0.1 * (j - 2) for c in cases], [r[c] for c in cases], "os^vDx"[j % 6],
                mfc="none" if v != "base" else None, label=v)
    ax.set_xticks(range(1, 27))
    ax.set_xlabel("paper case")
    ax.set_ylabel("test-cell NMEP / paper NMEP at paper's MAP")
    ax.set_title(title)
    ax.legend(ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return 0


def _cli(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", help="breathing-study results (JSON lines)")
    ap.add_argument("out", help="PNG to write")
    ap.add_argument("variants", help="comma-separated variant names, e.g. base,egroups=1")
    ap.add_argument("--title", default="GM 4.2 L test cell: exhaust manifold variants (independent truth)")
    a = ap.parse_args(argv)
    return main(a.src, a.out, a.variants, a.title)


if __name__ == "__main__":
    raise SystemExit(_cli())
