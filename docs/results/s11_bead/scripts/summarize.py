"""Six decision figures (RMS / bias % RGF over converged points, failed / suspect points) of main
(docs/results/s11_shared/intrinsic_*.json), of the s11-exhplug variants A (runner volume, 6 cells,
the whole runner at the fitted multiplier, bead cell 0), E (the runner at HT x 1, multiplier not
fitted) and F, and of this branch's variants N (near-valve cell only, trial_*_near.jsonl) and P (the bead's gas
column only, trial_*_bead.jsonl).
Writes summary.json next to the trials and prints a table and the rule's four figures."""
import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
MAIN = HERE.parent / "s11_shared"
PLUG = HERE.parent / "s11_exhplug"
SETS = [("GM 26 independent", "intrinsic_gm26_independent.json", "gm_ind"),
        ("GM 26 shared", "intrinsic_gm26_shared.json", "gm_shared"),
        ("DD1-DD8 independent", "intrinsic_dd_independent.json", "dd_ind"),
        ("G01-G10 independent", "intrinsic_g_independent.json", "g_ind"),
        ("DD1-DD8 shared", "intrinsic_dd_shared.json", "dd_shared"),
        ("G01-G10 shared", "intrinsic_g_shared.json", "g_shared")]
VARIANTS = [("A: runner, whole runner at the multiplier", PLUG, "trial_{}.jsonl"),
            ("E: runner, HT x 1 not fitted", PLUG, "diag_{}_tc_noht.jsonl"),
            ("F: runner, bead cell 1, cells beyond at x 1", PLUG, "trial_{}_tc_far1.jsonl"),
            ("N: runner, multiplier on the near-valve cell only", HERE, "trial_{}_near.jsonl"),
            ("P: runner, multiplier on the bead's gas column only", HERE, "trial_{}_bead.jsonl")]


def figures(rows):
    e = [r["err"] for r in rows if r["ok"]]
    bad = sorted(r["case"] for r in rows if not r["ok"] or r["suspect"])
    if not e:
        return None
    return {"rms": math.sqrt(sum(x * x for x in e) / len(e)), "bias": sum(e) / len(e), "n": len(e),
            "of": len(rows), "failed_or_suspect": bad,
            "worst": max((r for r in rows if r["ok"]), key=lambda r: abs(r["err"]))["case"]}


def main_rows(f):
    return [{"case": d["case"], "err": 100 * d["error"], "ok": bool(d["converged"]),
             "suspect": d["status"].startswith("suspect")} for d in json.load(open(MAIN / f))]


def trial_rows(p):
    if not p.exists():
        return []
    return [{"case": d["case"], "err": d["error_pct"], "ok": bool(d["converged"]),
             "suspect": d["status"].startswith("suspect")} for d in map(json.loads, p.read_text().splitlines())]


out = {}
for name, mf, tag in SETS:
    out[name] = {"main": figures(main_rows(mf))}
    for vname, d, pat in VARIANTS:
        rows = trial_rows(d / pat.format(tag))
        out[name][vname] = figures(rows) if len(rows) == len(main_rows(mf)) else None
(HERE / "summary.json").write_text(json.dumps(out, indent=1))
print("| figure (RMS / bias % RGF) | main | " + " | ".join(v for v, _, _ in VARIANTS) + " |")
print("| --- | --- | " + " | ".join("---" for _ in VARIANTS) + " |")
for name, d in out.items():
    cells = []
    for k in ["main"] + [v for v, _, _ in VARIANTS]:
        f = d[k]
        cells.append("not run" if f is None else f"{f['rms']:.2f} / {f['bias']:+.2f}"
                     + (f" ({f['n']}/{f['of']}; failed/suspect {', '.join(f['failed_or_suspect'])})"
                        if f["failed_or_suspect"] else ""))
    print(f"| {name} | " + " | ".join(cells) + " |")
for k in ["main"] + [v for v, _, _ in VARIANTS]:
    four = [out[n][k] for n, _, _ in SETS[:4]]
    if all(four):
        print(k, " ".join(f"{f['rms']:.4f}" for f in four), "sum of squares", f"{sum(f['rms'] ** 2 for f in four):.3f}")
