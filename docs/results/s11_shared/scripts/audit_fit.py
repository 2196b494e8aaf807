# ruff: noqa: E501
"""Term audit of the fitted estimator on shared-truth records (session 11): per record the
default fit and variants (pegging at the true offset, exhaust HT not fitted, both)."""
import json
import subprocess
import sys
import os
import numpy as np

PY = "/work/w11e/.venv/bin/python"
VARIANTS = {
    "default": [],
    "peg_true": ["--cfg", 'pegging="known"', "--cfg", "known_offset_pa=0.0"],
    "no_ht_fit": ["--no-ht-fit"],
    "int_trace": ["--boundary", "int-trace"],
    "both_traces": ["--boundary", "both-traces"],
    "peg_true_no_ht": ["--no-ht-fit", "--cfg", 'pegging="known"', "--cfg", "known_offset_pa=0.0"],
}

def run(rec, extra):
    cmd = [PY, "tools/charge_audit.py", "fit", rec, "--truth", "shared", *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd="/work/w11e")
    try:
        return json.loads(p.stdout.strip().splitlines()[-1])
    except Exception:
        return {"error": p.stderr[-400:]}

def main(recs, variants, out):
    for rec in recs:
        d = np.load(rec, allow_pickle=True)
        truth = {"t_ivc_true_k": float(d["t_ivc_k"].mean()), "p_ivc_true_kpa": float(d["p_ivc_pa"].mean()) / 1e3,
                 "rgf_true": float(d["rgf_true"].mean())}
        row = {"record": os.path.basename(rec), **truth}
        for v in variants:
            row[v] = run(rec, VARIANTS[v])
        with open(out, "a") as f:
            f.write(json.dumps(row, default=float) + "\n")
        r = row.get("default")
        if r is None or "m_trap_core_mg" not in r:
            print(os.path.basename(rec)[:40], {v: row[v].get("error_pct") for v in variants}, flush=True)
            continue
        print(os.path.basename(rec)[:40], {v: round(row[v].get("error_pct", float("nan")), 3) for v in variants},
              "mtrap %.2f%%" % (100 * (r["m_trap_core_mg"] / r["m_trap_true_mg"] - 1)),
              "T %.1f/%.1f p %.2f/%.2f" % (r["t_ivc_core_k"], truth["t_ivc_true_k"], r["p_ivc_core_kpa"], truth["p_ivc_true_kpa"]),
              "peg %.0f Pa ht %.2f" % (1e3 * r["pegging_offset_kpa"], r["ht_mult_exh"]), flush=True)

if __name__ == "__main__":
    out = sys.argv[1]
    variants = sys.argv[2].split(",")
    main(sys.argv[3:], variants, out)
