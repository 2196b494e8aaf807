"""Markdown tables of a breathing study's results (tools/breathing_study.py JSON lines).

Summary: per variant, the count of paper cases with NMEP within +/-10 % of the paper's, the RMS
and mean of (NMEP / paper NMEP - 1) in %, the worst case, chosen cases' ratios and the cases
pushed out against a reference variant. Per case: NMEP ratio and volumetric efficiency (trapped
air / (displacement x ambient air density)) of chosen variants side by side.

    .venv/bin/python tools/breathing_table.py RESULTS.jsonl --ref base --focus 5,7,11,13 \
        [--per-case base,eta=0.95]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

BAND = 0.10


def load(path: Path) -> dict[str, dict[str, dict]]:
    """variant -> case -> result line (the last line wins)."""
    out: dict[str, dict[str, dict]] = {}
    for line in path.read_text().splitlines():
        d = json.loads(line)
        out.setdefault(d["variant"], {})[d["case"]] = d
    return out


def fill_nvo_only(res: dict) -> dict:
    """Rows that ran only the NVO cases (a variant of the NVO lobe, nvo* keys: the other cases'
    engine and inputs are the same) get the other cases from the variant without the nvo* keys,
    when it ran; the 'cases' column still counts the points that ran."""
    out = {}
    for v, cs in res.items():
        rest = "+".join(p for p in v.split("+") if not p.startswith("nvo")) or "base"
        if rest != v and rest in res:
            cs = {**{c: d for c, d in res[rest].items() if c not in cs}, **cs}
        out[v] = cs
    return out


def ratios(cases: dict[str, dict]) -> dict[str, float]:
    """NMEP / paper NMEP of the points that ran."""
    return {c: d["nmep_bar"] / d["nmep_spec_bar"] for c, d in cases.items() if "nmep_bar" in d}


def figures(r: dict[str, float]) -> tuple[int, float, float, str]:
    """(count within the band, RMS %, bias %, worst 'value (case)')."""
    n = len(r)
    inside = sum(abs(x - 1.0) <= BAND for x in r.values())
    rms = 100.0 * math.sqrt(sum((x - 1.0) ** 2 for x in r.values()) / n)
    bias = 100.0 * sum(x - 1.0 for x in r.values()) / n
    w = max(r, key=lambda c: abs(r[c] - 1.0))
    return inside, rms, bias, f"{100.0 * (r[w] - 1.0):+.1f} ({w})"


def summary(res: dict, ref: str, focus: list[str]) -> str:
    """One row per variant."""
    rref = ratios(res[ref]) if ref in res else {}
    head = ["variant", "cases run", "in +/-10 % (of 26)", "RMS %", "bias %", "worst % (case)", *focus,
            "outside", "failed"]
    rows = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    ran = {v: len(cs) for v, cs in res.items()}
    for v, cs in fill_nvo_only(res).items():
        r = ratios(cs)
        if not r:
            continue
        inside, rms, bias, worst = figures(r)
        out = [c for c in r if abs(r[c] - 1.0) > BAND]
        new = [f"**{c}**" if rref and abs(rref.get(c, 1.0) - 1.0) <= BAND else c for c in out]
        failed = [c for c, d in cs.items() if "error" in d or not d.get("converged", True)]
        rows.append("| " + " | ".join([f"`{v}`", str(ran[v]), str(inside), f"{rms:.2f}", f"{bias:+.2f}", worst,
                                      *(f"{r[c]:.3f}" if c in r else "-" for c in focus),
                                      ", ".join(new) or "-", ", ".join(failed) or "-"]) + " |")
    return "\n".join(rows)


def per_case(res: dict, variants: list[str]) -> str:
    """NMEP (ratio) and VE per case for each variant."""
    any_v = res[variants[0]]
    head = ["case", "rpm", "paper NMEP bar"] + [f"`{v}` NMEP bar (ratio), VE" for v in variants]
    rows = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for c in sorted(any_v, key=int):
        d0 = any_v[c]
        cells = [c, str(d0.get("rpm", "")), f"{d0.get('nmep_spec_bar', float('nan')):.2f}"]
        for v in variants:
            d = res[v].get(c, {})
            if "nmep_bar" in d:
                q = d["nmep_bar"] / d["nmep_spec_bar"]
                mark = "" if abs(q - 1.0) <= BAND else " *"
                cells.append(f"{d['nmep_bar']:.2f} ({q:.3f}{mark}), {d['ve_ambient']:.3f}")
            else:
                cells.append("-")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--ref", default="base", help="variant the 'outside' column is marked against (bold: newly out)")
    ap.add_argument("--focus", default="5,7,11,13", help="cases shown as columns of the summary")
    ap.add_argument("--per-case", default="", help="comma list of variants for the per-case table")
    a = ap.parse_args()
    res = load(a.results)
    print(summary(res, a.ref, [c for c in a.focus.split(",") if c]))
    if a.per_case:
        print()
        print(per_case(res, a.per_case.split(",")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
