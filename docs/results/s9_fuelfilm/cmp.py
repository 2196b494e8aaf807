import json, sys
fs = sys.argv[1:]
ds = [{r['case']: r for r in json.load(open(f))} for f in fs]
print("| case | true RGF % (today / film) | " + " | ".join(["today", "300 K", "film"][:len(fs)]) + " | NMEP / paper (today / film) |")
import math
from residual_estimator_ros.testcell.cases import load_cases
eng = "gm42_l6" if "gm42" in fs[-1] else "gdi16_i4"
cf = None if eng == "gm42_l6" else "config/devsets/gdi16_i4.yaml"
spec = {k: (op.nmep_pa or math.nan) / 1e5 for k, op in load_cases(eng, cf).items()}
for c in ds[-1]:
    rs = [d.get(c) for d in ds]
    errs = " | ".join("%+.2f%s" % (100 * r['error'], "" if r['converged'] else " (failed)") if r else "-" for r in rs)
    n0 = rs[0]['nmep_bar'] / spec[c]; n1 = rs[-1]['nmep_bar'] / spec[c]
    print(f"| {c} | {100*rs[0]['rgf_true']:.2f} / {100*rs[-1]['rgf_true']:.2f} | {errs} | {n0:.2f} / {n1:.2f} |")
