"""Per-case comparison of `rgf intrinsic --json` files (today, 300 K variant, film; the last
file names the engine): error per file, true RGF and NMEP / paper of the first and last.

    python cmp.py TODAY.json FUEL300.json FILM.json
"""
import json
import math
import sys

from residual_estimator_ros.testcell.cases import load_cases


def main(files: list[str]) -> None:
    ds = [{r["case"]: r for r in json.load(open(f))} for f in files]
    eng = "gm42_l6" if "gm42" in files[-1] else "gdi16_i4"
    cases_file = None if eng == "gm42_l6" else "config/devsets/gdi16_i4.yaml"
    spec = {k: (op.nmep_pa or math.nan) / 1e5 for k, op in load_cases(eng, cases_file).items()}
    print("| case | true RGF % (first / last) | " + " | ".join(files) + " | NMEP / paper (first / last) |")
    for c in ds[-1]:
        rs = [d.get(c) for d in ds]
        errs = " | ".join(("%+.2f" % (100 * r["error"]) if r["converged"] else "failed") if r else "-" for r in rs)
        n0, n1 = rs[0]["nmep_bar"] / spec[c], rs[-1]["nmep_bar"] / spec[c]
        t0, t1 = 100 * rs[0]["rgf_true"], 100 * rs[-1]["rgf_true"]
        print(f"| {c} | {t0:.2f} / {t1:.2f} | {errs} | {n0:.2f} / {n1:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
