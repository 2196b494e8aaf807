"""Tables for docs from `rgf intrinsic --json` outputs (issue 13).

    .venv/bin/python tools/accuracy_report.py docs/results/intrinsic_gm42_l6.json [more.json ...]

Prints, per file, a markdown table (case, mode, NMEP / paper NMEP, MAP, VE, true RGF, error,
1-sigma) and the summary (RMS, bias, worst, 1-sigma coverage) over the converged rows.
"""
from __future__ import annotations

import argparse
import json
import math

from residual_estimator_ros.estimate.cli_intrinsic import summarize


def main(paths: list[str]) -> int:
    allrows = []
    for path in paths:
        rows = json.load(open(path))
        allrows += rows
        spec = {}
        try:
            from residual_estimator_ros.testcell.cases import load_cases
            eng = "gm42_l6" if "gm42" in path else ("gdi16_i4" if "gdi" in path else "diesel05_sc")
            cf = "config/heldout/gm42_l6.yaml" if "heldout" in path else None
            spec = {k: (op.nmep_pa or math.nan) / 1e5 for k, op in load_cases(eng, cf).items()}
        except Exception:
            pass
        print(f"\n### {path} ({rows[0].get('truth_model', '?')} truth)\n")
        print("| case | mode | NMEP bar | / paper | MAP bar | VE | true RGF % | error % | 1-sigma % | status |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in rows:
            n = r.get("nmep_bar", math.nan)
            s = spec.get(r["case"], math.nan)
            st = "ok" if r.get("converged") else "FAILED"
            if "blow-through" in r.get("status", ""):
                st += ", blow-through flag"
            print(f"| {r['case']} | {r.get('mode', '')} | {n:.2f} | {n / s:.2f} | {r.get('map_bar', math.nan):.2f} | "
                  f"{r.get('ve_ambient', math.nan):.3f} | {100 * r['rgf_true']:.2f} | {100 * r['error']:+.2f} | "
                  f"{100 * r.get('rgf_sigma', math.nan):.2f} | {st} |")
        su = summarize(rows)
        lr = [math.log(r["nmep_bar"] / spec[r["case"]]) for r in rows
              if r.get("nmep_bar", 0) > 0 and math.isfinite(spec.get(r["case"], math.nan))]
        nm = ""
        if lr:
            rat = [math.exp(x) - 1 for x in lr]
            w = max(rat, key=abs)
            nm = (f"; NMEP vs paper: worst {100 * w:+.0f} %, "
                  f"RMS {100 * (sum(x * x for x in rat) / len(rat)) ** 0.5:.1f} %, "
                  f"{sum(abs(x) <= 0.10 for x in rat)}/{len(rat)} within +/-10 %")
        if su["n"]:
            print(f"\nconverged {su['n']}/{su['n_total']} (failed: {su['failed']}); RMS {100 * su['rms']:.2f} % RGF, "
                  f"bias {100 * su['bias']:+.2f} %, worst {100 * su['worst']:+.2f} % (case {su['worst_case']}), "
                  f"within 1 sigma {100 * su['within_1sigma']:.0f} % of {su['n_sigma']}{nm}")
    if len(paths) > 1:
        su = summarize(allrows)
        print(f"\nALL: converged {su['n']}/{su['n_total']}; RMS {100 * su['rms']:.2f} % RGF, bias "
              f"{100 * su['bias']:+.2f} %, worst {100 * su['worst']:+.2f} % (case {su['worst_case']}), within 1 sigma "
              f"{100 * su['within_1sigma']:.0f} % of {su['n_sigma']}")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help="`rgf intrinsic --json` outputs")
    raise SystemExit(main(ap.parse_args().files))
