"""NMEP of the test cell / paper NMEP per case, before and after the breathing decisions (issue 13).

    .venv/bin/python tools/plot_breathing.py docs/results/intrinsic_gm42_l6.json \
        docs/results/testcell_nmep_gm42_l6.png docs/results/testcell_nmep_first_pass_gm42_l6.json

The optional third file is an earlier pass's per-case NMEP (a JSON list with case / nmep_bar, as
`rgf intrinsic --json` writes), drawn between the original and the current one.
"""
from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from residual_estimator_ros.testcell.cases import load_cases

# before: docs/findings/cam_convention.md, all 26 cases (shared truth, engine files of ae2380e)
BEFORE = [1.78, 3.06, 3.31, 4.13, 5.01, 9.76, 3.96, 3.58, 4.26, 4.26, 4.95, 5.44, 3.25, 3.38, 2.06,
          2.94, 3.43, 4.15, 4.54, 4.50, 4.33, 4.09, 2.31, 2.15, 2.56, 2.26]


def _ratios(path: str, cases: list[str], spec: dict[str, float]) -> list[float]:
    rows = {r["case"]: r for r in json.load(open(path))}
    return [rows[c].get("nmep_bar", float("nan")) / spec[c] if c in rows else float("nan") for c in cases]


def main(src: str, out: str, earlier: str | None = None) -> int:
    rows = {r["case"]: r for r in json.load(open(src))}
    spec = {k: op.nmep_pa / 1e5 for k, op in load_cases("gm42_l6").items()}
    cases = list(spec)
    x = range(len(cases))
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.axhspan(0.9, 1.1, color="0.9", label="+/-10 %")
    ax.plot(x, [b / spec[c] for b, c in zip(BEFORE, cases)], "o", mfc="none", label="before (ae2380e)")
    if earlier:
        ax.plot(x, _ratios(earlier, cases, spec), "^", mfc="none", label="first pass (2026-12-17)")
    ax.plot(x, _ratios(src, cases, spec), "s", label=f"now ({rows[cases[0]].get('truth_model', '?')} truth)")
    ax.set_xticks(list(x), cases)
    ax.set_xlabel("paper case")
    ax.set_ylabel("test-cell NMEP / paper NMEP at paper's MAP")
    ax.set_title("GM 4.2 L test cell vs the paper's NMEP")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", help="`rgf intrinsic --json` output of the current test cell")
    ap.add_argument("out", help="PNG to write")
    ap.add_argument("earlier", nargs="?", help="an earlier pass's per-case NMEP (JSON list)")
    a = ap.parse_args()
    raise SystemExit(main(a.src, a.out, a.earlier))
