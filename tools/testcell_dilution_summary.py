"""Figures of docs/findings/testcell_combustion_dilution.md from the result files.

    .venv/bin/python tools/testcell_dilution_summary.py BEFORE_INTRINSIC.json AFTER_INTRINSIC.json \
        [VALIDATION_SAMPLE.jsonl]

GM 26: NMEP of the test-cell records against the paper's (count within +/-10 %, RMS), true RGF
and the estimator's intrinsic error (RMS, bias, worst) before / after, per case. Validation
sample: how many of the re-run counted points still count, by true-RGF band.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _stats(errs: list[float]) -> str:
    errs = [e for e in errs if math.isfinite(e)]     # a failed estimate has no error
    n = len(errs)
    rms = math.sqrt(sum(e * e for e in errs) / n)
    worst = max(errs, key=abs)
    return f"RMS {rms:.3f} %, bias {sum(errs) / n:+.3f} %, worst {worst:+.2f} % (n {n})"


def gm26(before: str, after: str) -> None:
    paper = yaml.safe_load((ROOT / "config/cases/gm42_l6.yaml").read_text())["cases"]
    b = {r["case"]: r for r in json.loads(Path(before).read_text())}
    a = {r["case"]: r for r in json.loads(Path(after).read_text())}
    print("| case | paper NMEP | before NMEP (ratio) | after NMEP (ratio) | true RGF before | after "
          "| error before | after |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    within = {"b": 0, "a": 0}
    rel = {"b": [], "a": []}
    for c in sorted(b, key=int):
        p = paper[c]["nmep_bar"]
        rb, ra = b[c]["nmep_bar"] / p, a[c]["nmep_bar"] / p if c in a else math.nan
        within["b"] += abs(rb - 1) <= 0.1
        within["a"] += abs(ra - 1) <= 0.1
        rel["b"].append(rb - 1)
        rel["a"].append(ra - 1)
        ea = 100 * a[c]["error"] if c in a else math.nan
        print(f"| {c} | {p:.2f} | {b[c]['nmep_bar']:.2f} ({rb:.2f}) | {a[c]['nmep_bar']:.2f} ({ra:.2f}) | "
              f"{b[c]['rgf_true']:.3f} | {a[c]['rgf_true']:.3f} | {100 * b[c]['error']:+.2f} | {ea:+.2f} |")
    for k, lab in (("b", "before"), ("a", "after")):
        r = [x for x in rel[k] if math.isfinite(x)]
        rms = 100 * math.sqrt(sum(x * x for x in r) / len(r))
        print(f"NMEP {lab}: {within[k]} of {len(r)} within +/-10 %, RMS {rms:.1f} %")
    print("intrinsic before:", _stats([100 * r["error"] for r in b.values()]))
    print("intrinsic after: ", _stats([100 * r["error"] for r in a.values()]))
    print("not converged after:", [(c, r["status"][:120]) for c, r in a.items() if not r["converged"]])
    print("not converged before:", [c for c, r in b.items() if not r["converged"]])


def sample(path: str) -> None:
    rows = [json.loads(line) for line in Path(path).read_text().splitlines()]
    bands = [(0.0, 0.2), (0.2, 0.3), (0.3, 0.35), (0.35, 0.4), (0.4, 1.0)]
    print("| true RGF (before) | re-run | still counted | not converged | NMEP <= 0 "
          "| mean NMEP before -> after (bar, still counted) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for lo, hi in bands:
        rs = [r for r in rows if lo < r["rgf_before"] <= hi]
        if not rs:
            continue
        kept = [r for r in rs if r["counted_after"]]
        nc = sum(not r["ok_after"] for r in rs)
        nw = sum(r["ok_after"] and r["nmep_after_pa"] <= 0 for r in rs)
        nb = sum(r["nmep_before_pa"] for r in kept) / max(len(kept), 1) / 1e5
        na = sum(r["nmep_after_pa"] for r in kept) / max(len(kept), 1) / 1e5
        print(f"| {lo:.2f}-{hi:.2f} | {len(rs)} | {len(kept)} | {nc} | {nw} | {nb:.2f} -> {na:.2f} |")
    for m in sorted({r["map"] for r in rows}):
        rs = [r for r in rows if r["map"] == m]
        print(f"{m}: re-run {len(rs)}, no longer counted {sum(not r['counted_after'] for r in rs)}")
    kept = [r for r in rows if r["counted_after"]]
    d = [r["rgf_after"] - r["rgf_before"] for r in kept]
    if d:
        print(f"still counted: true RGF change mean {100 * sum(d) / len(d):+.2f} %, range {100 * min(d):+.2f} .. "
              f"{100 * max(d):+.2f} %")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before", help="intrinsic JSON of the GM 26 before (key off)")
    ap.add_argument("after", help="intrinsic JSON of the GM 26 after (key on)")
    ap.add_argument("sample", nargs="?", help="re-run validation sample (JSONL)")
    args = ap.parse_args()
    gm26(args.before, args.after)
    if args.sample:
        sample(args.sample)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
